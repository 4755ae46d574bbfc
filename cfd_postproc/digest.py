"""The one file digest of the project: SHA-256 of a file, or of a folder's files.

Provenance records (the database's input files, the study's inputs, the
attitude tables an identification read) and the workflow's step cache all use
:func:`sha256_file`, so the same bytes always give the same digest everywhere.
"""

from __future__ import annotations

import hashlib
from os import PathLike
from pathlib import Path

__all__ = ["sha256_file"]

_BLOCK = 1 << 20  # read 1 MiB at a time: bounded memory for multi-GB recordings


def sha256_file(path: str | PathLike[str]) -> str:
    """SHA-256 (64 hex digits) of a file's bytes, or of every file below a folder.

    A folder's digest covers each file's path relative to the folder and its
    bytes, in sorted order of the relative paths, so renaming a file inside the
    folder changes the digest.
    """
    h = hashlib.sha256()
    p = Path(path)
    if p.is_dir():
        for f in sorted(q for q in p.rglob("*") if q.is_file()):
            h.update(str(f.relative_to(p)).encode())
            _update(h, f)
    else:
        _update(h, p)
    return h.hexdigest()


def _update(h: hashlib._Hash, path: Path) -> None:
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_BLOCK), b""):
            h.update(block)
