"""One colour per configuration in every figure of the report (issue 19)."""

from __future__ import annotations

import numpy as np
from matplotlib.colors import to_rgba

from aerodb.report.figures import (
    CONFIGURATION_COLOURS,
    base_pressure,
    configuration_colour,
    pressure_profiles,
)
from cfd_postproc.surface import Profile


def _profile(side: str, label: str, p: float) -> Profile:
    x = np.linspace(0.0, 0.2, 5)
    return Profile(x, np.full(5, p), side, label, "axial", radius=np.full(5, 0.02))


def test_a_configuration_keeps_its_colour_in_every_figure():
    assert configuration_colour("cavity α=2°") == CONFIGURATION_COLOURS["cavity"]
    assert configuration_colour("reference: base") == CONFIGURATION_COLOURS["reference"]
    assert configuration_colour("mine") == configuration_colour("mine α=1°")  # stable
    curves = {"reference": [_profile("upper", "body", 5e4), _profile("lower", "body", 6e4)],
              "cavity α=0°": [_profile("upper", "body", 5e4)],
              "cavity α=2°": [_profile("upper", "body", 5.5e4)]}
    fig = pressure_profiles(curves, p_inf=5e4, d_m=0.04, title="t")
    lines = {ln.get_label(): ln for ln in fig.axes[0].lines}
    cav = to_rgba(CONFIGURATION_COLOURS["cavity"])[:3]
    assert to_rgba(lines["cavity α=0°, upper"].get_color())[:3] == cav
    assert to_rgba(lines["cavity α=2°, upper"].get_color())[:3] == cav
    # two groups of one configuration: told apart by shade, not by another colour
    assert lines["cavity α=0°, upper"].get_alpha() != lines["cavity α=2°, upper"].get_alpha()
    base = base_pressure({"reference: base": _profile("base", "base", 3e4)}, p_inf=5e4,
                         d_m=0.04, title="b")
    ref = to_rgba(CONFIGURATION_COLOURS["reference"])[:3]
    assert to_rgba(base.axes[0].lines[0].get_color())[:3] == ref
    assert to_rgba(lines["reference, upper"].get_color())[:3] == ref


def test_base_pressure_keeps_to_the_disc_and_breaks_at_the_cavity_mouth():
    d = 0.04
    r = np.r_[np.linspace(-0.020, -0.014, 7), np.linspace(0.014, 0.020, 7), [0.026]]  # + a fin
    prof = Profile(r, np.full(r.size, 3e4), "base", "base", "radial")
    fig = base_pressure({"cavity: base": prof}, p_inf=5e4, d_m=d, title="b")
    x = fig.axes[0].lines[0].get_xdata()
    assert np.nanmax(np.abs(x)) <= 0.5 + 1e-9  # the fin's trailing edge (r = 0.65 d) is out
    gaps = np.flatnonzero(np.isnan(x))
    assert len(gaps) == 1 and x[gaps[0] - 1] < 0 < x[gaps[0] + 1]  # no line across the mouth
