"""Multi-view Rao-Blackwellised particle filter over object pose (Naik et al. ICRA 2022).

PoseRBPF (Deng et al., T-RO 2021) extended with external cameras: M translation particles
in the robot-camera frame, each with a histogram over the orientation grid, initialised
from a mixture with one Gaussian per camera that sees the object, propagated through the
slides' transform chains, weighted by the codebook likelihood fused over cameras (the
product), resampled by the marginals of their histograms (low variance); the estimate is
the Henze-Zirkler switched translation expectation and the temporally fused orientation.

The single-view PoseRBPF baseline is the same filter with ``cameras=("robot",)``.
"""

from __future__ import annotations

import enum
import itertools
import sys
import threading
import time
from typing import Any, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from probrob.core.estimator import Estimate, Estimator
from probrob.core.resampling import systematic_resample
from probrob.core.weights import normalize_log_weights
from probrob.tracking import kernels as K
from probrob.tracking import threads as T
from probrob.tracking.belief import RBPFBelief
from probrob.tracking.codebook import Codebook
from probrob.tracking.crops import crop_at, crop_boxes, ray_rotation
from probrob.tracking.observations import (TranslationPrior, check_control, check_observation,
                                           check_prior, check_view)

__all__ = ["MultiViewRBPF", "KernelPath"]

#: Codebook bins per block of the scoring (4,096 x d = 64 floats: 1 MB gathered rows, a
#: 1.6 MB block of similarities; 4,096-8,192 measured best, 20 % less CPU than whole rows).
SCORE_BLOCK = 4096


class _BinMatrices:
    """``grid_matrices[index]`` of the kernels, as the orientations the belief's bins stand
    for (F_L R_k F_R), computed only for the bins asked for."""

    def __init__(self, belief: RBPFBelief):
        self._belief = belief

    def __getitem__(self, index) -> np.ndarray:
        return self._belief.bin_matrices(index)


#: Bins per chunk of the scoring: the rotation lookup runs chunk by chunk ahead of the
#: scoring (a multiple of SCORE_BLOCK; numpy's per-call overhead is then a few per cent of
#: the lookup's work).
LOOKUP_CHUNK = 16384


class _SourceBins:
    """``src[j]``: the codebook row that camera c sees for reference-grid bin j,
    ``nearest(left R_j right)``. Either known (``src``; ``None`` with no ``left``: the
    identity) or computed chunk by chunk by the calling thread (:meth:`chunk`) into
    ``full``, which the filter caches afterwards (``key``)."""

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


