"""object_codebook caches the fitted PCA encoder: loading it gives the fitted embeddings and
codebook bit for bit, caches without the file still work, and the module split keeps every
name importable from probrob.sim.tracking."""

import shutil

import numpy as np
import pytest

import probrob.sim.tracking as tracking
import probrob.sim.tracking.codebook as tracking_codebook
from probrob.sim.paths import resolve_world_path
from probrob.sim.tracking.codebook import _training_crops, object_codebook
from probrob.sim.worldfile import read_world_file
from probrob.tracking import PCAEncoder, RotationGrid

GRID = RotationGrid(30.0)
SMALL = {"n_components": 16, "n_train": 300}


@pytest.fixture(scope="module")
def spec():
    return read_world_file(resolve_world_path("tracking_table"))


@pytest.fixture(scope="module")
def rendered(spec, tmp_path_factory):
    """A cache folder holding the cube's renders (rendered once for the module)."""
    folder = tmp_path_factory.mktemp("renders")
    object_codebook(spec, "cube", GRID, cache_dir=folder, **SMALL)
    return folder


@pytest.fixture
def cache(rendered, tmp_path):
    for f in rendered.glob("renders__*.npz"):
        shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _views(folder):
    (path,) = folder.glob("renders__cube__*.npz")
    with np.load(path, allow_pickle=False) as d:
        return np.array(d["crops"])


def test_loaded_pca_gives_the_fitted_embeddings_and_codebook_bit_for_bit(spec, cache):
    cb1, enc1, info1 = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    assert info1["cached"] == {"renders": True, "encoder": False, "codebook": False}
    (enc_file,) = cache.glob("pca_encoder__cube__*.npz")
    assert "__pca16-blas1-aug" in enc_file.name and enc_file.name.endswith("__s0n300.npz")
    cb2, enc2, info2 = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    assert info2["cached"] == {"renders": True, "encoder": True, "codebook": True}
    assert isinstance(enc2, PCAEncoder) and enc2.fingerprint == enc1.fingerprint
    views = _views(cache)
    np.testing.assert_array_equal(enc2.encode(views), enc1.encode(views))
    np.testing.assert_array_equal(cb2.embeddings, cb1.embeddings)
    # the cached file is the fit of the documented training set (independent refit)
    refit = PCAEncoder(16).fit(_training_crops(views, GRID, 300, 0), rng=0)
    assert refit.fingerprint == enc2.fingerprint
    np.testing.assert_array_equal(refit.encode(views), enc2.encode(views))
    # a codebook built afresh from the loaded encoder equals the cached one
    (cb_file,) = cache.glob("cube__*.npz")
    cb_file.unlink()
    cb3, _, info3 = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    assert info3["cached"] == {"renders": True, "encoder": True, "codebook": False}
    np.testing.assert_array_equal(cb3.embeddings, cb1.embeddings)


def test_cache_without_the_encoder_file_fits_and_saves_it(spec, cache):
    cb1, enc1, _ = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    (enc_file,) = cache.glob("pca_encoder__cube__*.npz")
    enc_file.unlink()                                    # an older probrob's cache
    cb2, enc2, info2 = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    assert info2["cached"] == {"renders": True, "encoder": False, "codebook": True}
    assert enc_file.is_file() and enc2.fingerprint == enc1.fingerprint
    np.testing.assert_array_equal(cb2.embeddings, cb1.embeddings)


@pytest.mark.parametrize("damage", ["garbage", "other_components"])
def test_unreadable_or_mismatched_encoder_file_is_refitted(spec, cache, damage):
    _, enc1, _ = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    (enc_file,) = cache.glob("pca_encoder__cube__*.npz")
    if damage == "garbage":
        enc_file.write_bytes(b"not an npz")
    else:                                                # a valid PCA of other settings
        PCAEncoder(8).fit(_views(cache), rng=0).save(enc_file)
    _, enc2, info2 = object_codebook(spec, "cube", GRID, cache_dir=cache, **SMALL)
    assert not info2["cached"]["encoder"] and info2["cached"]["codebook"]
    assert enc2.embedding_dim == 16 and enc2.fingerprint == enc1.fingerprint
    assert PCAEncoder.load(enc_file).fingerprint == enc1.fingerprint    # rewritten


def test_seed_n_train_and_components_key_separate_encoder_files(spec, cache):
    fingerprints = set()
    for seed, n_train, d in [(0, 300, 16), (1, 300, 16), (0, 200, 16), (0, 300, 8)]:
        _, enc, info = object_codebook(spec, "cube", GRID, cache_dir=cache, seed=seed,
                                       n_train=n_train, n_components=d)
        assert not info["cached"]["encoder"]
        fingerprints.add(enc.fingerprint)
    assert len(fingerprints) == 4
    assert len(list(cache.glob("pca_encoder__cube__*.npz"))) == 4
    assert len(list(cache.glob("encoder__*.npz"))) == 0          # the DAE's name is its own


def test_every_moved_name_is_still_importable_from_tracking():
    moved = tracking_codebook.__all__
    assert {"object_codebook", "render_view_crops", "make_encoder", "EncoderKind",
            "model_points", "model_center", "DAE_OPTIONS"} <= set(moved)
    for name in moved:
        assert getattr(tracking, name) is getattr(tracking_codebook, name)
    assert set(moved) <= set(tracking.__all__)
    for name in tracking.__all__:
        assert hasattr(tracking, name)
