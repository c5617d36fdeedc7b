"""The multi-view RBPF's threads: a small pool for the row- and chunk-parallel kernels, with
BLAS kept on one thread inside them.

numpy's ufuncs, the numba kernels (``nogil``) and single-threaded BLAS release the GIL, so
the filter's rows and chunks run truly in parallel on :data:`N_THREADS` threads.
"""

from __future__ import annotations

import contextlib
import os
from concurrent.futures import Future, ThreadPoolExecutor
from typing import Any, Callable, Sequence

import numpy as np

__all__ = ["N_THREADS", "one_blas_thread", "parallel_rows", "with_helpers", "wait_all"]

#: Threads for the parallel parts of a step (histogram blur, scoring, likelihood and Bayes
#: update); set it to 1 to run the filter on one thread.
N_THREADS = max(1, min(2, os.cpu_count() or 1))
_POOL: ThreadPoolExecutor | None = None
_BLAS: Any = None


def one_blas_thread():
    """A context in which BLAS runs single-threaded (threadpoolctl). The filter splits its
    matrix products over its own threads instead: OpenBLAS's idle workers otherwise spin
    after every call and take a core from the blur and update threads that follow (on 2
    cores, measured 22 % slower steps). It also makes BLAS sums independent of the thread
    count (a PCA fit the same wherever it runs). A no-op without threadpoolctl."""
    global _BLAS
    if _BLAS is None:
        try:
            from threadpoolctl import ThreadpoolController
            _BLAS = ThreadpoolController()
        except ImportError:                                  # pragma: no cover
            _BLAS = False
    return _BLAS.limit(limits=1, user_api="blas") if _BLAS else contextlib.nullcontext()


def _pool() -> ThreadPoolExecutor:
    global _POOL
    if _POOL is None:
        _POOL = ThreadPoolExecutor(max_workers=N_THREADS, thread_name_prefix="probrob-rbpf")
    return _POOL


def wait_all(futures: Sequence[Future]) -> None:
    """Wait for every future, then raise the first one's exception, if any (no thread is
    left running when the caller sees the error)."""
    errors = [f.exception() for f in futures]
    for err in errors:
        if err is not None:
            raise err


def parallel_rows(n: int, fn: Callable[[slice], None]) -> None:
    """Call ``fn(rows)`` on ``N_THREADS`` contiguous slices of ``range(n)``, in threads."""
    bounds = np.linspace(0, n, min(N_THREADS, n) + 1).astype(int)
    parts = [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
    if len(parts) == 1:
        fn(parts[0])
        return
    wait_all([_pool().submit(fn, part) for part in parts])


def with_helpers(main: Callable[[], None], helper: Callable[[], None]) -> None:
    """Run ``main()`` in the calling thread and ``helper()`` in ``N_THREADS - 1`` pool
    threads at once; wait for all of them (also when one fails), then raise the first error.

    A helper may wait for something ``main`` does (the scoring threads wait for the chunks
    the caller looks up): the caller's thread is never queued behind the pool, so two
    filters stepping in two threads of their own share the pool without a deadlock."""
    futures = [_pool().submit(helper) for _ in range(N_THREADS - 1)]
    try:
        main()
    finally:
        wait_all(futures)
