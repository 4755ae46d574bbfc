"""aerodb: a versioned aerodynamic coefficient database and the MiRo stereo pipeline.

Subpackages: :mod:`aerodb.stereo` (camera model, calibration, triangulation,
markers, tracking, attitude), :mod:`aerodb.identify` (Cmα and Cmq from the free
oscillation), :mod:`aerodb.db` (the versioned database), :mod:`aerodb.workflow`
(``aerodb run``) and :mod:`aerodb.report`.
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from aerodb.errors import AerodbError

try:
    __version__ = version("aerodb")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.1.0+src"

__all__ = ["AerodbError", "__version__"]
