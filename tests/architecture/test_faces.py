"""The package faces (curated ``__init__.py``) name every public name of their modules.

A face lists its names by hand (so ``import aerodb.stereo.tracking`` imports
nothing until a name is used); this test keeps the lists equal to the modules'
own ``__all__``, so a new public function cannot be left out of its face.
"""

from __future__ import annotations

import importlib

import pytest

STAGES = ("geometry", "recordings", "calibration", "attitude", "tracking", "synthetic")


@pytest.mark.parametrize("stage", STAGES)
def test_a_stage_face_names_exactly_its_modules_public_names(stage):
    face = importlib.import_module(f"aerodb.stereo.{stage}")
    modules = {n for n in dir(face) if n not in face.__all__}
    declared = set()
    for name in modules:
        mod = importlib.import_module(f"aerodb.stereo.{stage}.{name}")
        declared |= set(mod.__all__)
    assert set(face.__all__) == declared
    for name in face.__all__:  # each resolves, to the object its module defines
        obj = getattr(face, name)
        assert any(getattr(importlib.import_module(f"aerodb.stereo.{stage}.{m}"), name, None)
                   is obj for m in modules)


def test_the_stereo_face_resolves_every_name():
    import aerodb.stereo as stereo

    for name in stereo.__all__:
        assert getattr(stereo, name) is not None
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        stereo.nothing  # noqa: B018
