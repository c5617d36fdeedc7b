"""How the multi-view RBPF runs fast: the machinery behind its equations.

The filter (:class:`~probrob.tracking.rbpf.MultiViewRBPF`) says what one step computes, in
the equations of Naik et al. (ICRA 2022) and PoseRBPF (Deng et al., T-RO 2021).
:class:`RBPFEngine` computes three of its steps on the full grid (191,808 rotations, 77 MB
per (M, n_rotations) float32 array) and owns what makes them fast:

* threads (:mod:`~probrob.tracking.threads`): rows and chunks split over a small pool,
  BLAS kept on one thread inside a predict or an update (:meth:`RBPFEngine.part`);
* caches: the source bins of the codebook rows a camera sees, per quarter-bin quantised
  frame rotation (:meth:`RBPFEngine._bin_lookup`);
* buffer pools: fresh histogram arrays recycled once nothing holds them, reused work arrays;
* the kernel path (:class:`KernelPath`): the compiled in-cache kernels
  (:mod:`~probrob.tracking.histograms`, :mod:`~probrob.tracking.jit`) or the whole-array
  ones of :mod:`~probrob.tracking.kernels` that the tests hold them against.

The interface the filter calls: :meth:`~RBPFEngine.part` and :meth:`~RBPFEngine.stage`
(contexts, with stage timings), :meth:`~RBPFEngine.blur_offspring` (the histograms'
motion noise), :meth:`~RBPFEngine.similarities` (cosine similarities per camera) and
:meth:`~RBPFEngine.fused_bayes` (fused likelihood and Bayes update). Arrays it hands over
for a belief are fresh and read-only.
"""

from __future__ import annotations

import contextlib
import enum
import itertools
import sys
import threading
import time
from typing import Iterator, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.tracking import kernels as K
from probrob.tracking import threads as T
from probrob.tracking.codebook import Codebook

__all__ = ["KernelPath", "RBPFEngine", "SCORE_BLOCK", "LOOKUP_CHUNK"]

#: Codebook bins per block of the scoring (4,096 x d = 64 floats: 1 MB gathered rows, a
#: 1.6 MB block of similarities; 4,096-8,192 measured best, 20 % less CPU than whole rows).
SCORE_BLOCK = 4096
#: Bins per chunk of the scoring: the rotation lookup runs chunk by chunk ahead of the
#: scoring (a multiple of SCORE_BLOCK; numpy's per-call overhead is then a few per cent of
#: the lookup's work).
LOOKUP_CHUNK = 16384


class KernelPath(enum.Enum):
    """How the filter runs its histogram kernels (the same equations either way; the tests
    hold the two paths to float32 rounding on seeded episodes)."""

    IN_CACHE = ("one histogram at a time: shifted-sum blur of each resampled parent once "
                "(K.blur_histogram_into), fused likelihood + Bayes rows (K.fused_bayes_rows)")
    WHOLE_ARRAY = ("every row at once: scipy.ndimage blur (BlurMethod.NDIMAGE), "
                   "K.log_rotation_likelihood per camera, K.bayes_rows: the readable reference")


def _readonly(a: np.ndarray) -> np.ndarray:
    """Mark a freshly made array read-only, so the belief keeps it without a copy."""
    a.setflags(write=False)
    return a


class _SourceBins:
    """``src[j]``: the codebook row that camera c sees for reference-grid bin j,
    ``nearest(left R_j right)``. Either known (``src``; ``None`` with no ``left``: the
    identity) or computed chunk by chunk by the calling thread (:meth:`chunk`) into
    ``full``, which the engine caches afterwards (``key``)."""

    def __init__(self, grid, src: np.ndarray | None = None, left: np.ndarray | None = None,
                 right: np.ndarray | None = None, key: tuple | None = None):
        self.grid, self.src, self.left, self.right, self.key = grid, src, left, right, key
        self.full = None if left is None else np.empty(grid.n_rotations, np.intp)

    def chunk(self, start: int, stop: int) -> None:
        """Compute ``src[start:stop]`` into ``full`` (when it is not known)."""
        if self.left is not None:
            self.full[start:stop] = self.grid.nearest_of_products(self.left, self.right,
                                                                  start=start, stop=stop)

    def chunk_done(self, start: int, stop: int) -> np.ndarray | None:
        """``src[start:stop]`` once known (``None``: the identity)."""
        if self.left is not None:
            return self.full[start:stop]
        return None if self.src is None else self.src[start:stop]


