"""The de-noising auto-encoder: forward pass against plain numpy on its stored weights, the
.npz round trip, its cache key and fingerprint, bad settings."""

import numpy as np
import pytest

from probrob.tracking.encoder import CropAugmenter, DenoisingAutoencoder, PCAEncoder
from probrob.tracking.rotations import RotationGrid
from probrob.tracking.synthetic import codebook_crops, molecule

GRID = RotationGrid(30.0)


@pytest.fixture
def rng():
    return np.random.default_rng(44)


@pytest.fixture(scope="module")
def view_crops():
    return codebook_crops(molecule(), GRID, (16, 16), crop_size_m=0.25)


@pytest.fixture(scope="module", params=["tanh", "relu"])
def dae(request, view_crops):
    return DenoisingAutoencoder((48, 12, 48), CropAugmenter(), n_augmented=2, max_iter=8,
                                activation=request.param, center=True).fit(view_crops, rng=1)


def _numpy_forward(path, crops):
    """Bottleneck code and decoder output from the file's arrays alone (no probrob code)."""
    with np.load(path, allow_pickle=False) as d:
        act = {"tanh": np.tanh, "relu": lambda a: np.maximum(a, 0)}[str(d["activation"])]
        n = int(d["n_layers"])
        Ws, bs = [d[f"W{k}"] for k in range(n)], [d[f"b{k}"] for k in range(n)]
        mu = d["code_mean"]
    b = int(np.argmin([W.shape[1] for W in Ws[:-1]]))
    a = crops.reshape(len(crops), -1).astype(np.float64)
    out = None
    for k in range(n):
        a = a @ Ws[k] + bs[k]
        if k < n - 1:
            a = act(a)
        if k == b:
            code = a - mu
            out = code / np.linalg.norm(code, axis=1, keepdims=True)
    return out, a.reshape(crops.shape)


def test_forward_pass_matches_numpy_on_the_stored_weights(tmp_path, dae, view_crops, rng):
    crops = view_crops[rng.choice(len(view_crops), 7, replace=False)]
    path = dae.save(tmp_path / "dae.npz")
    code, recon = _numpy_forward(path, crops)
    np.testing.assert_allclose(dae.encode(crops), code, atol=2e-5)
    np.testing.assert_allclose(dae.reconstruct(crops), recon, atol=2e-5)
    # and the decoder output is scikit-learn's own prediction
    np.testing.assert_allclose(dae.reconstruct(crops).reshape(7, -1),
                               dae.mlp_.predict(crops.reshape(7, -1)), atol=2e-5)
    assert dae.encode(crops).shape == (7, 12) and dae.embedding_dim == 12


def test_centering_subtracts_the_mean_training_code(dae, view_crops):
    raw = DenoisingAutoencoder._codes(dae, view_crops.reshape(len(view_crops), -1))
    np.testing.assert_allclose(dae.code_mean_, raw.mean(axis=0), rtol=1e-5, atol=1e-6)
    z = dae.encode(view_crops[:4])
    ref = raw[:4] - dae.code_mean_
    np.testing.assert_allclose(z, ref / np.linalg.norm(ref, axis=1, keepdims=True), atol=1e-5)


def test_save_load_round_trip(tmp_path, dae, view_crops):
    path = dae.save(tmp_path / "sub" / "dae.npz")
    back = DenoisingAutoencoder.load(path)
    assert back.fingerprint == dae.fingerprint and back.cache_key == dae.cache_key
    assert back.crop_shape == dae.crop_shape and not hasattr(back, "mlp_")
    np.testing.assert_array_equal(back.encode(view_crops[:5]), dae.encode(view_crops[:5]))
    np.testing.assert_array_equal(back.reconstruct(view_crops[:2]), dae.reconstruct(view_crops[:2]))
    assert back.augmenter == dae.augmenter and back.activation == dae.activation
    with np.load(path, allow_pickle=False) as d:                  # plain arrays, no pickles
        assert all(d[k].dtype != object for k in d.files)


def test_load_rejects_other_files_and_tampered_weights(tmp_path, dae, view_crops):
    other = tmp_path / "other.npz"
    np.savez(other, crops=view_crops[:2])
    with pytest.raises(ValueError, match="path: .* not a probrob de-noising"):
        DenoisingAutoencoder.load(other)
    path = dae.save(tmp_path / "dae.npz")
    with np.load(path, allow_pickle=False) as d:
        arrays = {k: d[k] for k in d.files}
    arrays["W0"] = arrays["W0"] + np.float32(0.01)
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(ValueError, match="fingerprint"):
        DenoisingAutoencoder.load(tmp_path / "bad.npz")


