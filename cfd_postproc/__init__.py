"""cfd_postproc: wall-pressure exports of Fluent and OpenFOAM to force and moment coefficients.

Read a surface or profiles (:mod:`cfd_postproc.io`), integrate pressure forces
(:mod:`cfd_postproc.integrate`), turn them into body-axis coefficients and
α-sweep derivatives (:mod:`cfd_postproc.coefficients`), extract inclination-plane
profiles (:mod:`cfd_postproc.profiles`) and compare configurations
(:mod:`cfd_postproc.cavity`).  Conventions are stated once, in
:mod:`cfd_postproc.coefficients` (axes and signs) and
:mod:`cfd_postproc.surface` (face orientation).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

from .errors import CfdPostprocError
from .flow import FreeStream
from .surface import Profile, SourceInfo, Surface

try:
    __version__ = version("aerodb")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.1.0+src"

__all__ = [
    "CfdPostprocError",
    "FreeStream",
    "Profile",
    "SourceInfo",
    "Surface",
    "__version__",
]
