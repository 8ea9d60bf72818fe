"""The content-addressed store (granpipe.store): computed once, reused, remade when damaged."""

import os

import pytest

from granpipe import store


def writer(calls):
    def make(path):
        calls.append(path)
        path.write_text("result")
    return make


def readable(path):
    return path.read_text() == "result"


def test_keys_ignore_key_order_and_see_every_value():
    a = store.recipe_key({"scene": {"N": 5, "phi": 0.5}, "code": "abc"})
    assert a == store.recipe_key({"code": "abc", "scene": {"phi": 0.5, "N": 5}})
    assert a != store.recipe_key({"scene": {"N": 5, "phi": 0.5000001}, "code": "abc"})
    assert a != store.recipe_key({"scene": {"N": 5, "phi": 0.5}, "code": "abd"})
    assert len(a) == 64


def test_a_result_is_made_once_and_then_linked(tmp_path):
    calls = []
    recipe = {"scene": 1}
    assert store.fetch_or_make(tmp_path / "store", "runs", recipe, tmp_path / "a" / "x.nc",
                               writer(calls), readable)
    assert not store.fetch_or_make(tmp_path / "store", "runs", recipe, tmp_path / "b" / "x.nc",
                                   writer(calls), readable)
    assert len(calls) == 1
    entry = store.entry_path(tmp_path / "store", "runs", store.recipe_key(recipe))
    assert os.path.samefile(entry, tmp_path / "b" / "x.nc")     # a hard link, no second copy
    assert (tmp_path / "a" / "x.nc").read_text() == "result"


def test_a_damaged_entry_is_made_again(tmp_path):
    calls = []
    recipe = {"scene": 2}
    store.fetch_or_make(tmp_path, "runs", recipe, tmp_path / "out.nc", writer(calls), readable)
    store.entry_path(tmp_path, "runs", store.recipe_key(recipe)).write_text("garbage")
    (tmp_path / "out.nc").unlink()
    assert store.fetch_or_make(tmp_path, "runs", recipe, tmp_path / "out.nc", writer(calls), readable)
    assert len(calls) == 2 and (tmp_path / "out.nc").read_text() == "result"


def test_without_hard_links_the_entry_is_copied(tmp_path, monkeypatch):
    def no_links(*args):
        raise OSError("cross-device link")
    monkeypatch.setattr(os, "link", no_links)
    store.fetch_or_make(tmp_path, "runs", {"scene": 3}, tmp_path / "out.nc", writer([]), readable)
    assert (tmp_path / "out.nc").read_text() == "result"
    assert not os.path.samefile(store.entry_path(tmp_path, "runs", store.recipe_key({"scene": 3})),
                                tmp_path / "out.nc")


def test_a_failed_make_leaves_nothing(tmp_path):
    def broken(path):
        raise RuntimeError("kernel fault")
    with pytest.raises(RuntimeError):
        store.fetch_or_make(tmp_path, "runs", {"scene": 4}, tmp_path / "out.nc", broken, readable)
    assert not (tmp_path / "out.nc").exists()
    assert not list(tmp_path.rglob("*.nc"))
