"""The blocked scoring of the RBPF's engine (gather, matmul and row maxima per block of bins,
blocks over threads) against the gathered codebook's cosine similarities in one product."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from probrob.tracking import PCAEncoder, RotationGrid, build_codebook
from probrob.tracking import engine as engine_module
from probrob.tracking import kernels as K
from probrob.tracking.engine import KernelPath, RBPFEngine, _SourceBins
from probrob.tracking.codebook import inplane_crops
from probrob.tracking.synthetic import codebook_crops, molecule


@pytest.fixture(scope="module")
def model():
    grid = RotationGrid(30.0)
    crops = codebook_crops(molecule(), grid, (16, 16), crop_size_m=0.25)
    train = inplane_crops(crops, grid)
    encoder = PCAEncoder(12).fit(train, rng=0)
    return build_codebook(crops, grid, encoder, "molecule"), encoder


def _engine(codebook, n=9):
    return RBPFEngine(codebook, n, K.gaussian_kernel(0.7), 1e-3, KernelPath.IN_CACHE)


@pytest.fixture
def rng():
    return np.random.default_rng(17)


@pytest.mark.parametrize("block", [4096, 100, 7])
def test_blocked_scoring_equals_one_product_with_the_gathered_codebook(model, rng, monkeypatch,
                                                                        block):
    codebook, encoder = model
    monkeypatch.setattr(engine_module, "SCORE_BLOCK", block)
    monkeypatch.setattr(engine_module, "LOOKUP_CHUNK", 3 * block)   # several lookups a thread
    f = _engine(codebook)
    grid = codebook.grid
    codes = rng.normal(size=(9, codebook.embeddings.shape[1])).astype(np.float32)
    L, R = Rotation.random(2, rng=rng).as_matrix()
    src = grid.nearest_of_products(L, R)
    for lookup in (_SourceBins(grid, src), _SourceBins(grid, left=L, right=R, key=(1,)),
                   _SourceBins(grid)):
        book = codebook.embeddings if lookup.key is None and lookup.src is None \
            else codebook.embeddings[src]
        want = K.cosine_similarity(codes, book)                 # normalises both
        out = np.full((9, grid.n_rotations), np.nan, np.float32)
        row_max = np.empty(9, np.float32)
        f._lookup_cache = {}
        with f.part("update"):
            f.camera_similarity(codes, lookup, out, row_max)
        np.testing.assert_allclose(out, want, rtol=0, atol=2e-6)
        np.testing.assert_array_equal(row_max, out.max(axis=1))
        assert set(f.timings) == {"lookup_ms", "scoring_ms"}
        if lookup.key is not None:                              # looked up by the threads,
            np.testing.assert_array_equal(f._lookup_cache[(1,)], src)   # then cached


def test_a_failing_lookup_raises_and_leaves_no_thread_waiting(model, rng, monkeypatch):
    """The first thread looks up the chunks the others score: if the lookup fails, the error
    reaches the caller and the scoring threads stop instead of waiting for the chunk."""
    codebook, encoder = model
    monkeypatch.setattr(engine_module, "SCORE_BLOCK", 50)
    monkeypatch.setattr(engine_module, "LOOKUP_CHUNK", 100)
    f = _engine(codebook)
    grid = codebook.grid
    codes = rng.normal(size=(9, codebook.embeddings.shape[1])).astype(np.float32)
    L, R = Rotation.random(2, rng=rng).as_matrix()
    lookup = _SourceBins(grid, left=L, right=R, key=(2,))
    calls = []

    def failing(start, stop):
        calls.append(start)
        if len(calls) == 3:
            raise RuntimeError("lookup failed")
        lookup.full[start:stop] = grid.nearest_of_products(L, R, start=start, stop=stop)

    monkeypatch.setattr(lookup, "chunk", failing)
    f._lookup_cache = {}
    out = np.empty((9, grid.n_rotations), np.float32)
    with pytest.raises(RuntimeError, match="lookup failed"):
        f.camera_similarity(codes, lookup, out, np.empty(9, np.float32))
    assert (2,) not in f._lookup_cache                           # a half-done lookup is not kept
    # the pool is free again: the next scoring runs to the end
    good = _SourceBins(grid, left=L, right=R, key=(3,))
    row_max = np.empty(9, np.float32)
    f.camera_similarity(codes, good, out, row_max)
    np.testing.assert_array_equal(f._lookup_cache[(3,)], grid.nearest_of_products(L, R))


def test_two_filters_scoring_in_two_threads_at_once_finish_with_the_same_similarities(model,
                                                                                      rng):
    """The pool's scoring threads wait for the chunks their caller looks up; two callers at
    once share the pool without waiting on each other (no deadlock) and get what one gets."""
    import threading

    codebook, encoder = model
    grid = codebook.grid
    codes = rng.normal(size=(9, codebook.embeddings.shape[1])).astype(np.float32)
    L, R = Rotation.random(2, rng=rng).as_matrix()
    want = K.cosine_similarity(codes, codebook.embeddings[grid.nearest_of_products(L, R)])
    results, errors = {}, []

    def run(name):
        try:
            f = _engine(codebook)
            f._lookup_cache = {}
            for _ in range(5):
                out = np.empty((9, grid.n_rotations), np.float32)
                lookup = _SourceBins(grid, left=L, right=R, key=(name,))
                f.camera_similarity(codes, lookup, out, np.empty(9, np.float32))
            results[name] = out
        except Exception as exc:                              # pragma: no cover
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not any(t.is_alive() for t in threads) and not errors
    for out in results.values():
        np.testing.assert_allclose(out, want, rtol=0, atol=2e-6)