class RBPFEngine:
    """Threads, caches, buffer pools and kernel path of one filter (made by its ``reset``).

    Parameters
    ----------
    codebook : Codebook
        The filter's (its grid gives the arrays' width, its embeddings are scored).
    n_particles : int
        M (the rows of the arrays it recycles).
    kernel : ndarray of float32, shape (2 r + 1,)
        The orientation motion noise's 1-D Gaussian (``K.gaussian_kernel``).
    floor : float
        The histograms' uniform floor after the blur.
    path : KernelPath
        Which kernels run the blur and the update.

    Attributes
    ----------
    timings : dict of str to float
        Milliseconds by stage of the last predict and the last update.

    A ``copy.deepcopy`` of an engine shares the codebook and the cached lookups (read-only)
    and starts with no work buffers of its own (a copied filter does not drag 77 MB arrays
    along, and never writes into the original's).
    """

    def __init__(self, codebook: Codebook, n_particles: int, kernel: np.ndarray, floor: float,
                 path: KernelPath):
        self.codebook, self.n_particles, self.kernel = codebook, int(n_particles), kernel
        self.floor, self.path = float(floor), path
        self._lookup_cache: dict[tuple, np.ndarray] = {}
        self._pool: list[np.ndarray] = []
        self._buffers: dict[str, np.ndarray] = {}
        self.timings: dict[str, float] = {}
        self._current: dict[str, float] = {}

    def __deepcopy__(self, memo: dict) -> "RBPFEngine":
        twin = RBPFEngine(self.codebook, self.n_particles, self.kernel, self.floor, self.path)
        twin._lookup_cache = dict(self._lookup_cache)
        twin.timings = dict(self.timings)
        memo[id(self)] = twin
        return twin

    # -- contexts and timings ----------------------------------------------------------------
    @contextlib.contextmanager
    def part(self, name: str) -> Iterator[None]:
        """A predict (``"predict"``: the timings start over) or an update (its stages are
        added to the predict's) with BLAS on one thread (:func:`threads.one_blas_thread`)."""
        self._current = {}
        with T.one_blas_thread():
            yield
        self.timings = dict(self._current) if name == "predict" else {**self.timings,
                                                                      **self._current}

    @contextlib.contextmanager
    def stage(self, key: str) -> Iterator[None]:
        """Add the block's wall time to stage ``key`` (milliseconds) of the current part."""
        t0 = time.perf_counter()
        yield
        self._add_time(key, time.perf_counter() - t0)

    def _add_time(self, key: str, seconds: float) -> None:
        self._current[key] = self._current.get(key, 0.0) + 1e3 * seconds

    # -- buffers -----------------------------------------------------------------------------
    def fresh_histograms(self) -> np.ndarray:
        """A writable (M, n_rotations) float32 array for a new belief: one this engine made
        earlier that nothing references any more (no belief, estimate or view holds it), else
        a new one. Reuse spares the page faults of a fresh 77 MB array on the full grid (about
        a copy's time); a belief's histograms are never written once it is made."""
        for a in self._pool:
            if sys.getrefcount(a) <= 3:             # the pool, the loop variable, the argument
                a.setflags(write=True)
                return a
        a = np.empty((self.n_particles, self.codebook.grid.n_rotations), np.float32)
        if len(self._pool) < 4:
            self._pool.append(a)
        return a

    def _buffer(self, name: str, rows: int) -> np.ndarray:
        """A reused float32 work array of shape (rows, n_rotations) (never part of a belief)."""
        N = self.codebook.grid.n_rotations
        buf = self._buffers.get(name)
        if buf is None or buf.shape[0] < rows:
            buf = np.empty((max(rows, self.n_particles), N), dtype=np.float32)
            self._buffers[name] = buf
        return buf[:rows]

    # -- predict: the histograms' motion noise -----------------------------------------------
    def blur_offspring(self, histograms: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Row m is parent ``idx[m]``'s histogram blurred by the kernel with the uniform
        floor (:func:`~probrob.tracking.kernels.blur_histograms`); a fresh read-only
        (M, n_rotations) float32 array. Times stage ``blur_ms``."""
        with self.stage("blur_ms"):
            blur = (self._blur_in_cache if self.path is KernelPath.IN_CACHE
                    else self._blur_whole)
            return _readonly(blur(histograms, idx))

    def _blur_in_cache(self, histograms: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Each parent blurred once (numba, in cache), into its first offspring's row, and
        copied to its other offspring (they share the parent's histogram), parents split
        over threads."""
        grid = self.codebook.grid
        M = idx.size
        order = np.argsort(idx, kind="stable")                # identity for systematic
        parents, starts, counts = np.unique(idx[order], return_index=True, return_counts=True)
        direct = bool(np.all(order == np.arange(M)))
        out = self.fresh_histograms()
        work = self._buffers.get("blur_work")
        if work is None or work.shape[0] != T.N_THREADS:
            work = self._buffers["blur_work"] = np.stack(
                [K.blur_work(grid.shape, self.kernel.size // 2) for _ in range(T.N_THREADS)])
        slots = iter(range(T.N_THREADS))

        def blur(groups: slice) -> None:                       # groups in parallel (GIL-free)
            w = work[next(slots)]
            for g in range(groups.start, groups.stop):
                first = order[starts[g]]
                K.blur_histogram_into(histograms[parents[g]], out[first], self.kernel,
                                      grid.shape, w, floor=self.floor)
                if counts[g] > 1:                               # offspring share the parent's
                    if direct:
                        out[starts[g] + 1:starts[g] + counts[g]] = out[first]
                    else:
                        out[order[starts[g] + 1:starts[g] + counts[g]]] = out[first]

        T.parallel_rows(parents.size, blur)
        return out

    def _blur_whole(self, histograms: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """The unique parents gathered, blurred by ``scipy.ndimage`` (rows split over
        threads), and taken by offspring."""
        grid = self.codebook.grid
        unique, inverse = np.unique(idx, return_inverse=True)
        U = unique.size
        h = np.take(histograms, unique, axis=0, out=self._buffer("unique", U), mode="clip")
        blurred, scratch = self._buffer("blurred", U), self._buffer("scratch", U)

        def blur(rows: slice) -> None:                          # rows in parallel (GIL-free)
            K.blur_histograms(h[rows], self.kernel, grid.shape, out=blurred[rows],
                              scratch=scratch[rows], floor=self.floor,
                              method=K.BlurMethod.NDIMAGE)

        T.parallel_rows(U, blur)
        return np.take(blurred, inverse.reshape(-1), axis=0)

    # -- update: similarities ----------------------------------------------------------------
    def _quantized(self, R: np.ndarray) -> tuple[np.ndarray, tuple]:
        """R rounded to a rotation vector on a lattice of a quarter bin, and its key: lookups
        are cached per quantised rotation (the error, at most an eighth of a bin per axis,
        is well below the grid's own half bin)."""
        q = self.codebook.grid.step_rad / 4
        n = np.rint(Rotation.from_matrix(R).as_rotvec() / q)
        return Rotation.from_rotvec(n * q).as_matrix(), tuple(int(v) for v in n)

    def _bin_lookup(self, left: np.ndarray, right: np.ndarray) -> _SourceBins:
        """The source bins src[k] = nearest(left' R_k right'), the bin that a map R -> left R
        right sends onto bin k (a gather): the identity when both are within a quarter bin
        of the identity, a cached array per quarter-bin quantised (left, right), else to be
        computed while scoring (and cached by :meth:`_remember_lookup`)."""
        grid = self.codebook.grid
        if (Rotation.from_matrix(left).magnitude() < 0.25 * grid.step_rad
                and Rotation.from_matrix(right).magnitude() < 0.25 * grid.step_rad):
            return _SourceBins(grid)
        (L, kl), (R, kr) = self._quantized(left), self._quantized(right)
        key = kl + kr
        src = self._lookup_cache.get(key)
        if src is not None:
            return _SourceBins(grid, src)
        return _SourceBins(grid, left=L.T, right=R.T, key=key)

    def _remember_lookup(self, lookup: _SourceBins) -> None:
        if lookup.full is not None:
            if len(self._lookup_cache) >= 16:
                self._lookup_cache.pop(next(iter(self._lookup_cache)))
            self._lookup_cache[lookup.key] = lookup.full

    def similarities(self, codes: Sequence[np.ndarray], rotations: Sequence[np.ndarray],
                     frame_right: np.ndarray) -> tuple[list, list]:
        """s^c_mj = f^c_m . c[nearest(A_c R_j F_R)] for every camera c: the crop codes
        ``codes[c]`` (M, d) against the codebook rows camera c sees for reference-grid bin j,
        with ``A_c = rotations[c]`` and ``F_R = frame_right``. Camera 0's similarities go to
        a fresh array (it becomes the posterior), the others' to reused work arrays; also
        each row's best, max_j s^c_mj, (M,) per camera."""
        sims, row_max = [], []
        for c, (f, A) in enumerate(zip(codes, rotations)):
            M = f.shape[0]
            out = self.fresh_histograms() if c == 0 else self._buffer(f"sim{c}", M)
            sims.append(out)
            row_max.append(np.empty(M, np.float32))
            self.camera_similarity(f, self._bin_lookup(A.T, frame_right.T), out, row_max[-1])
        return sims, row_max

    def camera_similarity(self, codes: np.ndarray, lookup: _SourceBins, out: np.ndarray,
                          row_max: np.ndarray) -> np.ndarray:
        """Cosine similarities s_mj of one camera's crop codes with the codebook rows
        ``c[src[j]]`` into ``out`` (M, N) float32, and each row's best into ``row_max`` (M,).

        :func:`K.cosine_similarity` by chunks of :data:`LOOKUP_CHUNK` bins that the threads
        take in turn: the calling thread looks up every chunk's source rows ``src[j]`` first
        (unless cached), in order, while the pool's threads score the chunks already looked
        up (:func:`probrob.tracking.threads.with_helpers`); a chunk is scored by blocks of
        :data:`SCORE_BLOCK` bins: the codebook rows ``c[src[j]]`` gathered (1 MB, in cache),
        multiplied, and the block's best per row taken while the block is in cache (no 49 MB
        gathered codebook written and read back, no second pass over ``out``). Stages:
        ``lookup_ms`` the lookup's time, ``scoring_ms`` the rest of the wall time."""
        t0 = time.perf_counter()
        emb = self.codebook.embeddings                           # unit rows
        f = K.normalize_rows(codes, "codes")
        N, M = emb.shape[0], f.shape[0]
        chunks = [(a, min(a + LOOKUP_CHUNK, N)) for a in range(0, N, LOOKUP_CHUNK)]
        ready = [threading.Event() for _ in chunks]
        failed: list = []
        if lookup.full is None:                                  # cached, or the identity
            for event in ready:
                event.set()
        next_chunk = itertools.count()                           # shared; next() is atomic
        tops: list = []
        lookup_s = [0.0]

        def look() -> None:                                      # the chunks' source bins,
            t = time.perf_counter()                              # in order, ahead of the
            try:                                                 # scoring (a static object's
                for (a, b), event in zip(chunks, ready):        # about 0.1 ms a chunk, by
                    lookup.chunk(a, b)                           # the azimuth symmetry)
                    event.set()
            except BaseException as exc:
                failed.append(exc)
                for event in ready:
                    event.set()
                raise
            finally:
                lookup_s[0] = time.perf_counter() - t

        def score() -> None:                                     # chunks in parallel (BLAS x1)
            block = np.empty((min(SCORE_BLOCK, N), emb.shape[1]), np.float32)
            top, part = np.full(M, -np.inf, np.float32), np.empty(M, np.float32)
            tops.append(top)
            while (i := next(next_chunk)) < len(chunks):
                ready[i].wait()
                if failed:
                    return
                a, b = chunks[i]
                src = lookup.chunk_done(a, b)                    # None: the identity
                for j0 in range(a, b, SCORE_BLOCK):
                    j1 = min(j0 + SCORE_BLOCK, b)
                    c = (emb[j0:j1] if src is None else          # c[nearest(A R_j F_R)]
                         np.take(emb, src[j0 - a:j1 - a], axis=0, out=block[:j1 - j0],
                                 mode="clip"))
                    o = out[:, j0:j1]
                    np.matmul(f, c.T, out=o)                     # s = f c' (unit rows)
                    np.maximum(top, o.max(axis=1, out=part), out=top)  # max_j s_mj

        def look_then_score() -> None:                           # the calling thread
            if lookup.full is not None:
                look()
            score()

        T.with_helpers(look_then_score, score)
        np.max(tops, axis=0, out=row_max)                        # max over the threads
        self._remember_lookup(lookup)
        self._add_time("lookup_ms", lookup_s[0])
        self._add_time("scoring_ms", time.perf_counter() - t0 - lookup_s[0])
        return out

    # -- update: fused likelihood and Bayes update -------------------------------------------
    def fused_bayes(self, prior: np.ndarray, log_prior_weights: np.ndarray, sims: list,
                    row_max: list, sigma: float, s_max: Sequence[float]
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """prod_c Phi(s^c / s^c_max) times each prior histogram P_m^-, normalised per row
        (Bayes' rule), rows over threads. Returns ``(posterior, log eta, marginal)``: the
        posterior is ``sims[0]`` overwritten (read-only), log eta_m (M,) float64 (``-inf``
        for a row whose likelihood is zero under its prior, the row then kept as the
        prior), and the marginal R_t = sum_m w_m P_m (float64, normalised, with ``log w_m =
        log_prior_weights + log eta_m``) where the kernel path adds it up on the way, else
        ``None``. Times stages ``update_ms`` and (the marginal) ``expectation_ms``."""
        with self.stage("update_ms"):
            M = prior.shape[0]
            log_eta = np.empty(M)
            parts: list = []

            def in_cache(rows: slice) -> None:                    # rows in parallel (GIL-free)
                # each particle's row scaled by its best bin so that float32 does not
                # underflow where the cameras' best bins disagree (the scale goes back into
                # log eta), w_m P_m added to the marginal while the row is in cache
                acc = K.MarginalAccumulator(prior.shape[1], log_prior_weights[rows])
                parts.append(acc)
                log_eta[rows] = K.fused_bayes_rows(prior[rows], [s[rows] for s in sims], sigma,
                                                   s_max, row_max=[r[rows] for r in row_max],
                                                   marginal=acc)

            def whole(rows: slice) -> None:                       # the same, whole rows
                log_lik = None
                for s, top in zip(sims, s_max):                   # K.fuse_log_likelihoods,
                    term = K.log_rotation_likelihood(s[rows], sigma, top,
                                                     inplace=True)  # accumulated in place
                    log_lik = term if log_lik is None else np.add(log_lik, term, out=log_lik)
                top = log_lik.max(axis=1, keepdims=True)
                lik = np.exp(np.subtract(log_lik, top, out=log_lik), out=log_lik)
                eta_rows = K.bayes_rows(prior[rows], lik)         # lik <- posterior rows
                with np.errstate(divide="ignore"):
                    log_eta[rows] = top[:, 0].astype(np.float64) + np.log(eta_rows)

            T.parallel_rows(M, in_cache if self.path is KernelPath.IN_CACHE else whole)
        with self.stage("expectation_ms"):                       # the threads' sums of w_m P_m
            marginal = K.MarginalAccumulator.combine(parts) if parts else None
        return _readonly(sims[0]), log_eta, marginal
