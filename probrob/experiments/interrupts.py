"""Termination signals as an exception, so that a comparison ends its workers before it exits.

Python's default action for SIGTERM and SIGHUP ends the process at once: no ``finally``
block runs, and joblib's worker processes (and loky's resource tracker) are left running
with nobody to read their results. Inside :func:`signals_interrupt` these signals, and
SIGINT, raise :class:`Interrupted` in the main thread instead, so the code that started
workers gets to stop them (:func:`probrob.experiments.parallel.execute`) and the command
line ends with one line and exit status ``128 + signal number``, the shell's convention.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from typing import Iterator

#: The signals :func:`signals_interrupt` turns into :class:`Interrupted` (SIGHUP where it exists).
SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


class Interrupted(KeyboardInterrupt):
    """Raised in the main thread when a termination signal arrives.

    A subclass of ``KeyboardInterrupt``, so ``except Exception`` does not swallow it and
    code that already cleans up after Ctrl-C cleans up after SIGTERM and SIGHUP too.

    Attributes
    ----------
    signum : int
        The signal's number.
    """

    def __init__(self, signum: int) -> None:
        self.signum = int(signum)
        super().__init__(f"interrupted by {signal_name(self.signum)}")


def signal_name(signum: int) -> str:
    """``"SIGTERM"`` for ``signal.SIGTERM`` (the number as text if it has no name)."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return f"signal {signum}"


def _is_default(signum: int, handler: object) -> bool:
    if signum == signal.SIGINT:
        return handler is signal.default_int_handler
    return handler in (signal.SIG_DFL, None)


@contextlib.contextmanager
def signals_interrupt() -> Iterator[None]:
    """Within the block, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted` (once).

    Only signals whose handler is Python's default are taken over, and only in the main
    thread (elsewhere, and where a program installed its own handlers, the block changes
    nothing). The first signal raises; later ones, while the interrupted code cleans up,
    are ignored, so a second Ctrl-C does not cut the clean-up short. The previous handlers
    are back when the block ends.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    raised = []

    def handler(signum: int, frame: object) -> None:
        if not raised:
            raised.append(signum)
            raise Interrupted(signum)

    previous = {}
    for signum in SIGNALS:
        current = signal.getsignal(signum)
        if _is_default(signum, current):
            previous[signum] = current
            signal.signal(signum, handler)
    try:
        yield
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
