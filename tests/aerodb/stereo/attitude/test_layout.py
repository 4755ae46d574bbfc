"""Marker layouts: TOML parsing, body-axis conversion, validation, round trip, generator."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from aerodb.errors import ConfigError, LayoutError
from aerodb.stereo.attitude.layout import (
    MarkerLayout,
    format_layout,
    parse_layout,
    read_layout,
    revolution_layout,
    write_layout,
)

LAYOUT = """
name = "four markers"
cameras = ["left", "right"]
size_m = 0.004

[[marker]]
id = "A"
kind = "secchi"
xyz_m = [0.05, 0.0, -0.02]
normal = [0.0, 0.0, -2.0]

[[marker]]
id = 7
kind = "dot"
xyz_m = [0.05, 0.02, 0.0]
cameras = ["right"]
size_m = 0.003

[[marker]]
id = "C"
kind = "secchi"
xyz_m = [-0.03, 0.0, 0.02]

[[marker]]
id = "D"
kind = "secchi"
xyz_m = [-0.03, -0.02, 0.0]
cameras = ["left"]
"""


def test_parse_layout() -> None:
    lay = parse_layout(LAYOUT, "model.toml")
    assert lay.ids == ("A", "7", "C", "D")
    assert lay.kinds == ("secchi", "dot", "secchi", "secchi")
    assert lay.n_markers == len(lay) == 4
    np.testing.assert_array_equal(lay.xyz_m[1], [0.05, 0.02, 0.0])
    assert lay.cameras == ("left", "right")
    np.testing.assert_array_equal(lay.visible("left"), [True, False, True, True])
    np.testing.assert_array_equal(lay.visible("right"), [True, True, True, False])
    np.testing.assert_array_equal(lay.normals[0], [0.0, 0.0, -1.0])  # normalised
    assert np.isnan(lay.normals[2]).all()
    np.testing.assert_array_equal(lay.size_m, [0.004, 0.003, 0.004, 0.004])
    assert lay.index(7) == 1
    np.testing.assert_array_equal(lay.kind_mask("dot"), [False, True, False, False])
    assert lay.name == "four markers" and lay.source == "model.toml"
    with pytest.raises(ValueError, match="read-only"):
        lay.xyz_m[0, 0] = 1.0
    with pytest.raises(KeyError, match="no marker 'Z'"):
        lay.index("Z")
    sub = lay.subset(["D", "A", "C"])
    assert sub.ids == ("D", "A", "C")
    np.testing.assert_array_equal(sub.xyz_m[1], lay.xyz_m[0])


def test_body_axes_from_cad_coordinates() -> None:
    # CAD frame: axis along +Z towards the nose, Y up, origin at the base; the centre
    # of rotation 180.7 mm from the base (the paper's CG).
    text = """
[body]
nose = [0.0, 0.0, 1.0]
up = [0.0, 1.0, 0.0]
origin_m = [0.0, 0.0, 0.1807]

[[marker]]
id = "nose_top"
kind = "secchi"
xyz_m = [0.0, 0.02, 0.2307]
normal = [0.0, 1.0, 0.0]

[[marker]]
id = "starboard"
kind = "secchi"
xyz_m = [0.02, 0.0, 0.1807]

