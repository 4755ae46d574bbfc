import json

import numpy as np
import pytest

from aerodb.errors import ConfigError, InputFileError
from aerodb.stereo.calibration.calibfile import Calibration, load_calibration, save_calibration
from aerodb.stereo.synthetic.raytrace import paper_rig


def test_round_trip(tmp_path):
    c1, c2 = paper_rig(dist=[0.01, -0.002, 0, 0, 0])
    cal = Calibration(
        cameras=(c1, c2),
        rms_px=(0.1, 0.2),
        sigma=({"alpha_u": 1.5}, {}),
        stereo_rms_px=0.15,
        method="synth",
    )
    p = save_calibration(cal, tmp_path / "calib.json")
    back = load_calibration(p)
    for a, b in zip(cal.cameras, back.cameras, strict=True):
        np.testing.assert_array_equal(a.K, b.K)
        np.testing.assert_array_equal(a.R, b.R)
        np.testing.assert_array_equal(a.t, b.t)
        np.testing.assert_array_equal(a.dist, b.dist)
        assert a.image_size == b.image_size and a.name == b.name
    assert back.rms_px == (0.1, 0.2) and back.sigma[0] == {"alpha_u": 1.5}
    assert back.stereo_rms_px == 0.15
    # the paper's setup: 30° between the axes, 1.2 m away -> 2·1.2·sin 15°
    assert back.baseline == pytest.approx(2 * 1.2 * np.sin(np.radians(15)), rel=1e-12)
    assert back.relative_rotation_deg == pytest.approx(30.0, abs=1e-9)


def _write(tmp_path, data):
    p = tmp_path / "c.json"
    p.write_text(json.dumps(data) if not isinstance(data, str) else data)
    return p


def test_malformed(tmp_path):
    c1, _ = paper_rig()
    good = json.loads(
        json.dumps(
            {
                "cameras": [
                    {
                        "name": "a",
                        "image_size": [10, 10],
                        "K": c1.K.tolist(),
                        "R": c1.R.tolist(),
                        "t": c1.t.tolist(),
                    }
                ]
            }
        )
    )
    with pytest.raises(InputFileError, match="line 1"):
        load_calibration(_write(tmp_path, "{"))
    with pytest.raises(InputFileError, match="cannot read"):
        load_calibration(tmp_path / "missing.json")
    with pytest.raises(ConfigError, match="'cameras' must be a non-empty list"):
        load_calibration(_write(tmp_path, {"cameras": []}))
    bad = json.loads(json.dumps(good))
    del bad["cameras"][0]["R"]
    with pytest.raises(ConfigError, match=r"cameras\[0\]: missing key\(s\) \['R'\]"):
        load_calibration(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["cameras"][0]["K"] = [[1, 2], [3, 4]]
    with pytest.raises(ConfigError, match=r"cameras\[0\].K: expected shape \(3, 3\)"):
        load_calibration(_write(tmp_path, bad))
    bad = json.loads(json.dumps(good))
    bad["cameras"][0]["R"] = np.diag([1, 1, -1.0]).tolist()
    with pytest.raises(ConfigError, match="proper rotation"):
        load_calibration(_write(tmp_path, bad))
    bad = dict(good, length_unit="mm")
    with pytest.raises(ConfigError, match="length_unit must be 'm'"):
        load_calibration(_write(tmp_path, bad))
    assert load_calibration(_write(tmp_path, good)).cameras[0].name == "a"
