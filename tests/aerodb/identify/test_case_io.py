"""The [model] and [flow] tables of a case file."""

from __future__ import annotations

import pytest

from aerodb.errors import ConfigError
from aerodb.identify.case_io import read_miro_case

CASE = """
[study]
name = "drev_isl_m2"          # not ours: ignored

[model]
d_m = 0.040
iy_kg_m2 = 9.3e-4

[flow]
mach = 2.0
p_pa = 51122.0
t_k = 166.7
"""


def test_reads_model_and_flow(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(CASE)
    flow, ref = read_miro_case(path)
    assert flow.p == 51122.0 and flow.mach == 2.0
    assert ref.d_m == 0.04 and ref.iy_kg_m2 == 9.3e-4 and ref.area_m2 is None


def test_stagnation_flow_and_area(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(
        CASE.replace("p_pa = 51122.0\nt_k = 166.7", "p0_pa = 4.1e5\nt0_k = 298.0").replace(
            "iy_kg_m2 = 9.3e-4", "iy_kg_m2 = 9.3e-4\narea_m2 = 1.3e-3"
        )
    )
    flow, ref = read_miro_case(path)
    assert flow.basis == "stagnation" and flow.t == pytest.approx(165.56, abs=0.01)
    assert ref.area == 1.3e-3


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (("d_m = 0.040\n", ""), "missing key 'd_m'"),
        (("iy_kg_m2 = 9.3e-4", "iy_kg_m2 = 'heavy'"), "'iy_kg_m2' must be a number"),
        (("mach = 2.0\n", ""), r"\[flow\]: missing key 'mach'"),
        (("[flow]", "[flaw]"), r"missing table \[flow\]"),
        (("d_m = 0.040", "d_m = -0.040"), "d_m must be a positive"),
        (("d_m = 0.040", "d_m = = 1"), "not valid TOML"),
    ],
)
def test_bad_case_files(tmp_path, edit, match):
    path = tmp_path / "case.toml"
    path.write_text(CASE.replace(*edit))
    with pytest.raises(ConfigError, match=match):
        read_miro_case(path)


def test_missing_case_file(tmp_path):
    with pytest.raises(ConfigError, match="no such case file"):
        read_miro_case(tmp_path / "nope.toml")


def test_miro_flow_overrides_the_cfd_flow(tmp_path):
    path = tmp_path / "case.toml"
    path.write_text(CASE + "\n[miro]\nflow = { mach = 2.0, p0_pa = 4.1e5, t0_k = 298.0 }\n")
    flow, _ = read_miro_case(path)
    assert flow.basis == "stagnation" and flow.p0 == pytest.approx(4.1e5)
    path.write_text(CASE + "\n[miro]\nflow = { mach = 2.0 }\n")
    with pytest.raises(ConfigError, match=r"\[miro\] flow: give either p_pa"):
        read_miro_case(path)
