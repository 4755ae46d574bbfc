import numpy as np
import pytest

from aerodb.errors import ConfigError, InputFileError
from aerodb.stereo.calibration.target import (
    board_target,
    cube_target,
    load_picks,
    load_target,
    picks_to_toml,
    target_to_toml,
)


def test_cube_geometry():
    t = cube_target(0.01, 8)
    assert t.n_points == 3 * 49
    pts = t.points()
    # each face lies in its coordinate plane, inner corners strictly inside (0, 0.08)
    for f, axis in zip(t.faces, (2, 0, 1), strict=True):
        p = f.points()
        np.testing.assert_array_equal(p[:, axis], 0)
        assert p.max() == pytest.approx(0.07) and np.sort(np.unique(p))[1] == pytest.approx(0.01)
    assert np.linalg.matrix_rank(pts - pts.mean(0)) == 3  # not coplanar
    np.testing.assert_allclose(
        t.face("floor").extreme_points(),
        [[0.01, 0.01, 0], [0.07, 0.01, 0], [0.07, 0.07, 0], [0.01, 0.07, 0]],
    )


def test_board_ordering():
    p = board_target(9, 6, 0.025).points()
    assert p.shape == (54, 3)
    np.testing.assert_allclose(p[1] - p[0], [0.025, 0, 0])  # i fastest
    np.testing.assert_allclose(p[9] - p[0], [0, 0.025, 0])


def test_target_toml_round_trip(tmp_path):
    t = cube_target(0.0125, 10)
    path = tmp_path / "t.toml"
    path.write_text(target_to_toml(t))
    back = load_target(path)
    np.testing.assert_allclose(back.points(), t.points())
    assert [f.first for f in back.faces] == [f.first for f in t.faces]


def test_picks_round_trip(tmp_path):
    pk = [
        {"floor": np.arange(8.0).reshape(4, 2), "wall_x": np.ones((4, 2))},
        {"floor": np.zeros((4, 2))},
    ]
    path = tmp_path / "p.toml"
    path.write_text(picks_to_toml(["cam1", "cam2"], pk))
    back = load_picks(path)
    assert back.cameras == ("cam1", "cam2")
    np.testing.assert_allclose(back.for_camera(0)["floor"], pk[0]["floor"])
    with pytest.raises(ConfigError, match="no camera #3"):
        back.for_camera(2)


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("square = -1\n[[faces]]\n", "'square' must be a positive number"),
        ("square = 0.01\n", r"needs at least one \[\[faces\]\]"),
        (
            "square = 0.01\n[[faces]]\nname='a'\norigin=[0,0,0]\nu=[1,0,0]\nv=[1,0,0]\nsquares=[4,4]\n",
            "orthonormal",
        ),
        (
            "square = 0.01\n[[faces]]\nname='a'\norigin=[0,0,0]\nu=[1,0,0]\nv=[0,1,0]\nsquares=[1,4]\n",
            "two integers ≥ 2",
        ),
        (
            "square = 0.01\n[[faces]]\nname='a'\nu=[1,0,0]\nv=[0,1,0]\nsquares=[4,4]\n",
            r"missing key\(s\) \['origin'\]",
        ),
        ("square = 0.01\ncolour = 'red'\n", "unknown key"),
    ],
)
def test_bad_target(tmp_path, text, match):
    p = tmp_path / "t.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match):
        load_target(p)


def test_bad_toml_and_picks(tmp_path):
    p = tmp_path / "t.toml"
    p.write_text("square = \n")
    with pytest.raises(InputFileError, match="not valid TOML"):
        load_target(p)
    p.write_text("[cam1]\nfloor = [[1, 2], [3, 4]]\n")
    with pytest.raises(ConfigError, match=r"expected 4 pairs \[u, v\]"):
        load_picks(p)
