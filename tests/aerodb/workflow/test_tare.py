"""A MiRo test's ``tare`` key in case.toml: the pair frames that define the tunnel axes."""

from __future__ import annotations

import numpy as np
import pytest

from aerodb.errors import ConfigError
from aerodb.stereo.attitude.table import table_rotations
from aerodb.stereo.geometry.rotations import mean_rotation
from aerodb.workflow.run import run_study
from aerodb.workflow.studycase import load_study_case

from .test_miro import _case


def _with_tare(case, value: str):
    text = (case / "case.toml").read_text()
    (case / "case.toml").write_text(text.replace('t_start_s = 0.025\n',
                                                 f't_start_s = 0.025\ntare = {value}\n', 1))
    return case


def test_bad_tare_is_refused_naming_the_key(tmp_path):
    case = _with_tare(_case(tmp_path), "[5, 2]")
    with pytest.raises(ConfigError, match=r"key 'tare' must be \[a, b\] with 0 <= a < b"):
        load_study_case(case)


def test_aerodb_run_tares_the_attitude_table(tmp_path):
    """The mean attitude over the tare frames is zero in the tared table (the definition of
    the tare axes), and it differs from the untared table by that rotation."""
    case = _with_tare(_case(tmp_path), "[0, 20]")
    assert load_study_case(case).miro_tests[0].tare == (0, 20)
    res = run_study(case, db_url=f"sqlite:///{tmp_path / 'db.sqlite'}", out_dir=tmp_path / "r",
                    workers=2)
    table = res.miro.tests[0].attitude
    rest = table[(table["frame"] >= 0) & (table["frame"] < 20)]
    np.testing.assert_allclose(mean_rotation(table_rotations(rest)), np.eye(3), atol=1e-9)
    assert res.miro.tests[0].identification["cm_alpha"].value < 0