def test_fingerprint_names_weights_and_cache_key_names_settings(view_crops):
    kw = dict(n_augmented=1, max_iter=3, activation="tanh")
    a = DenoisingAutoencoder((32, 8, 32), **kw).fit(view_crops, rng=3)
    b = DenoisingAutoencoder((32, 8, 32), **kw).fit(view_crops, rng=3)
    c = DenoisingAutoencoder((32, 8, 32), **kw).fit(view_crops, rng=4)
    assert a.fingerprint == b.fingerprint != c.fingerprint           # seeded training
    assert a.fingerprint.startswith("dae8-")
    assert a.cache_key == c.cache_key                                # same settings
    assert DenoisingAutoencoder((32, 8, 32), **(kw | {"max_iter": 4})).cache_key != a.cache_key
    assert DenoisingAutoencoder((32, 8, 32), CropAugmenter(noise_std=0.2), **kw).cache_key \
        != a.cache_key
    assert a.fingerprint != PCAEncoder(8).fit(view_crops, rng=0).fingerprint


def test_bad_settings_and_unfitted_use(view_crops):
    with pytest.raises(ValueError, match="activation"):
        DenoisingAutoencoder(activation="sigmoid").fit(view_crops)
    with pytest.raises(ValueError, match="hidden_layer_sizes"):
        DenoisingAutoencoder(hidden_layer_sizes=(16, 0, 16)).fit(view_crops)
    with pytest.raises(ValueError, match="hidden_layer_sizes"):
        DenoisingAutoencoder(hidden_layer_sizes=()).cache_key
    with pytest.raises(ValueError, match="not fitted"):
        DenoisingAutoencoder().encode(view_crops[:1])
    with pytest.raises(ValueError, match="not fitted"):
        DenoisingAutoencoder().save("never.npz")
    dae = DenoisingAutoencoder((16, 4, 16), n_augmented=1, max_iter=2).fit(view_crops, rng=0)
    with pytest.raises(ValueError, match="crops"):
        dae.encode(np.zeros((2, 10, 10)))


def test_dae_denoises_and_its_code_is_steadier_than_pca_under_augmentation(view_crops):
    """Measured (this setting, seeds 5 and 6): cosine(f(clean), f(augmented)) 0.29-0.32 for
    the DAE against 0.04-0.06 for PCA; the rank of the true row is *not* better here
    (median 160-180 vs 40-46 of 1008 rows), so only the steadier code and the de-noising
    are asserted."""
    from probrob.tracking.codebook import augmented_queries, build_codebook, retrieval_scores
    from probrob.tracking.rotations import rotate_crop

    g = np.random.default_rng(0)
    pick = g.integers(0, len(view_crops), 200)
    angles = GRID.crop_angle_deg(g.integers(0, GRID.n_inplane, 200))
    clean = np.concatenate([view_crops, np.stack([rotate_crop(view_crops[k], a)
                                                  for k, a in zip(pick, angles)])])
    aug = CropAugmenter(noise_std=0.05, occlusion_prob=0.5, clutter_prob=0.5)
    pca = PCAEncoder(12).fit(np.concatenate([clean, aug(clean, 1)]), rng=0)
    dae = DenoisingAutoencoder((48, 12, 48), aug, n_augmented=2, max_iter=10,
                               activation="tanh", center=True, tol=0.0).fit(clean, rng=0)
    cosines = {}
    for name, enc in (("pca", pca), ("dae", dae)):
        book = build_codebook(view_crops, GRID, enc, "molecule")
        c, a, i = augmented_queries(view_crops, GRID, aug, 200, rng=5)
        cosines[name] = retrieval_scores(book, enc, c, a, i).summary()["cosine_mean"]
    assert cosines["dae"] > cosines["pca"] + 0.15, cosines
    # de-noising: the reconstruction of an augmented crop is nearer the clean crop than the
    # augmented crop itself is
    c, a, _ = augmented_queries(view_crops, GRID, aug, 100, rng=6)
    err_in = np.linalg.norm((a - c).reshape(100, -1), axis=1)
    err_out = np.linalg.norm((dae.reconstruct(a) - c).reshape(100, -1), axis=1)
    assert np.median(err_out) < 0.8 * np.median(err_in)
