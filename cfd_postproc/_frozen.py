"""A read-only dict that pickles (``types.MappingProxyType`` does not).

Results cross process boundaries (process pools, the workflow's step cache),
so their mappings must pickle; this keeps them read-only as well.
"""

from __future__ import annotations

from typing import Any, NoReturn

from cfd_postproc.errors import InvalidArgumentTypeError

__all__ = ["FrozenDict"]


class FrozenDict(dict):
    """A dict whose contents cannot be changed after construction."""

    __slots__ = ()

    def _readonly(self, *args: Any, **kwargs: Any) -> NoReturn:
        msg = "this mapping is read-only"
        raise InvalidArgumentTypeError(msg)

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _readonly  # type: ignore[assignment]
    __ior__ = _readonly  # type: ignore[assignment]

    def __reduce__(self):
        return (FrozenDict, (dict(self),))

    def __repr__(self) -> str:
        return f"FrozenDict({dict.__repr__(self)})"

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(frozenset(self.items()))
