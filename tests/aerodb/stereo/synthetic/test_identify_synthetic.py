"""CLOSURE test: synthetic MiRo tests rendered, tracked and identified (issue 5's acceptance).

What it checks and against what: the recordings are rendered from the damped
sine of Eq 12 with the B = 2πf and A of the paper's tests #2 (dots) and #3
(Secchi markers); the renderer's truth is that f and A, so the test compares
the identified frequency and damping with them (the camera, tracking and fit
chain).  It is *not* a validation and not independent of the model: the motion
is Eq 12 itself, so a wrong model of the motion could not show here (issue 18).
The coefficients are then checked through the same Eqs 13-14 on both sides,
which closes the loop; Eqs 13-14 themselves are checked against the paper's
printed numbers in tests/aerodb/identify/test_multi.py.
"""

import concurrent.futures as cf

import numpy as np
import pytest

from aerodb.identify import (
    ModelReference,
    cm_alpha_from_b,
    cm_q_from_a,
    identify,
    read_attitude_record,
)
from aerodb.stereo.attitude.layout import read_layout
from aerodb.stereo.attitude.table import write_attitude
from aerodb.stereo.calibration.calibfile import load_calibration
from aerodb.stereo.recordings import open_recording
from aerodb.stereo.recordings.base import RecordingPair
from aerodb.stereo.synthetic.recipe import SyntheticRecipe, render_recipe
from aerodb.stereo.tracking.pipeline import track
from cfd_postproc.flow import FreeStream

FLOW = FreeStream.from_static(mach=2.0, p_pa=51122.0, t_k=166.7)
MODEL = ModelReference(d_m=0.040, iy_kg_m2=9.3e-4)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("markers", "frequency_hz", "damping_per_s"),
    [("dot", 29.86, -11.09), ("secchi", 29.53, -11.15)],
    ids=["test2-dots", "test3-secchi"],
)
def test_closure_tracking_and_identification_recover_the_rendered_motion(
    tmp_path, markers, frequency_hz, damping_per_s
):
    recipe = SyntheticRecipe(
        markers=markers, frequency_hz=frequency_hz, damping_per_s=damping_per_s, seed=11
    )
    with cf.ProcessPoolExecutor(2) as ex:
        rec = render_recipe(recipe, tmp_path / "rec", executor=ex)
    pair = RecordingPair(open_recording(rec.cam1), open_recording(rec.cam2))
    res = track(pair, load_calibration(rec.calibration), read_layout(rec.layout), workers=2)
    assert res.stats["valid_frames"] == rec.n_frames
    path = write_attitude(res.table, tmp_path / "attitude.parquet")
    result = identify(
        read_attitude_record(path),
        FLOW,
        MODEL,
        model="planar",
        t_start_s=recipe.t_perturbation_s,
        n_bootstrap=0,
    )
    # the renderer's truth, the motion itself: f [Hz] and A [1/s] of Eq 12
    assert result.estimates["frequency_hz"].value == pytest.approx(frequency_hz, rel=0.0025)
    assert result.estimates["A_per_s"].value == pytest.approx(damping_per_s, rel=0.05)
    # the same through Eqs 13-14 on both sides (closure, not an independent check)
    cm_alpha = cm_alpha_from_b(2 * np.pi * frequency_hz, FLOW, MODEL)
    cm_q = cm_q_from_a(damping_per_s, FLOW, MODEL)
    got_alpha = result.estimates["cm_alpha"].value
    got_q = result.estimates["cm_q"].value
    assert got_alpha == pytest.approx(cm_alpha, rel=0.005)
    assert got_q == pytest.approx(cm_q, rel=0.05)
    # the paper's own magnitudes: Cmα ≈ −4.5, Cmq ≈ −37 per rad
    assert -4.7 < cm_alpha < -4.3 and -39 < cm_q < -35
