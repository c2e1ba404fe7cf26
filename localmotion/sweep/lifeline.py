"""Worker processes that end with the process that started them.

A worker blocked in an episode never notices that its parent was killed (SIGKILL leaves no
chance to clean up): a daemon thread polls the parent's pid and ends the worker when it
changes, so a killed benchmark leaves no process behind (and none holding its stdout).
"""

from __future__ import annotations

import os
import threading
import time

POLL_S = 0.2  # how often a worker checks its parent [s]
ORPHAN_EXIT_CODE = 70  # exit status of a worker whose parent died


def exit_with_parent(parent_pid: int) -> None:
    """End this process (at once, without cleanup) as soon as `parent_pid` is no longer its
    parent; returns immediately, the watch runs in a daemon thread."""
    if os.getppid() != parent_pid:
        os._exit(ORPHAN_EXIT_CODE)

    def watch() -> None:
        while os.getppid() == parent_pid:
            time.sleep(POLL_S)
        os._exit(ORPHAN_EXIT_CODE)

    threading.Thread(target=watch, name="localmotion-parent-watch", daemon=True).start()
