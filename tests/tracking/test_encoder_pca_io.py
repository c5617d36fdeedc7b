"""PCAEncoder on disk: save / load gives the fitted encoder bit for bit, bad files are refused."""

import numpy as np
import pytest

from probrob.tracking import RotationGrid, build_codebook
from probrob.tracking.encoder import DenoisingAutoencoder, PCAEncoder
from probrob.tracking.synthetic import codebook_crops, molecule

GRID = RotationGrid(30.0)


@pytest.fixture
def rng():
    return np.random.default_rng(11)


@pytest.fixture(scope="module")
def view_crops():
    return codebook_crops(molecule(), GRID, (16, 16), crop_size_m=0.25)


@pytest.mark.parametrize("n_components", [12, 40])          # randomized and full solvers
def test_loaded_encoder_gives_the_fitted_embeddings_bit_for_bit(tmp_path, rng, view_crops,
                                                              n_components):
    train = np.clip(view_crops + rng.normal(0, 0.05, view_crops.shape), 0, 1)
    fitted = PCAEncoder(n_components).fit(train, rng=3)
    loaded = PCAEncoder.load(fitted.save(tmp_path / "pca.npz"))
    assert loaded.fingerprint == fitted.fingerprint
    assert loaded.crop_shape == fitted.crop_shape == (16, 16)
    assert loaded.embedding_dim == n_components
    queries = rng.random((7, 16, 16)).astype(np.float32)
    np.testing.assert_array_equal(loaded.encode(queries), fitted.encode(queries))
    # the rebuilt scikit-learn PCA transforms as the fitted one does
    flat = queries.reshape(7, -1)
    np.testing.assert_array_equal(loaded.pca_.transform(flat), fitted.pca_.transform(flat))
    # and the encoder is the projection onto the components (an independent computation)
    z = (flat.astype(np.float64) - fitted.pca_.mean_) @ fitted.pca_.components_.T
    np.testing.assert_allclose(loaded.encode(queries),
                               z / np.linalg.norm(z, axis=1, keepdims=True), atol=1e-5)
    # codebooks built from either are identical
    a = build_codebook(view_crops, GRID, fitted, "molecule")
    b = build_codebook(view_crops, GRID, loaded, "molecule")
    np.testing.assert_array_equal(a.embeddings, b.embeddings)


def test_rgb_crops_round_trip(tmp_path, rng):
    crops = rng.random((30, 8, 8, 3)).astype(np.float32)
    fitted = PCAEncoder(5).fit(crops, rng=0)
    loaded = PCAEncoder.load(fitted.save(tmp_path / "sub" / "rgb.npz"))   # makes the folder
    assert loaded.crop_shape == (8, 8, 3)
    np.testing.assert_array_equal(loaded.encode(crops), fitted.encode(crops))


def test_file_holds_no_objects(tmp_path, rng):
    path = PCAEncoder(4).fit(rng.random((20, 6, 6)), rng=0).save(tmp_path / "pca.npz")
    with np.load(path, allow_pickle=False) as d:
        assert all(d[k].dtype != object for k in d.files)
        assert str(d["format"]) == "probrob-tracking-pca-1"


def test_tampered_or_foreign_files_are_refused(tmp_path, rng):
    enc = PCAEncoder(4).fit(rng.random((20, 6, 6)), rng=0)
    path = enc.save(tmp_path / "pca.npz")
    with np.load(path, allow_pickle=False) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["components_"] = arrays["components_"] * 1.001
    bad = tmp_path / "tampered.npz"
    np.savez(bad, **arrays)
    with pytest.raises(ValueError, match="^path: .* do not match its fingerprint"):
        PCAEncoder.load(bad)
    dae = DenoisingAutoencoder((8, 3, 8), n_augmented=1, max_iter=2).fit(
        rng.random((20, 6, 6)), rng=0)
    with pytest.raises(ValueError, match="^path: .* is not a probrob PCA encoder file"):
        PCAEncoder.load(dae.save(tmp_path / "dae.npz"))
    arrays["components_"] = arrays["components_"][:, :-1] / 1.001
    np.savez(bad, **arrays)
    with pytest.raises(ValueError, match="^path: .* components of shape"):
        PCAEncoder.load(bad)


def test_unfitted_encoder_cannot_be_saved_and_cache_key_checks_settings(tmp_path):
    with pytest.raises(ValueError, match="^encoder: not fitted"):
        PCAEncoder(4).save(tmp_path / "x.npz")
    assert not (tmp_path / "x.npz").exists()
    assert PCAEncoder(64).cache_key == "pca64-blas1"
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="^n_components"):
            PCAEncoder(bad).cache_key


def test_fit_runs_blas_on_one_thread_so_the_thread_count_cannot_change_it(monkeypatch, rng):
    from threadpoolctl import threadpool_info, threadpool_limits

    import probrob.tracking.encoder as encoder

    seen = []

    class RecordingPCA(encoder.PCA):
        def fit(self, X, y=None):
            seen.extend(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")
            return super().fit(X, y)

    crops = rng.random((200, 12, 12))
    with threadpool_limits(limits=1, user_api="blas"):
        one = PCAEncoder(10).fit(crops, rng=2)
    monkeypatch.setattr(encoder, "PCA", RecordingPCA)
    default = PCAEncoder(10).fit(crops, rng=2)
    assert seen and set(seen) == {1}
    assert default.fingerprint == one.fingerprint
