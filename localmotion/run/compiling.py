"""Noticing that numba compiles the compiled engine rather than loading it from its cache.

numba announces a compilation (the event `numba:compile`) only when its cache has no entry
for the function; a load from the cache announces nothing. numba is imported when a block
that wants the notice begins, so that the scalar loop never pays for it.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any


@contextlib.contextmanager
def compiles_noticed(notice: Callable[[], None] | None) -> Iterator[None]:
    """Within the block, call `notice()` once, as numba begins its first compilation;
    loading from numba's cache calls nothing (None: no notice, numba not imported)."""
    if notice is None:
        yield
        return
    from numba.core import event

    class FirstCompile(event.Listener):  # type: ignore[misc]
        """Calls `notice` at the first compilation it hears of."""

        heard = False

        def on_start(self, ev: Any) -> None:
            if not self.heard:
                self.heard = True
                notice()

        def on_end(self, ev: Any) -> None:
            """Nothing: the notice is given at the start."""

    with event.install_listener("numba:compile", FirstCompile()):
        yield
