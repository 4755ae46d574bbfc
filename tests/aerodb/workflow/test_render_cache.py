"""The shared render cache: outside the report folder, bounded, least recently used first."""

from __future__ import annotations

import os

from aerodb.workflow.cache import RENDER_CACHE_ENV, RENDER_CACHE_MAX_ENV, RenderCache


def _fill(folder, n_bytes):
    (folder / "cam1.mraw").write_bytes(b"\0" * n_bytes)


def test_prune_deletes_the_least_recently_used_first(tmp_path):
    cache = RenderCache(tmp_path / "r", max_bytes=2500)
    old, mid, new = (cache.folder(k * 16) for k in "abc")
    for i, d in enumerate((old, mid, new)):
        _fill(d, 1000)
        os.utime(d, (1000 + i, 1000 + i))  # a, then b, then c last used
    assert cache.prune(keep=new) == [old]  # 3000 > 2500: the oldest goes, then it fits
    assert sorted(p.name for p in (tmp_path / "r").iterdir()) == ["b" * 16, "c" * 16]
    cache.max_bytes = 0
    assert cache.prune(keep=new) == [mid]  # never the render in use
    assert new.is_dir()


def test_the_default_folder_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv(RENDER_CACHE_ENV, str(tmp_path / "x"))
    monkeypatch.setenv(RENDER_CACHE_MAX_ENV, "0.5")
    c = RenderCache.default()
    assert c.root == tmp_path / "x" and c.max_bytes == 500_000_000
    monkeypatch.delenv(RENDER_CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert RenderCache.default().root == tmp_path / "xdg" / "aerodb" / "renders"
