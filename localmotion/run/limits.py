"""A wall-clock limit on one episode, so that a controller that never returns cannot hang a run.

The limit is a real-time interval timer (SIGALRM) whose handler raises `EpisodeTimeout` in
the main thread, wherever it is: inside `compute`, `reset`, a `sleep`, or the simulator. It
is a `BaseException`, so a controller's own `except Exception` does not swallow it. Code that
never returns to the interpreter (a C loop) is out of its reach: the process pool's watchdog
ends such a worker from outside.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator

EPISODE_LIMIT_S = 1800.0  # default wall-clock limit of one episode [s]


class EpisodeTimeout(BaseException):
    """The episode ran longer than its wall-clock limit."""

    def __init__(self, limit_s: float) -> None:
        self.limit_s = limit_s
        super().__init__(timed_out(limit_s))


def timed_out(limit_s: float) -> str:
    """The error recorded for an episode stopped at its limit."""
    return f"timed out after {limit_s:g} s"


@contextlib.contextmanager
def wall_clock_limit(limit_s: float | None) -> Iterator[None]:
    """Raise `EpisodeTimeout` in this thread once `limit_s` [s] of wall time have passed.

    No limit for None, or off the main thread (signals reach the main thread only: Dask's
    worker threads run episodes without one).
    """
    if limit_s is None or threading.current_thread() is not threading.main_thread():
        yield
        return

    def expire(signum: int, frame: object) -> None:
        raise EpisodeTimeout(limit_s)

    previous = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, limit_s)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
