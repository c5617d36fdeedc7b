"""Codebooks of the two encoders side by side in one cache folder, key mismatches, and the
retrieval scores (clean vs augmented embeddings, rank of the true row) against loops."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.tracking.codebook import (Codebook, augmented_queries, build_codebook,
                                       codebook_path, retrieval_scores)
from probrob.tracking.encoder import CropAugmenter, DenoisingAutoencoder, PCAEncoder
from probrob.tracking.rotations import RotationGrid
from probrob.tracking.synthetic import codebook_crops, molecule

GRID = RotationGrid(30.0)


@pytest.fixture
def rng():
    return np.random.default_rng(7)


@pytest.fixture(scope="module")
def view_crops():
    return codebook_crops(molecule(), GRID, (16, 16), crop_size_m=0.25)


@pytest.fixture(scope="module")
def encoders(view_crops):
    pca = PCAEncoder(12).fit(view_crops, rng=0)
    dae = DenoisingAutoencoder((48, 12, 48), n_augmented=1, max_iter=5, activation="tanh",
                               center=True).fit(view_crops, rng=0)
    return pca, dae


def test_pca_and_dae_codebooks_coexist_and_load_back(tmp_path, view_crops, encoders):
    paths = []
    for enc in encoders:
        cb = build_codebook(view_crops, GRID, enc, "molecule")
        paths.append(cb.save(codebook_path(tmp_path, "molecule", GRID, enc.fingerprint)))
    assert len({p.name for p in paths}) == 2 and all(p.is_file() for p in paths)
    assert paths[0].name.split("__")[2].startswith("pca12-")
    assert paths[1].name.split("__")[2].startswith("dae12-")
    for enc, path in zip(encoders, paths):
        back = Codebook.load(path, object_name="molecule", grid=GRID,
                             encoder_fingerprint=enc.fingerprint)
        assert back.encoder_fingerprint == enc.fingerprint and back.grid == GRID
        # a row is the encoding of its own (rotated) view crop
        np.testing.assert_allclose(back.embeddings[0], enc.encode(view_crops[0])[0], atol=1e-5)
    # the PCA codebook is not the DAE's, even for the same object and grid
    with pytest.raises(ValueError, match="encoder_fingerprint"):
        Codebook.load(paths[0], object_name="molecule", grid=GRID,
                      encoder_fingerprint=encoders[1].fingerprint)


def test_key_mismatches_name_the_argument(tmp_path, view_crops, encoders):
    pca = encoders[0]
    path = build_codebook(view_crops, GRID, pca, "molecule").save(tmp_path / "cb.npz")
    with pytest.raises(ValueError, match="^object_name: .*'molecule', not 'duck'"):
        Codebook.load(path, object_name="duck", grid=GRID)
    with pytest.raises(ValueError, match="^grid: .*so3grid-30deg, not so3grid-15deg"):
        Codebook.load(path, object_name="molecule", grid=RotationGrid(15.0))
    cb = Codebook.load(path, object_name="molecule", grid=GRID)
    with pytest.raises(ValueError, match="^codebook: built for object 'molecule'"):
        cb.check_matches(object_name="duck")
    with pytest.raises(ValueError, match="^codebook: built for so3grid-30deg"):
        cb.check_matches(grid=RotationGrid(15.0))
    with pytest.raises(ValueError, match="^codebook: built with encoder"):
        cb.check_matches(encoder_fingerprint=encoders[1].fingerprint)
    cb.check_matches(object_name="molecule", grid=GRID, encoder_fingerprint=pca.fingerprint)
    np.savez(tmp_path / "other.npz", embeddings=np.ones((3, 2)))
    with pytest.raises(ValueError, match="not a probrob tracking codebook"):
        Codebook.load(tmp_path / "other.npz", object_name="molecule", grid=GRID)


def test_augmented_queries_are_codebook_crops_and_their_augmentations(view_crops, encoders):
    pca = encoders[0]
    cb = build_codebook(view_crops, GRID, pca, "molecule")
    aug = CropAugmenter(occlusion_prob=1.0)
    clean, augmented, index = augmented_queries(view_crops, GRID, aug, 30, rng=5)
    again = augmented_queries(view_crops, GRID, aug, 30, rng=5)
    np.testing.assert_array_equal(augmented, again[1])                 # seeded
    # the clean crop of rotation k encodes to codebook row k
    np.testing.assert_allclose(pca.encode(clean), cb.embeddings[index], atol=1e-5)
    assert not np.allclose(augmented, clean)
    with pytest.raises(ValueError, match="view_crops"):
        augmented_queries(view_crops[:-1], GRID, aug, 3, rng=0)
    with pytest.raises(ValueError, match="^n: "):
        augmented_queries(view_crops, GRID, aug, 0, rng=0)


def test_retrieval_scores_against_loops(view_crops, encoders, rng):
    for enc in encoders:
        cb = build_codebook(view_crops, GRID, enc, "molecule")
        clean, augmented, index = augmented_queries(view_crops, GRID, CropAugmenter(), 12, rng)
        s = retrieval_scores(cb, enc, clean, augmented, index)
        for q in range(12):
            fc, fa = enc.encode(clean[q])[0], enc.encode(augmented[q])[0]
            np.testing.assert_allclose(s.cosine[q], float(fc @ fa), atol=1e-5)
            sims = [float(row @ fa) for row in cb.embeddings]
            order = sorted(range(len(sims)), key=lambda j: -sims[j])
            assert s.rank[q] == sum(v > sims[index[q]] + 1e-6 for v in sims)
            best = Rotation.from_matrix(GRID.matrices(order[0]))
            true = Rotation.from_matrix(GRID.matrices(int(index[q])))
            np.testing.assert_allclose(s.top1_error_deg[q],
                                       np.degrees((best.inv() * true).magnitude()), atol=1e-6)
        summary = s.summary()
        assert summary["n"] == 12 and 0 <= summary["top1_rate"] <= 1
        np.testing.assert_allclose(summary["rank_median"], np.median(s.rank))
    # clean queries: cosine 1, the true row ranks first
    cb = build_codebook(view_crops, GRID, encoders[0], "molecule")
    clean, _, index = augmented_queries(view_crops, GRID, CropAugmenter(), 10, rng)
    s = retrieval_scores(cb, encoders[0], clean, clean, index)
    np.testing.assert_allclose(s.cosine, 1.0, atol=1e-5)
    assert np.all(s.rank == 0)
    with pytest.raises(ValueError, match="encoder"):
        retrieval_scores(cb, encoders[1], clean, clean, index)
    with pytest.raises(ValueError, match="true_index"):
        retrieval_scores(cb, encoders[0], clean, clean, index[:-1])


def test_inplane_crops_row_order_is_the_rotation_index():
    """Row v * n_inplane + i of inplane_crops is view v turned to in-plane bin i, the crop
    build_codebook encodes for rotation index v * n_inplane + i (per-crop loop)."""
    from probrob.tracking import RotationGrid, inplane_crops
    from probrob.tracking.rotations import rotate_crop

    grid = RotationGrid(60.0)
    views = np.random.default_rng(5).random((3, 12, 12)).astype(np.float32)
    got = inplane_crops(views, grid)
    assert got.shape == (3 * grid.n_inplane, 12, 12)
    for v in range(3):
        for i in range(grid.n_inplane):
            np.testing.assert_array_equal(
                got[v * grid.n_inplane + i], rotate_crop(views[v], float(grid.crop_angle_deg(i))))
