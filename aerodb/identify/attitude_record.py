"""The attitude history the identification works on.

:class:`AttitudeRecord` holds times [s] and angles [rad] with their source;
:meth:`AttitudeRecord.from_arrays` is where NaN gaps are skipped *and
counted* (a gap is a run of consecutive samples with a non-finite time or
angle), so a result always says how much of the record it did not use.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from aerodb.errors import IdentificationError

__all__ = ["AttitudeRecord"]


def _count_runs(mask: NDArray[np.bool_]) -> int:
    if not mask.any():
        return 0
    m = mask.astype(np.int8)
    return int(m[0] + np.count_nonzero(np.diff(m) == 1))


@dataclass(frozen=True, eq=False)
class AttitudeRecord:
    """Angle histories of one test, NaN gaps removed.

    Attributes
    ----------
    t_s : (N,) ndarray
        Times [s], strictly increasing.
    alpha_rad : (N,) ndarray
        Angle of attack α [rad] (the pitch angle of the paper's Fig 21).
    beta_rad : (N,) ndarray or None
        Sideslip β [rad], when the table has it.
    source : str or None
        The file it came from.
    sha256 : str or None
        SHA-256 of that file.
    n_rows : int
        Rows in the table, gaps included.
    n_skipped : int
        Rows skipped because a used column (or t) was NaN/inf.
    n_gaps : int
        Number of separate runs of skipped rows.
    metadata : dict
        What the file says about itself (the tracking step's conventions,
        recordings and calibration in a Parquet table's schema metadata).
    """

    t_s: NDArray = field(repr=False)
    alpha_rad: NDArray = field(repr=False)
    beta_rad: NDArray | None = field(default=None, repr=False)
    source: str | None = None
    sha256: str | None = None
    n_rows: int = 0
    n_skipped: int = 0
    n_gaps: int = 0
    metadata: dict = field(default_factory=dict, repr=False)

    @classmethod
    def from_arrays(
        cls,
        t_s: ArrayLike,
        alpha_deg: ArrayLike,
        beta_deg: ArrayLike | None = None,
        *,
        source: str | None = None,
        sha256: str | None = None,
        metadata: dict | None = None,
    ) -> AttitudeRecord:
        """Build a record from columns in degrees, skipping and counting NaN gaps.

        Raises
        ------
        IdentificationError
            Columns of unequal length, time not strictly increasing (after the
            gaps are removed), or nothing left.
        """
        where = source or "attitude"
        t = np.asarray(t_s, float)
        a = np.asarray(alpha_deg, float)
        b = None if beta_deg is None else np.asarray(beta_deg, float)
        if t.ndim != 1 or a.shape != t.shape or (b is not None and b.shape != t.shape):
            msg = f"{where}: t_s, alpha_deg (and beta_deg) must be columns of equal length"
            raise IdentificationError(msg)
        bad = ~np.isfinite(t) | ~np.isfinite(a)
        if b is not None:
            bad |= ~np.isfinite(b)
        keep = ~bad
        if keep.sum() < 2:
            msg = f"{where}: no usable rows ({int(bad.sum())} of {t.size} are NaN/inf)"
            raise IdentificationError(msg)
        tk = t[keep]
        dt = np.diff(tk)
        if (dt <= 0).any():
            k = int(np.flatnonzero(dt <= 0)[0])
            row = int(np.flatnonzero(keep)[k + 1])
            msg = (
                f"{where}: t_s is not strictly increasing at row {row + 1} of the data "
                f"(t = {tk[k]:.9g} s then {tk[k + 1]:.9g} s); sort the table by time and "
                "remove duplicate frames"
            )
            raise IdentificationError(msg)
        return cls(
            t_s=tk,
            alpha_rad=np.deg2rad(a[keep]),
            beta_rad=None if b is None else np.deg2rad(b[keep]),
            source=source,
            sha256=sha256,
            n_rows=int(t.size),
            n_skipped=int(bad.sum()),
            n_gaps=_count_runs(bad),
            metadata=dict(metadata or {}),
        )

    @property
    def label(self) -> str:
        """A short name: the file's stem, or ``"test"``."""
        if self.source is None:
            return "test"
        from pathlib import PurePath

        return PurePath(self.source).stem
