"""A line on stderr while numba compiles for more than :data:`NOTICE_AFTER` seconds.

Numba compiles a kernel signature on its first call and keeps it in its on-disk cache
(``cache=True``); only a run that finds no cache (the first after an install, or after a kernel's
source changed) compiles, and then for tens of seconds. A numba event listener starts a timer
when the outermost compilation begins; if it is still compiling when the timer fires, one line
says so, once per process. The notice goes to stderr, never to a run's outputs
(``tests/planner/test_compile_notice.py`` pins it).
"""

from __future__ import annotations

import sys
import threading

from numba.core import event

NOTICE_AFTER = 2.0  # [s] of compiling before the notice is printed
MESSAGE = (
    "parkcosim: compiling numba kernels (first use after an install or a change; "
    "they are cached for later runs) ..."
)


class CompileNotice(event.Listener):  # type: ignore[misc]
    """Prints :data:`MESSAGE` on stderr once when a compilation runs past ``after`` seconds."""

    def __init__(self, after: float = NOTICE_AFTER) -> None:
        self.after = after
        self.depth = 0  # nested compilations (a kernel compiles the kernels it calls)
        self.timer: threading.Timer | None = None
        self.printed = False

    def on_start(self, ev: event.Event) -> None:
        self.depth += 1
        if self.depth == 1 and not self.printed:
            self.timer = threading.Timer(self.after, self._notice)
            self.timer.daemon = True
            self.timer.start()

    def on_end(self, ev: event.Event) -> None:
        self.depth = max(self.depth - 1, 0)
        if self.depth == 0 and self.timer is not None:
            self.timer.cancel()
            self.timer = None

    def _notice(self) -> None:
        if self.depth > 0 and not self.printed:
            self.printed = True
            print(MESSAGE, file=sys.stderr, flush=True)


_installed: CompileNotice | None = None


def install() -> CompileNotice:
    """Listen to numba's compilations (once per process); the listener."""
    global _installed
    if _installed is None:
        _installed = CompileNotice()
        event.register("numba:compile", _installed)
    return _installed