class MultiViewRBPF(Estimator):
    """Multi-view RBPF object pose tracker; state ``(t, rotvec)`` of ``T^{cr}_{o}``.

    Parameters
    ----------
    codebook : Codebook
        Embeddings of every grid rotation for the tracked object.
    encoder : CropEncoder
        The fitted encoder the codebook was built with (same ``fingerprint``).
    cameras : sequence of str, optional
        Names of the views to use (``None``: every view; ``("robot",)``: the single-view
        PoseRBPF baseline, same code path).
    n_particles : int
        M.
    crop_size_m : float
        Side of the crop in metres at the object (as in the codebook renders).
    likelihood_sigma : float
        Width of PoseRBPF's mapping Phi of cosine similarity to likelihood (0.05).
    translation_noise_m : float
        Standard deviation of the translation motion noise per step and axis.
    rotation_noise_bins : float
        Standard deviation, in bins, of the Gaussian that blurs the histograms per step.
    histogram_floor : float
        Fraction of each histogram's mass spread uniformly after the blur (keeps every
        orientation possible; PoseRBPF clamps at 1e-5).
    n_best_orientations : int
        L of the orientation expectation.
    a_prev : float
        a_{t-1} of the temporal fusion (a_t = 1 - a_prev).
    p_thres : float
        Fraction of the L best bins within ``r_thresh_deg`` of the propagated previous
        estimate above which it is fused.
    r_thresh_deg : float
    normality_alpha : float
        Level of the Henze-Zirkler tests.
    default_prior_std_m : float
        With ``reset(prior=None)``: one Gaussian of this spread 1 m ahead of the robot camera.
    kernel_path : KernelPath
        ``IN_CACHE`` (default, fast) or ``WHOLE_ARRAY`` (the reference it is tested against).

    Attributes
    ----------
    timings_ : dict of str to float
        Milliseconds spent in the last predict and update by stage (``resample_ms``,
        ``blur_ms``, ``crop_encode_ms``, ``lookup_ms``, ``scoring_ms``, ``update_ms``,
        ``expectation_ms``), for ``probrob bench tracking``.
    """

    state_dim = 6
    angular_dims = (3, 4, 5)

    def __init__(self, codebook: Codebook, encoder: Any, *, cameras: Sequence[str] | None = None,
                 n_particles: int = 100, crop_size_m: float = 0.3, likelihood_sigma: float = 0.05,
                 translation_noise_m: float = 0.005, rotation_noise_bins: float = 0.7,
                 histogram_floor: float = 1e-3, n_best_orientations: int = 20,
                 a_prev: float = 0.5, p_thres: float = 0.5, r_thresh_deg: float = 15.0,
                 normality_alpha: float = 0.05, default_prior_std_m: float = 0.1,
                 kernel_path: KernelPath = KernelPath.IN_CACHE):
        self.codebook = codebook
        self.encoder = encoder
        self.cameras = cameras
        self.n_particles = n_particles
        self.crop_size_m = crop_size_m
        self.likelihood_sigma = likelihood_sigma
        self.translation_noise_m = translation_noise_m
        self.rotation_noise_bins = rotation_noise_bins
        self.histogram_floor = histogram_floor
        self.n_best_orientations = n_best_orientations
        self.a_prev = a_prev
        self.p_thres = p_thres
        self.r_thresh_deg = r_thresh_deg
        self.normality_alpha = normality_alpha
        self.default_prior_std_m = default_prior_std_m
        self.kernel_path = kernel_path

    # -- reset -------------------------------------------------------------------------------
    def _check_params(self) -> None:
        if not isinstance(self.codebook, Codebook):
            raise ValueError(f"codebook: expected a Codebook, got {type(self.codebook).__name__}")
        self.codebook.check_matches(encoder_fingerprint=self.encoder.fingerprint)
        n = self.n_particles
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 5:
            raise ValueError(f"n_particles: expected an integer >= 5, got {n!r}")
        for name in ("crop_size_m", "likelihood_sigma", "rotation_noise_bins"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{name}: expected a positive number, got {v!r}")
        if not (0 <= self.histogram_floor < 1 and self.translation_noise_m >= 0):
            raise ValueError("histogram_floor / translation_noise_m: expected 0 <= floor < 1 "
                             "and a non-negative noise")
        if not isinstance(self.kernel_path, KernelPath):
            raise ValueError(f"kernel_path: expected a KernelPath, got {self.kernel_path!r}")
        if self.cameras is not None and (isinstance(self.cameras, str) or not self.cameras):
            raise ValueError(f"cameras: expected None or a non-empty sequence of names, got "
                             f"{self.cameras!r}")

    def _reset(self, prior: Any, rng: np.random.Generator) -> RBPFBelief:
        self._check_params()
        if prior is None:
            prior = TranslationPrior.from_detections([[0.0, 0.0, 1.0]],
                                                     [self.default_prior_std_m], ("robot",))
        mu, S, w, names = check_prior(prior)
        grid = self.codebook.grid
        self._kernel = K.gaussian_kernel(self.rotation_noise_bins)
        if self._kernel.size // 2 >= min(grid.n_azimuth, grid.n_inplane):
            raise ValueError(f"rotation_noise_bins: {self.rotation_noise_bins!r} gives a blur "
                             f"radius of {self._kernel.size // 2} bins, expected fewer than "
                             f"the grid's {min(grid.n_azimuth, grid.n_inplane)}")
        self._lookup_cache: dict[tuple, np.ndarray] = {}
        self._scratch: dict[str, Any] = {}
        self.timings_: dict[str, float] = {}
        M = int(self.n_particles)
        t, origin = K.sample_mixture(mu, S, w, M, rng)        # T_0 ~ sum_i phi_i N(mu_i, S_i)
        h = np.full((M, grid.n_rotations), 1.0 / grid.n_rotations, dtype=np.float32)
        return RBPFBelief(t, np.zeros(M), h, origin, grid, names, None, False,
                          {"observed": False})

    # -- predict -----------------------------------------------------------------------------
    def _quantized(self, R: np.ndarray) -> tuple[np.ndarray, tuple]:
        """R rounded to a rotation vector on a lattice of a quarter bin, and its key: lookups
        are cached per quantised rotation (the error, at most an eighth of a bin per axis,
        is well below the grid's own half bin)."""
        q = self.codebook.grid.step_rad / 4
        n = np.rint(Rotation.from_matrix(R).as_rotvec() / q)
        return Rotation.from_rotvec(n * q).as_matrix(), tuple(int(v) for v in n)

    def _bin_lookup(self, left: np.ndarray, right: np.ndarray | None = None) -> _SourceBins:
        """The source bins src[k] = nearest(left' R_k right'), the bin that a map R -> left R
        right sends onto bin k (a gather): the identity when both are within a quarter bin
        of the identity, a cached array per quarter-bin quantised (left, right), else to be
        computed by the scoring threads (and cached by :meth:`_remember_lookup`)."""
        grid = self.codebook.grid
        right = np.eye(3) if right is None else right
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

    def _predict(self, control: Any) -> RBPFBelief:
        with T.one_blas_thread():
            return self._predict_body(control)

    def _predict_body(self, control: Any) -> RBPFBelief:
        t_start = time.perf_counter()
        A, B, external = check_control(control)
        b: RBPFBelief = self.belief_
        rng = self.rng_
        idx = systematic_resample(b.weights, rng)              # low-variance, by eta_m
        R_prev = b.orientation().as_matrix()
        T = np.tile(np.eye(4), (b.n, 1, 1))
        T[:, :3, :3] = R_prev
        T[:, :3, 3] = b.translations[idx]
        moved = K.propagate_robot_camera(T, A, B)              # T^cr_t_cr_t-1 T T^o_t-1_o_t
        origins = b.origins[idx]
        for name, (T_prev, T_now) in external.items():
            if name in b.origin_names:
                sel = origins == b.origin_names.index(name)
                moved[sel] = K.propagate_external_camera(T[sel], T_prev, T_now, None, B)
        t = moved[:, :3, 3] + rng.normal(0.0, self.translation_noise_m, (b.n, 3))
        t_resampled = time.perf_counter()
        grid = self.codebook.grid
        # histogram transport by R' = R_A R R_B: bin k now stands for F_L R_k F_R, with
        # F_L = R_A F_L and F_R = F_R R_B (exact; a nearest-bin gather would round every
        # small step away). The lookups of the update fold the frames in.
        F_L = Rotation.from_matrix(A[:3, :3] @ b.frame_left).as_matrix()
        F_R = Rotation.from_matrix(b.frame_right @ B[:3, :3]).as_matrix()
        h = (self._blur_offspring(b.histograms, idx) if self.kernel_path is KernelPath.IN_CACHE
             else self._blur_offspring_whole(b.histograms, idx))
        rotation = None
        if b.rotation is not None:
            rotation = Rotation.from_matrix(A[:3, :3] @ R_prev @ B[:3, :3]).as_quat()
        info = {**b.info, "n_resampled_unique": int(np.unique(idx).size)}
        belief = RBPFBelief(t, np.zeros(b.n), _readonly(h), origins, grid, b.origin_names,
                            rotation, b.observed, info, F_L, F_R)
        self.timings_ = {"resample_ms": 1e3 * (t_resampled - t_start),
                         "blur_ms": 1e3 * (time.perf_counter() - t_resampled)}
        return belief

    def _blur_offspring(self, histograms: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Row m of the result is parent ``idx[m]``'s histogram blurred (orientation motion
        noise) with the uniform floor: each parent is blurred once, into its first
        offspring's row, and copied to its other offspring (they share the parent's
        histogram), parents split over threads. A fresh (M, n_rotations) float32 array."""
        grid = self.codebook.grid
        M, N = idx.size, grid.n_rotations
        order = np.argsort(idx, kind="stable")                # identity for systematic
        sorted_idx = idx[order]
        parents, starts, counts = np.unique(sorted_idx, return_index=True, return_counts=True)
        direct = bool(np.all(order == np.arange(M)))
        out = self._fresh_histograms()
        work = self._scratch.get("blur_work")
        if work is None or work.shape[0] != T.N_THREADS:
            work = self._scratch["blur_work"] = np.stack(
                [K.blur_work(grid.shape, self._kernel.size // 2) for _ in range(T.N_THREADS)])
        eps = float(self.histogram_floor)
        slots = iter(range(T.N_THREADS))

        def blur(groups: slice) -> None:                       # groups in parallel (GIL-free)
            w = work[next(slots)]
            for g in range(groups.start, groups.stop):
                first = order[starts[g]]
                K.blur_histogram_into(histograms[parents[g]], out[first], self._kernel,
                                      grid.shape, w, floor=eps)
                if counts[g] > 1:                               # offspring share the parent's
                    if direct:
                        out[starts[g] + 1:starts[g] + counts[g]] = out[first]
                    else:
                        out[order[starts[g] + 1:starts[g] + counts[g]]] = out[first]

        T.parallel_rows(parents.size, blur)
        return out

    def _blur_offspring_whole(self, histograms: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """:meth:`_blur_offspring` with whole-array kernels: the unique parents gathered,
        blurred by ``scipy.ndimage`` (rows split over threads), and taken by offspring."""
        grid = self.codebook.grid
        unique, inverse = np.unique(idx, return_inverse=True)
        U, N = unique.size, grid.n_rotations
        h = np.take(histograms, unique, axis=0, out=self._buffer("unique", U), mode="clip")
        blurred, scratch = self._buffer("blurred", U), self._buffer("scratch", U)

        def blur(rows: slice) -> None:                          # rows in parallel (GIL-free)
            K.blur_histograms(h[rows], self._kernel, grid.shape, out=blurred[rows],
                              scratch=scratch[rows], floor=float(self.histogram_floor),
                              method=K.BlurMethod.NDIMAGE)

        T.parallel_rows(U, blur)
        return np.take(blurred, inverse.reshape(-1), axis=0)

    def _fresh_histograms(self) -> np.ndarray:
        """A writable (M, n_rotations) float32 array for a new belief: one this filter made
        earlier that nothing references any more (no belief, estimate or view holds it), else
        a new one. Reuse spares the page faults of a fresh 77 MB array on the full grid (about
        a copy's time); a belief's histograms are never written once it is made."""
        pool = self._scratch.setdefault("pool", [])
        for a in pool:
            if sys.getrefcount(a) <= 3:             # the pool, the loop variable, the argument
                a.setflags(write=True)
                return a
        a = np.empty((int(self.n_particles), self.codebook.grid.n_rotations), np.float32)
        if len(pool) < 4:
            pool.append(a)
        return a

    def _buffer(self, name: str, rows: int) -> np.ndarray:
        """A reused float32 work array of shape (rows, n_rotations) (never part of a belief)."""
        N = self.codebook.grid.n_rotations
        buf = self._scratch.get(name)
        if buf is None or buf.shape[0] < rows:
            buf = np.empty((max(rows, int(self.n_particles)), N), dtype=np.float32)
            self._scratch[name] = buf
        return buf[:rows]

    # -- update ------------------------------------------------------------------------------
    def _views_to_use(self, observation: Any) -> list:
        views = check_observation(observation)
        channels = 3 if len(self.encoder.crop_shape) == 3 else 1
        checked = [(v,) + check_view(v, k, channels) for k, v in enumerate(views)]
        if self.cameras is not None:
            checked = [c for c in checked if c[0].name in self.cameras]
        return [c for c in checked if bool(c[0].sees_object)]

    def _camera_lookup(self, b: RBPFBelief, T_cr_c) -> tuple:
        """Camera c's particles ``p`` (M, 3) and its codebook rows' source bins
        (:class:`_SourceBins`; computed, if not cached, by the scoring threads)."""
        T_c_cr = np.linalg.inv(T_cr_c)
        p = b.translations @ T_c_cr[:3, :3].T + T_c_cr[:3, 3]     # particles in camera c
        # codebook rows seen by camera c: R^c_o = R_ray' R^c_cr R^cr_o(j) (allocentric)
        # bin j stands for F_L R_j F_R (pending motion), so A = R_ray' R^c_cr F_L
        A = ray_rotation(b.weights @ p).T @ T_c_cr[:3, :3] @ b.frame_left
        # the rows' source bins src[j] = nearest(A R_j F_R); the scoring threads look them
        # up and gather c[src] block by block
        return p, self._bin_lookup(A.T, b.frame_right.T)

    def _camera_codes(self, p: np.ndarray, image, K_cam) -> np.ndarray:
        """f(Z_t(T_m)): the crops about camera c's particles, encoded, (M, d)."""
        centers, sides = crop_boxes(K_cam, p, self.crop_size_m)
        crops = crop_at(image, centers, sides, self.encoder.crop_shape[:2])
        return self.encoder.encode(crops)

    def _camera_similarity(self, codes: np.ndarray, lookup: _SourceBins, out: np.ndarray,
                           row_max: np.ndarray, timings: dict) -> np.ndarray:
        """Cosine similarities s_mj of camera c's crop embeddings with the codebook rows that
        camera c sees for every reference-grid bin j into ``out`` (M, N) float32, and each
        row's best into ``row_max`` (M,).

        :func:`K.cosine_similarity` by chunks of :data:`LOOKUP_CHUNK` bins that the threads
        take in turn: the calling thread looks up every chunk's source rows ``src[j]`` first
        (unless cached), in order, while the pool's threads score the chunks already looked
        up (:func:`probrob.tracking.threads.with_helpers`); a
        chunk is scored by blocks of :data:`SCORE_BLOCK` bins: the codebook rows
        ``c[src[j]]`` gathered (1 MB, in cache), multiplied, and the block's best per row
        taken while the block is in cache (no 49 MB gathered codebook written and read
        back, no second pass over ``out``). ``timings``: ``lookup_ms`` the lookup's time,
        ``scoring_ms`` the rest of the wall time."""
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
            try:                                                 # scoring (one thread: numpy's
                for (a, b), event in zip(chunks, ready):        # trig in two threads is slower
                    lookup.chunk(a, b)                           # than in one here)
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
        wall, looked = time.perf_counter() - t0, lookup_s[0]
        for key, dt in (("lookup_ms", looked), ("scoring_ms", wall - looked)):
            timings[key] = timings.get(key, 0.0) + 1e3 * dt
        return out

    def _update(self, observation: Any) -> RBPFBelief:
        with T.one_blas_thread():
            return self._update_body(observation)

    def _update_body(self, observation: Any) -> RBPFBelief:
        views = self._views_to_use(observation)                   # validates everything
        b: RBPFBelief = self.belief_
        names = tuple(v.name for v, *_ in views)
        timings: dict[str, float] = {}
        if not views:                                             # nobody sees the object
            return RBPFBelief(b.translations, b.log_weights, b.histograms, b.origins, b.grid,
                              b.origin_names, b.rotation, False,
                              {"observed": False, "cameras_used": ()}, b.frame_left,
                              b.frame_right)
        # camera 0's similarities become the posterior (a fresh array, kept by the belief);
        # the others go to reused work arrays. Each camera's crops are cut and encoded, then
        # its bins are looked up and scored by the scoring threads
        t0 = time.perf_counter()
        lookups = [self._camera_lookup(b, T) for _, _, _, T in views]
        codes = [self._camera_codes(p, img, Kc) for (p, _), (_, img, Kc, _) in
                 zip(lookups, views)]
        timings["crop_encode_ms"] = 1e3 * (time.perf_counter() - t0)
        row_max = [np.empty(b.n, np.float32) for _ in views]
        sims = [self._camera_similarity(c, lookup, self._fresh_histograms() if i == 0
                                        else self._buffer(f"sim{i}", b.n), row_max[i], timings)
                for i, (c, (_, lookup)) in enumerate(zip(codes, lookups))]
        t0 = time.perf_counter()
        if not all(np.all(np.isfinite(r)) for r in row_max):
            raise ValueError("observation: NaN or inf cosine similarities (the crops' "
                             "embeddings or the codebook are not finite)")
        s_max = [float(r.max()) for r in row_max]                 # s_max of the frame
        if not all(top > 0 for top in s_max):                     # (NaN fails too)
            raise ValueError(f"observation: all-zero likelihood: the best cosine similarity "
                             f"of a camera's crops with the codebook is {min(s_max):g} "
                             "(expected > 0); check the codebook, the crops and the encoder")
        timings["scoring_ms"] += 1e3 * (time.perf_counter() - t0)
        t0 = time.perf_counter()
        log_eta = np.empty(b.n)
        parts: list = []

        def bayes(rows: slice) -> None:                           # rows in parallel (GIL-free)
            # prod_c P(cZ | T, R) (K.log_rotation_likelihood per camera, summed), scaled per
            # particle by its best bin so that float32 does not underflow when the cameras'
            # best bins disagree (the scale goes back into log eta), then Bayes' rule
            # (K.bayes_rows) and w_m P_m added to the marginal: one particle at a time, in cache
            acc = K.MarginalAccumulator(b.grid.n_rotations, b.log_weights[rows])
            parts.append(acc)
            log_eta[rows] = K.fused_bayes_rows(b.histograms[rows], [s[rows] for s in sims],
                                               self.likelihood_sigma, s_max,
                                               row_max=[r[rows] for r in row_max],
                                               marginal=acc)

        def bayes_whole(rows: slice) -> None:                     # the same, whole rows
            log_lik = None
            for s, top in zip(sims, s_max):                       # K.fuse_log_likelihoods,
                term = K.log_rotation_likelihood(s[rows], self.likelihood_sigma, top,
                                                 inplace=True)    # accumulated in place
                log_lik = term if log_lik is None else np.add(log_lik, term, out=log_lik)
            top = log_lik.max(axis=1, keepdims=True)
            lik = np.exp(np.subtract(log_lik, top, out=log_lik), out=log_lik)
            eta_rows = K.bayes_rows(b.histograms[rows], lik)      # lik <- posterior rows
            with np.errstate(divide="ignore"):
                log_eta[rows] = top[:, 0].astype(np.float64) + np.log(eta_rows)

        T.parallel_rows(b.n, bayes if self.kernel_path is KernelPath.IN_CACHE else bayes_whole)
        post = sims[0]
        if np.any(np.isnan(log_eta)) or not np.any(np.isfinite(log_eta)):
            raise ValueError("observation: all-zero likelihood under every particle's "
                             "histogram (no particle's crops match the codebook); check the "
                             "codebook, the camera poses and likelihood_sigma")
        log_w = b.log_weights + log_eta                           # w_m ~ eta_m
        log_w, _ = normalize_log_weights(log_w)
        t1 = time.perf_counter()
        marginal = K.MarginalAccumulator.combine(parts) if parts else None   # R_ijk,t
        if marginal is None:                                      # the reference path
            marginal = (np.exp(log_w).astype(np.float32) @ post).astype(np.float64)
            marginal /= marginal.sum()
        mats = _BinMatrices(b)
        expectation = K.orientation_expectation(marginal, mats, self.n_best_orientations,
                                                alpha=self.normality_alpha,
                                                cell_rad=b.grid.step_rad)
        previous = None if b.rotation is None else Rotation.from_quat(np.array(b.rotation))
        fused = K.temporal_fusion(expectation, mats, previous, a_prev=self.a_prev,
                                  r_thresh=np.deg2rad(self.r_thresh_deg), p_thres=self.p_thres)
        info = {"observed": True, "cameras_used": names,
                "n_resampled_unique": b.info.get("n_resampled_unique", b.n),
                "orientation_unimodal": expectation.unimodal,
                "orientation_p_value": expectation.p_value,
                "fusion_case": fused.case.name,
                "consistent_fraction": fused.consistent_fraction}
        belief = RBPFBelief(b.translations, log_w, _readonly(post), b.origins, b.grid,
                            b.origin_names, fused.rotation.as_quat(), True, info, b.frame_left,
                            b.frame_right)
        belief._set_marginal(marginal)                            # estimate() reuses it
        t2 = time.perf_counter()
        timings.update({"update_ms": 1e3 * (t1 - t0), "expectation_ms": 1e3 * (t2 - t1)})
        self.timings_ = {**getattr(self, "timings_", {}), **timings}
        return belief

    # -- estimate ----------------------------------------------------------------------------
    def estimate(self) -> Estimate:
        """E(T_t) (Henze-Zirkler switched) and the fused E(R_t), as ``(t, rotvec)``."""
        self._check_is_reset("estimate")
        b: RBPFBelief = self.belief_
        tr = K.translation_expectation(b.translations, b.weights, alpha=self.normality_alpha)
        R = b.orientation()
        cov = np.zeros((6, 6))
        cov[:3, :3] = b.translation_cov()
        cov[3:, 3:] = b.orientation_cov(R)
        info = dict(b.info)
        info.update({"translation_unimodal": tr.unimodal, "translation_p_value": tr.p_value,
                     "translation_spread_m": float(np.sqrt(np.trace(cov[:3, :3]))),
                     "orientation_spread_deg": float(np.rad2deg(np.sqrt(np.trace(cov[3:, 3:]))))})
        return Estimate(np.concatenate([tr.value, R.as_rotvec()]), cov,
                        float(np.sqrt(max(np.trace(cov), 0.0))), b, info)
