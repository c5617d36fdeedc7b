"""The kernel's disk cache: folder, keys, atomic writes, bad and read-only files."""

import hashlib
import os

import numpy as np
import pytest

from probrob.sim.cache import cache_folder, cached, default_cache_dir, digest


def _save(value, path):
    np.savez(path, value=value)


def _load(path):
    with np.load(path, allow_pickle=False) as d:
        return d["value"]


def test_built_once_then_loaded(tmp_path):
    built = []

    def build():
        built.append(1)
        return np.arange(5.0)

    path = tmp_path / "sub" / "thing.npz"
    first = cached(path, _load, build, _save)
    again = cached(path, _load, build, _save)
    np.testing.assert_array_equal(first, again)
    assert built == [1] and path.is_file()
    assert not list(path.parent.glob("*.tmp.npz"))            # no temporary file left behind


def test_a_file_load_refuses_is_built_again(tmp_path):
    path = tmp_path / "thing.npz"
    path.write_bytes(b"not an npz")
    value = cached(path, _load, lambda: np.ones(3), _save)
    np.testing.assert_array_equal(value, np.ones(3))
    np.testing.assert_array_equal(_load(path), np.ones(3))    # replaced by the good one


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_a_read_only_cache_gives_the_value_uncached(tmp_path):
    tmp_path.chmod(0o500)
    try:
        value = cached(tmp_path / "x.npz", _load, lambda: np.zeros(2), _save)
    finally:
        tmp_path.chmod(0o700)
    np.testing.assert_array_equal(value, np.zeros(2))
    assert not list(tmp_path.iterdir())


def test_digest_is_sha1_of_the_parts_in_order():
    expected = hashlib.sha1(b"ab" + repr((1.5, "c")).encode()).hexdigest()[:16]
    assert digest(b"a", b"b", (1.5, "c")) == digest(b"ab", (1.5, "c")) == expected
    assert digest(b"b", b"a") != digest(b"a", b"b")


def test_cache_folder_prefers_the_given_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("PROBROB_CACHE_DIR", str(tmp_path / "env"))
    assert default_cache_dir() == tmp_path / "env"
    assert cache_folder(None, "tracking") == tmp_path / "env" / "tracking"
    assert cache_folder(tmp_path / "mine", "tracking") == tmp_path / "mine"
    monkeypatch.delenv("PROBROB_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_folder(None) == tmp_path / "xdg" / "probrob"
