"""The executor of a comparison's runs: joblib (or Dask), saved runs, and a clean stop.

:func:`execute` runs a list of ``joblib.delayed`` tasks and returns their results in task
order. Results come back as they finish (``return_as="generator_unordered"``) and are put
back in order by task index, so nothing depends on which worker finished first. While a
:class:`~probrob.experiments.checkpoint.RunStore` is active (:func:`using_store`), each
result is saved as it arrives, the ones saved by an interrupted comparison are loaded
instead of run again, and every result is the one read back from its file.

A failure or an interruption (Ctrl-C, and SIGTERM or SIGHUP through
:func:`~probrob.experiments.interrupts.signals_interrupt`) stops joblib's local worker
processes before the exception goes on, so none is left running.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from typing import Any, Iterator

from probrob.experiments.checkpoint import active_store, task_name
from probrob.experiments.interrupts import signals_interrupt


def shutdown_local_pool() -> None:
    """Stop joblib's worker processes now (loky's reusable executor, if one was started)."""
    from joblib.externals.loky import reusable_executor

    executor = getattr(reusable_executor, "_executor", None)
    if executor is not None:
        executor.shutdown(wait=True, kill_workers=True)


def _indexed(index: int, fn: Any, args: tuple, kwargs: dict) -> tuple[int, Any]:
    """Run one task in a worker and say which one it was."""
    return index, fn(*args, **kwargs)


def execute(tasks: list, jobs: int, progress: bool, desc: str, local_pool: bool = True) -> list:
    """Run ``tasks`` (``joblib.delayed`` calls) with ``n_jobs=jobs``; their results in task order.

    ``local_pool=False`` when joblib's backend is not the local one (Dask): its workers are
    not ours to stop.
    """
    from joblib import Parallel, delayed
    from tqdm.auto import tqdm

    store = active_store()
    names = [task_name(fn) for fn, _, _ in tasks]
    prefix = store.next_call() if store is not None else ""
    done = store.load(prefix, names) if store is not None else {}
    todo = [delayed(_indexed)(i, *task) for i, task in enumerate(tasks) if i not in done]
    bar = tqdm(total=len(tasks), initial=len(done), desc=desc, unit="run", disable=not progress,
               file=sys.stderr)
    with signals_interrupt():       # a signal during the clean-up below is ignored, not fatal
        results: Any = iter(())
        try:
            if todo:                # joblib starts dispatching here: inside the try
                results = Parallel(n_jobs=jobs, return_as="generator_unordered")(todo)
            for index, result in results:
                done[index] = result if store is None else store.save(prefix, index, names[index], result)
                bar.update()
        except BaseException:
            bar.leave = False       # erased, so that the error is the last thing on stderr
            with warnings.catch_warnings():     # joblib's "tasks ... have been cancelled": wanted
                warnings.simplefilter("ignore")
                getattr(results, "close", lambda: None)()
            if local_pool and jobs != 1:
                shutdown_local_pool()
            raise
        finally:
            bar.close()
    return [done[i] for i in range(len(tasks))]


#: The loggers of a Dask client's event loop: a client closed while its futures are pending
#: (a signal mid-comparison) makes them log each lost connection as an error.
_DASK_LOGGERS = ("distributed", "tornado")


@contextlib.contextmanager
def dask_backend(address: str) -> Iterator[None]:
    """joblib's tasks go to the Dask scheduler at ``address`` within the block.

    When the block is left by an exception (an :class:`~probrob.experiments.interrupts.
    Interrupted` signal among them), the client's lost connections are not logged: the
    command's one line says what happened, not the event loop's tracebacks.
    """
    import joblib
    from dask.distributed import Client

    client = Client(address, timeout="20s")
    try:
        with joblib.parallel_config(backend="dask"):
            yield
    except BaseException:
        for name in _DASK_LOGGERS:
            logging.getLogger(name).setLevel(logging.CRITICAL + 1)
        raise
    finally:
        client.close()
