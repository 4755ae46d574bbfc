"""Lazy package faces: a package names its public API without importing it.

Each curated ``__init__.py`` of :mod:`aerodb` lists its public names and the
module that defines each; the module is imported on first access (PEP 562), so
``import aerodb.stereo`` stays cheap and ``aerodb --help`` does not pay for
scipy, numba or VTK.  The same idea as scikit-image's ``lazy_loader``, in
twenty lines rather than a dependency.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def attach(
    package: str, exports: Mapping[str, list[str]]
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``__getattr__``, ``__dir__`` and ``__all__`` for a package.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : mapping
        Submodule name (relative to the package) → the public names it defines.
        A submodule may also be listed with no names, to be reachable as an
        attribute (``aerodb.stereo.geometry``).
    """
    where = {name: mod for mod, names in exports.items() for name in names}
    submodules = set(exports)
    names = sorted(set(where) | submodules)

    def __getattr__(name: str) -> Any:  # noqa: N807  (the PEP 562 hook)
        if name in where:
            value = getattr(importlib.import_module(f"{package}.{where[name]}"), name)
        elif name in submodules:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        globals_of(package)[name] = value  # cache: the next access is a plain lookup
        return value

    def __dir__() -> list[str]:  # noqa: N807
        return names

    return __getattr__, __dir__, sorted(where)


def globals_of(package: str) -> dict[str, Any]:
    """The namespace of an imported package."""
    import sys

    return vars(sys.modules[package])
