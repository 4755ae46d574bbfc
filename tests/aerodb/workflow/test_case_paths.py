"""Issue 21, paths of ``case.toml``: confined to the case folder unless the case says
``allow_outside = true``, and an error about a foreign file never quotes its contents.

The mutation class: a path of the case replaced by one that climbs out of the folder
(``../../../../etc/hostname``), by an absolute path, or by a symbolic link that leads out.
"""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from aerodb.errors import AerodbError, ConfigError, RecordingHeaderError
from aerodb.stereo.recordings.mraw import read_photron_header
from aerodb.workflow.studycase import load_study_case

from ...cfd_postproc.synthetic import write_synthetic_case

SECRET = "TOP-SECRET-LINE-7f3a"

TABLE = """
[defaults]
model = "cone-cylinder"
mach = 2.0
ref_length_m = 0.04
ref_area_m2 = 1.2566370614359172e-3
grade = "printed"
source_kind = "wind_tunnel"
unit = "1"
[[value]]
coefficient = "CX0"
value = 0.5
[regress]
kind = "validation"
"""


@pytest.fixture
def case(tmp_path: Path) -> Path:
    folder = tmp_path / "study" / "case"
    folder.mkdir(parents=True)
    write_synthetic_case(folder)
    outside = tmp_path / "study" / "shared"
    outside.mkdir()
    (outside / "t.toml").write_text(TABLE, encoding="utf-8")
    (outside / "hostname").write_text(SECRET + "\nmore\n", encoding="utf-8")
    return folder


def _add(case: Path, text: str, *, top: str = "") -> None:
    toml = case / "case.toml"
    toml.write_text(top + toml.read_text(encoding="utf-8") + textwrap.dedent(text),
                    encoding="utf-8")


def test_the_intact_case_loads(case):
    assert load_study_case(case).cfd.configurations[0].runs[0].surface == case / "aoa0.vtk"


@pytest.mark.parametrize("path", ["../shared/t.toml", "../../study/shared/t.toml", "ABS"])
def test_a_regression_table_outside_the_case_is_refused(case, path):
    if path == "ABS":
        path = str(case.parent / "shared" / "t.toml")
    _add(case, f'[regression]\nvalidation = ["{path}"]\n')
    with pytest.raises(ConfigError, match="resolves outside the case folder") as exc:
        load_study_case(case)
    assert "validation" in str(exc.value) and "allow_outside = true" in str(exc.value)


def test_allow_outside_lets_the_case_say_so(case):
    _add(case, '[regression]\nvalidation = ["../shared/t.toml"]\n', top="allow_outside = true\n")
    loaded = load_study_case(case)
    assert loaded.references == ((case.parent / "shared" / "t.toml").resolve(),)


def test_allow_outside_must_be_a_boolean(case):
    _add(case, "", top='allow_outside = "yes"\n')
    with pytest.raises(ConfigError, match="allow_outside must be true or false"):
        load_study_case(case)


def test_a_link_the_folder_holds_is_followed_but_not_climbed_out_of(case):
    """A symbolic link in the case folder is the folder's choice (the bundled checks link
    another case's CFD); ``..`` through it must not lead out."""
    (case / "ref").symlink_to(case.parent / "shared")
    _add(case, '[regression]\nvalidation = ["ref/t.toml"]\n')
    assert load_study_case(case).references == ((case.parent / "shared" / "t.toml").resolve(),)
    (case.parent / "shared" / "sub").mkdir()
    (case / "deep").symlink_to(case.parent / "shared" / "sub")
    toml = case / "case.toml"
    toml.write_text(toml.read_text(encoding="utf-8").replace("ref/t.toml", "deep/../t.toml"),
                    encoding="utf-8")
    with pytest.raises(ConfigError, match="resolves outside the case folder"):
        load_study_case(case)  # lexically inside, but .. through the link leads out


def test_a_cfd_export_outside_the_case_is_refused_before_it_is_read(case):
    toml = case / "case.toml"
    toml.write_text(toml.read_text(encoding="utf-8").replace(
        'surface = "aoa1.vtk"', 'surface = "../../../../../../../../etc/hostname"'),
        encoding="utf-8")
    with pytest.raises(ConfigError, match=r"runs\[1\].*surface.*resolves outside") as exc:
        load_study_case(case)
    assert "hostname" in str(exc.value)  # the path as written is named ...


@pytest.mark.parametrize("key", ["calibration", "layout", "cam1"])
def test_a_miro_test_file_outside_the_case_is_refused(case, key):
    files = {"calibration": "calib.json", "layout": "layout.toml", "cam1": "c1.cih",
             "cam2": "c2.cih"}
    for name in files.values():
        (case / name).write_text("x\n", encoding="utf-8")
    files[key] = "../shared/hostname"
    entries = "\n".join(f'{k} = "{v}"' for k, v in files.items())
    _add(case, f'[miro]\n[[miro.tests]]\nname = "t1"\nmarkers = "dot"\n{entries}\n')
    with pytest.raises(ConfigError, match=rf"{key} = '../shared/hostname' resolves outside"):
        load_study_case(case)


def test_a_foreign_file_as_a_regression_table_is_not_quoted(case):
    _add(case, '[regression]\nvalidation = ["../shared/hostname"]\n', top="allow_outside = true\n")
    with pytest.raises(AerodbError) as exc:
        load_study_case(case)
    assert SECRET not in str(exc.value)


@pytest.mark.parametrize("text", [SECRET + "\n", f"{SECRET} : value\nother : x\n", SECRET])
def test_a_foreign_file_as_a_recording_header_is_not_quoted(tmp_path, text):
    """The defect: the error quoted the first line of ``/etc/hostname``."""
    p = tmp_path / "cam1.cih"
    p.write_text(text, encoding="utf-8")
    with pytest.raises(RecordingHeaderError) as exc:
        read_photron_header(p)
    assert SECRET not in str(exc.value) and str(p) in str(exc.value)
