"""Content-addressed cache of workflow steps: unchanged inputs are not recomputed.

A step's key is the SHA-256 of a canonical JSON document holding the step
name, the SHA-256 of every input file, the step's parameters and the package
version.  The result is pickled under ``<cache>/<step>/<key>.pkl``; a change
to any input file, parameter or the code version gives another key.  Writes
are atomic (temporary file, then rename), so an interrupted run leaves no
half-written entry.  :attr:`StepCache.log` records, per step, whether it was
computed or taken from the cache (the report prints it).
"""

from __future__ import annotations

import hashlib
import json
import os
import pickle
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from aerodb import __version__
from cfd_postproc.digest import sha256_file

__all__ = ["StepCache", "StepRecord", "hash_inputs"]

T = TypeVar("T")


def hash_inputs(paths: list[Path] | tuple[Path, ...]) -> dict[str, str]:
    """SHA-256 of every input file; folders are hashed file by file (sorted)."""
    out: dict[str, str] = {}
    for p in paths:
        p = Path(p)
        if p.is_dir():
            for f in sorted(q for q in p.rglob("*") if q.is_file()):
                out[str(f)] = sha256_file(f)
        else:
            out[str(p)] = sha256_file(p)
    return out


@dataclass
class StepRecord:
    """What happened to one step in one run."""

    step: str
    key: str
    computed: bool
    seconds: float = 0.0


@dataclass
class StepCache:
    """The cache folder of one case."""

    root: Path
    log: list[StepRecord] = field(default_factory=list)

    def key(self, step: str, inputs: Mapping[str, str], params: Mapping[str, Any]) -> str:
        """The content key of a step."""
        doc = {"step": step, "inputs": dict(sorted(inputs.items())), "params": params,
               "version": __version__}
        blob = json.dumps(doc, sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()

    def get_or_compute(
        self,
        step: str,
        inputs: Mapping[str, str],
        params: Mapping[str, Any],
        compute: Callable[[], T],
        *,
        valid: Callable[[T], bool] | None = None,
    ) -> T:
        """The cached result of a step, computing (and storing) it if its key is new.

        ``valid(value)`` may reject a cached value whose side files are gone
        (e.g. rendered recordings deleted from the cache folder).
        """
        import time

        key = self.key(step, inputs, params)
        path = self.root / step / f"{key}.pkl"
        if path.is_file():
            try:
                with open(path, "rb") as fh:
                    value = pickle.load(fh)
                if valid is None or valid(value):
                    self.log.append(StepRecord(step, key, computed=False))
                    return value
            except (OSError, pickle.UnpicklingError, EOFError, AttributeError, ImportError):
                pass  # unreadable entry (older code): recompute and overwrite
        t0 = time.perf_counter()
        value = compute()
        dt = time.perf_counter() - t0
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
        with open(tmp, "wb") as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        self.log.append(StepRecord(step, key, computed=True, seconds=dt))
        return value
