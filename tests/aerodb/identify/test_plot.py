"""The fit figure's residual panel shows α_measured − α_model over the window."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from aerodb.identify import AttitudeRecord, identify  # noqa: E402
from aerodb.identify.plot import draw_fit, draw_residuals  # noqa: E402

from .conftest import damped  # noqa: E402


def test_residuals_are_the_data_minus_the_eq12_model(paper_flow, paper_ref):
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 0.4, 1.0 / 2000.0)
    sigma = 0.004  # deg of white noise
    alpha = damped(t, -11.09, 2 * np.pi * 29.86) + sigma * rng.standard_normal(t.size)
    res = identify(AttitudeRecord.from_arrays(t, alpha), paper_flow, paper_ref, n_bootstrap=0)
    fig, (ax, axr) = plt.subplots(2, 1)
    draw_fit(ax, res, t, alpha)
    draw_residuals(axr, res, t, alpha)
    x, y = axr.lines[0].get_xdata(), axr.lines[0].get_ydata()
    w = res.fits["planar"].window
    sel = (t >= w.t_start_s) & (t <= w.t_end_s)
    np.testing.assert_array_equal(x, t[sel])
    np.testing.assert_allclose(y, alpha[sel] - np.rad2deg(res.fits["planar"].model(t[sel])),
                               rtol=0, atol=1e-12)
    # the fit leaves the noise: its RMS is the noise's, within sampling error
    assert np.sqrt(np.mean(y**2)) == pytest.approx(sigma, rel=0.1)
    plt.close(fig)


def test_identification_to_frame_holds_the_estimates(paper_flow, paper_ref):
    t = np.arange(0.0, 0.4, 1.0 / 2000.0)
    alpha = damped(t, -11.09, 2 * np.pi * 29.86) + 0.004 * np.random.default_rng(1).standard_normal(t.size)
    res = identify(AttitudeRecord.from_arrays(t, alpha), paper_flow, paper_ref, n_bootstrap=0)
    df = res.to_frame().set_index("quantity")
    assert df.loc["frequency_hz", "value"] == pytest.approx(29.86, rel=1e-3)  # the truth
    assert df.loc["cm_alpha", "value"] == res["cm_alpha"].value
    assert df.loc["cm_alpha", "unit"] == "1/rad" and (df["sigma"] > 0).all()
    lo, hi = df.loc["A_per_s", ["ci95_low", "ci95_high"]]
    assert lo < -11.09 < hi
