"""One line on stderr when the kernels start compiling in a process (numba compiles them on first use
and caches the machine code, next to the package or, where that folder is not writable, in the
user's cache folder: numba's ``UserWideCacheLocator``; later processes load them in well under a
second). Loads from the cache raise no compile event, so a warm machine prints nothing."""

from __future__ import annotations

import sys

from numba.core import event

MESSAGE = ("ellipgrasp: compiling the kernels for this machine, once (up to about a minute per kind of call; "
           "`ellipgrasp warmup` does all of it ahead of time, and later runs load them from the cache) ...")


class FirstCompile(event.Listener):
    """Prints :data:`MESSAGE` when the first compilation of an ellipgrasp function starts."""

    def __init__(self) -> None:
        self.said = False

    def on_start(self, ev: event.Event) -> None:
        if self.said:
            return
        dispatcher = ev.data.get("dispatcher") if isinstance(ev.data, dict) else None
        if getattr(getattr(dispatcher, "py_func", None), "__module__", "").startswith("ellipgrasp."):
            self.said = True
            print(MESSAGE, file=sys.stderr, flush=True)

    def on_end(self, ev: event.Event) -> None:
        pass


LISTENER = FirstCompile()
event.register("numba:compile", LISTENER)
