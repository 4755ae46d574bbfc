"""Where a run writes its report is not what it stores: another --out makes no commit."""

from __future__ import annotations

from aerodb.db.store import open_db
from aerodb.workflow.run import run_study

from .test_miro import _case


def test_rerun_with_another_out_dir_makes_no_commit(tmp_path, monkeypatch):
    case = _case(tmp_path)
    db = f"sqlite:///{tmp_path / 'db.sqlite'}"
    first = run_study(case, db_url=db, out_dir=tmp_path / "a", workers=2)
    assert first.ingest.commit is not None

    def no_render(*args, **kwargs):
        raise AssertionError("rendered again: the shared render cache was not used")

    # another --out has no step cache of its own: the renders come from the shared cache
    monkeypatch.setattr("aerodb.stereo.synthetic.recipe.render_recipe", no_render)
    second = run_study(case, db_url=db, out_dir=tmp_path / "b", workers=2)
    assert second.ingest.commit is None  # same inputs by content: nothing changed
    with open_db(db) as d:
        assert len(d.log()) == 1
    with open_db(db) as d:
        paths = [p for (p,) in d.execute("SELECT path FROM provenance_inputs").fetchall()]
    assert paths and not any(str(tmp_path / "a") in p for p in paths)
