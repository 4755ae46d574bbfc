"""Synthetic calibration views: the cube target rendered in both cameras, with the truth.

The recipe (TOML; ``aerodb stereo synth target``)::

    [rig]            # the paper's two-camera rig (preset "paper"); any key overrides
    preset = "paper" # the keyword arguments of aerodb.stereo.synthetic.raytrace.stereo_rig:
    image_size = [W, H]         # px
    pixel_pitch = ...           # m
    focal_length = ...          # m
    distance = ...              # m, camera to target
    angle_deg = ...             # deg
    distortion = [k1, k2, p1, p2, k3]
    [sensor]         # the fields of aerodb.stereo.synthetic.raytrace.Sensor
    bits = 12
    full_well_e = ...
    read_noise_e = ...
    blur_sigma_px = ...
    supersample = ...
    noise = true
    [target]
    square = 0.01               # m, side of a checkerboard square (default)
    squares = 12                # squares per side of a face (default)
    pick_noise_px = 1.0         # px, noise of the simulated manual picks (default)
    seed = 0

:func:`render_target_recipe` writes ``camera1``/``camera2`` images, ``target.toml``,
``picks.toml`` (true extreme corners plus ``pick_noise_px`` of noise),
``truth.json`` (the cameras) and ``corners_truth.csv`` (every inner corner's
true image position).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from aerodb.errors import ConfigError
from aerodb.stereo.calibration.calibfile import Calibration, save_calibration
from aerodb.stereo.calibration.target import cube_target, picks_to_toml, target_to_toml
from aerodb.stereo.geometry.camera import Camera
from aerodb.stereo.recordings.images import write_image
from aerodb.stereo.synthetic.raytrace import Sensor, render_target, stereo_rig

__all__ = ["render_target_recipe"]


def _table(recipe: Mapping[str, Any], key: str, known: set[str], source: str) -> dict:
    t = recipe.get(key, {})
    if not isinstance(t, dict):
        raise ConfigError(f"{source}: [{key}] must be a table")
    bad = set(t) - known
    if bad:
        raise ConfigError(
            f"{source}: unknown key(s) {sorted(bad)} in [{key}]; known: {sorted(known)}"
        )
    return t


def _rig_and_sensor(
    recipe: Mapping[str, Any], source: str, target_point: Any, view_direction: Any
) -> tuple[list[Camera], Sensor]:
    rig = _table(
        recipe,
        "rig",
        {
            "preset",
            "image_size",
            "pixel_pitch",
            "focal_length",
            "distance",
            "angle_deg",
            "distortion",
        },
        source,
    )
    if rig.get("preset", "paper") != "paper":
        raise ConfigError(
            f"{source}: [rig].preset must be 'paper' (the only preset), got {rig['preset']!r}"
        )
    kw = {k: rig[k] for k in ("pixel_pitch", "focal_length", "distance", "angle_deg") if k in rig}
    if "image_size" in rig:
        kw["image_size"] = tuple(rig["image_size"])
    if "distortion" in rig:
        kw["dist"] = rig["distortion"]
    cams = stereo_rig(target=target_point, view_direction=view_direction, **kw)
    sen = _table(
        recipe,
        "sensor",
        {"bits", "full_well_e", "read_noise_e", "blur_sigma_px", "supersample", "noise"},
        source,
    )
    try:
        sensor = Sensor(**sen)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{source}: [sensor]: {exc}") from exc
    return cams, sensor


def _write_image(path: Path, img: np.ndarray) -> Path:
    return write_image(path.with_suffix(".png" if img.dtype == np.uint8 else ".tif"), img)


def render_target_recipe(
    r: Mapping[str, Any],
    out: str | os.PathLike[str],
    *,
    where: str = "recipe",
    progress: Callable[[int, int], None] | None = None,
) -> Path:
    """Render the cube target of a recipe (module docstring) in both cameras, with the truth.

    Parameters
    ----------
    r : mapping
        The parsed recipe.
    out : path-like
        Folder to write (created).
    where : str
        The recipe's file, for messages.
    progress : callable, optional
        ``progress(cameras_done, cameras)`` after each camera's image (each is
        ray-traced, tens of seconds at the paper rig's 1024² px).

    Returns
    -------
    Path
        The folder written.

    Raises
    ------
    ConfigError
        An unknown table or key, or a value the rig or sensor refuses.
    """
    tt = _table(r, "target", {"square", "squares", "pick_noise_px"}, where)
    extra = set(r) - {"rig", "sensor", "target", "seed", "kind"}
    if extra:
        raise ConfigError(f"{where}: unknown table(s) {sorted(extra)}")
    tg = cube_target(float(tt.get("square", 0.01)), int(tt.get("squares", 12)))
    L = tg.faces[0].square * tg.faces[0].squares[0]
    cams, sensor = _rig_and_sensor(r, where, (0.35 * L,) * 3, (1.0, 1.0, 1.0))
    seed = int(r.get("seed", 0))
    rng = np.random.default_rng(seed)
    o = Path(out)
    o.mkdir(parents=True, exist_ok=True)
    (o / "target.toml").write_text(target_to_toml(tg), encoding="utf-8")
    picks = []
    with (o / "corners_truth.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(["camera", "face", "i", "j", "u", "v"])
        for k, cam in enumerate(cams):
            if progress is not None:
                progress(k, len(cams))
            img = render_target(cam, tg, sensor, seed=(seed, k))
            _write_image(o / cam.name, img)
            for f in tg.faces:
                uv = cam.project(f.points())
                for (i, j), (u, v) in zip(f.grid(), uv, strict=True):
                    w.writerow([cam.name, f.name, i, j, f"{u:.6f}", f"{v:.6f}"])
            picks.append(
                {
                    f.name: cam.project(f.extreme_points())
                    + rng.normal(0, float(tt.get("pick_noise_px", 1.0)), (4, 2))
                    for f in tg.faces
                }
            )
    if progress is not None:
        progress(len(cams), len(cams))
    (o / "picks.toml").write_text(picks_to_toml([c.name for c in cams], picks), encoding="utf-8")
    save_calibration(
        Calibration(cameras=cams, world="target frame (truth)", method="synth"),
        o / "truth.json",
    )
    return o
