"""The layer order of the packages (README "Layout"): no import circle, no import upwards.

The graph is read from the source with ``ast`` (imports inside functions
included), so the test sees what a reader of the code sees.
"""

from __future__ import annotations

import pytest

from tests.architecture.imports import cycles, imports, source_files

LAYERS: tuple[tuple[str, ...], ...] = (
    ("cfd_postproc",),  # standalone: never imports aerodb
    ("aerodb", "aerodb.errors", "aerodb._lazy"),  # the root package (version) and its errors
    ("aerodb.stereo", "aerodb.stereo.geometry"),  # the stereo face is lazy: it imports nothing
    ("aerodb.stereo.recordings",),
    ("aerodb.stereo.calibration",),
    ("aerodb.stereo.attitude",),
    ("aerodb.stereo.executors",),
    ("aerodb.stereo.tracking",),
    ("aerodb.stereo.synthetic",),
    ("aerodb.identify",),
    ("aerodb.db",),
    ("aerodb.report",),
    ("aerodb.workflow",),
    ("aerodb.cli", "aerodb.__main__"),  # the command lines: the only layer that sees them all
)
"""Lowest first.  A module may import the units of its own layer and of lower layers;
the circle test keeps the units of one layer from importing each other both ways."""


def unit(module: str) -> str:
    """The unit a module belongs to: the longest prefix named in :data:`LAYERS`."""
    parts = module.split(".")
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if any(name in layer for layer in LAYERS):
            return name
    raise AssertionError(f"{module}: in no layer of LAYERS; add its package there")


def rank(u: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if u in layer)


@pytest.fixture(scope="module")
def graph() -> dict[str, set[str]]:
    return imports(source_files())


def test_every_module_is_in_a_layer(graph):
    for m in graph:
        unit(m)


def test_no_import_circle(graph):
    assert cycles(graph) == []


def test_no_import_from_a_higher_layer(graph):
    upward = []
    for m, deps in graph.items():
        for d in deps:
            um, ud = unit(m), unit(d)
            if rank(ud) > rank(um):
                upward.append(f"{m} imports {d} ({ud}, layer {rank(ud)} > {rank(um)})")
    assert upward == []


def test_cfd_postproc_knows_nothing_of_aerodb(graph):
    leaks = [(m, d) for m, deps in graph.items() if m.startswith("cfd_postproc")
             for d in deps if d.startswith("aerodb")]
    assert leaks == []


def test_the_checker_sees_a_violation_and_a_circle():
    """The checks can fail: an upward import and a circle made up by hand are caught."""
    g = {"aerodb.stereo.geometry.camera": {"aerodb.stereo.tracking.chunk"},
         "aerodb.stereo.tracking.chunk": {"aerodb.stereo.geometry.camera"}}
    assert cycles(g) == [["aerodb.stereo.geometry.camera", "aerodb.stereo.tracking.chunk"]]
    assert rank(unit("aerodb.stereo.tracking.chunk")) > rank(unit("aerodb.stereo.geometry.camera"))