[[marker]]
id = "base_bottom"
kind = "secchi"
xyz_m = [0.0, -0.02, 0.0]
"""
    lay = parse_layout(text)
    # body axes: x nose, z down, y = z × x. With nose = +Z and down = −Y,
    # starboard = down × nose = (−Y) × Z = −X.
    np.testing.assert_allclose(lay.xyz_m[0], [0.05, 0.0, -0.02], atol=1e-15)
    np.testing.assert_allclose(lay.xyz_m[1], [0.0, -0.02, 0.0], atol=1e-15)
    np.testing.assert_allclose(lay.xyz_m[2], [-0.1807, 0.0, 0.02], atol=1e-15)
    np.testing.assert_allclose(lay.normals[0], [0.0, 0.0, -1.0], atol=1e-15)


def test_round_trip_through_toml(tmp_path: Path) -> None:
    lay = parse_layout(LAYOUT)
    path = write_layout(lay, tmp_path / "sub" / "layout.toml")
    back = read_layout(path)
    assert back.ids == lay.ids and back.kinds == lay.kinds and back.cameras == lay.cameras
    np.testing.assert_array_equal(back.xyz_m, lay.xyz_m)
    np.testing.assert_array_equal(back.visibility, lay.visibility)
    np.testing.assert_array_equal(back.normals, lay.normals)
    np.testing.assert_array_equal(back.size_m, lay.size_m)
    assert back.source == str(path)
    assert format_layout(back) == format_layout(lay)


def _markers(n: int) -> str:
    return "".join(
        f'[[marker]]\nid = "m{k}"\nkind = "dot"\nxyz_m = [{0.01 * k}, {0.02 * (k % 2)}, 0.0]\n'
        for k in range(n)
    )


@pytest.mark.parametrize(
    ("text", "error", "match"),
    [
        (_markers(2), LayoutError, r"bad\.toml: 2 marker\(s\) in the layout; .* at least 3"),
        ("name = 'x'\n", LayoutError, r"no \[\[marker\]\] entries"),
        (
            '[[marker]]\nid = "a"\nkind = "dot"\nxyz_m = [0.0, 0.0, 0.0]\n'
            '[[marker]]\nid = "b"\nkind = "dot"\nxyz_m = [0.01, 0.0, 0.0]\n'
            '[[marker]]\nid = "c"\nkind = "dot"\nxyz_m = [0.03, 0.0, 0.0]\n',
            LayoutError,
            "collinear",
        ),
        (_markers(3).replace('"m2"', '"m1"'), LayoutError, "duplicate marker id 'm1'"),
        (
            _markers(3).replace("xyz_m = [0.02, 0.0", "xyz_m = [0.02"),
            ConfigError,
            r"marker\[2\]\.xyz_m: expected 3 numbers",
        ),
        (
            _markers(3).replace('kind = "dot"', 'kind = "cross"', 1),
            ConfigError,
            r"marker\[0\]\.kind: expected one of dot, secchi, got 'cross'",
        ),
        (_markers(3).replace('id = "m1"\n', ""), ConfigError, r"marker\[1\]\.id: missing"),
        (
            _markers(3).replace('id = "m0"', 'id = "m0"\ncolour = "red"'),
            ConfigError,
            r"marker\[0\]\.colour: unknown key",
        ),
        ("scale = 2\n" + _markers(3), ConfigError, "scale: unknown key"),
        (
            _markers(3).replace('id = "m0"', 'id = "m0"\ncameras = ["cam3"]'),
            LayoutError,
            r"marker\[0\]\.cameras: unknown camera 'cam3'",
        ),
        (
            "[body]\nnose = [1.0, 0.0, 0.0]\nup = [0.1, 0.0, 1.0]\n" + _markers(3),
            LayoutError,
            "nose and up/down are not perpendicular",
        ),
        (
            "[body]\nup = [0.0, 0.0, 1.0]\ndown = [0.0, 0.0, 1.0]\n" + _markers(3),
            ConfigError,
            "either 'up' or 'down'",
        ),
        (
            _markers(3).replace('id = "m0"', 'id = "m0"\nsize_m = -1.0'),
            ConfigError,
            r"marker\[0\]\.size_m: expected a positive length",
        ),
        ("[[marker]\n", ConfigError, "not valid TOML"),
    ],
)
def test_layout_errors_name_the_key(text: str, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        parse_layout(text, "bad.toml")


def test_missing_layout_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"absent\.toml: cannot read the layout"):
        read_layout(tmp_path / "absent.toml")


def test_dataclass_validation() -> None:
    xyz = np.array([[0.0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]])
    with pytest.raises(LayoutError, match="xyz_m must be"):
        MarkerLayout(("a", "b", "c"), ("dot",) * 3, xyz[:2])
    with pytest.raises(LayoutError, match="not finite"):
        MarkerLayout(("a", "b", "c"), ("dot",) * 3, np.where(xyz == 0.01, np.nan, xyz))
    lay = MarkerLayout(("a", "b", "c"), ("dot",) * 3, xyz)
    with pytest.raises(LayoutError, match="at least 3"):
        lay.subset(["a", "b"])


def test_revolution_layout_geometry() -> None:
    stations = [0.06, 0.0, -0.08]
    radii = [0.015, 0.02, 0.02]
    lay = revolution_layout(stations, radii, [0, 90, 180, 270], size_m=0.004)
    assert lay.n_markers == 12
    assert lay.ids[:2] == ("M00_00", "M00_01")
    r = np.hypot(lay.xyz_m[:, 1], lay.xyz_m[:, 2])
    np.testing.assert_allclose(r, np.repeat(radii, 4))
    np.testing.assert_array_equal(lay.xyz_m[:, 0], np.repeat(stations, 4))
    # φ = 0 on top (−z_b), φ = 90° to starboard (+y_b)
    np.testing.assert_allclose(lay.xyz_m[0], [0.06, 0.0, -0.015])
    np.testing.assert_allclose(lay.xyz_m[1], [0.06, 0.015, 0.0], atol=1e-18)
    # normals radial, outward, unit
    radial = lay.xyz_m.copy()
    radial[:, 0] = 0.0
    np.testing.assert_allclose(lay.normals, radial / r[:, None], atol=1e-15)


def test_revolution_layout_per_station_angles_and_visibility() -> None:
    lay = revolution_layout(
        [0.05, -0.05],
        0.02,
        [[0, 120, 240], [60, 180, 300]],
        camera_directions={"cam1": [0.0, 0.5, -1.0], "cam2": [0.0, -0.5, -1.0]},
        max_view_angle_deg=80.0,
        kind="dot",
    )
    assert lay.n_markers == 6 and set(lay.kinds) == {"dot"}
    # expected visibility from the angle between normal and camera direction, by hand
    for c, d in (("cam1", [0.0, 0.5, -1.0]), ("cam2", [0.0, -0.5, -1.0])):
        d = np.asarray(d) / np.linalg.norm(d)
        phis = np.radians([0, 120, 240, 60, 180, 300])
        normals = np.stack([np.zeros(6), np.sin(phis), -np.cos(phis)], axis=1)
        angle = np.degrees(np.arccos(normals @ d))
        np.testing.assert_array_equal(lay.visible(c), angle <= 80.0)
    assert lay.visible("cam1").sum() < 6
    with pytest.raises(ValueError, match="3 lists of angles for 2 stations"):
        revolution_layout([0.05, -0.05], 0.02, [[0.0], [90.0], [180.0]])
    assert math.isnan(lay.size_m[0])
