"""Stop requests: SIGINT (Ctrl-C) and SIGTERM (timeout, a batch scheduler, docker stop) end a long run at its next
revolution, cleanly: its recorders are closed and its samples kept. A signal handler that only sets a flag, instead
of Python's KeyboardInterrupt raised wherever the interpreter is (inside compiled code it surfaces as a
SystemError and the run is lost)."""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

__all__ = ["StopRequest", "stop_on_signals"]


class StopRequest:
    """``signal``: the name of the first signal that asked the run to stop ("SIGINT", "SIGTERM"), or None."""

    def __init__(self):
        self.signal: str | None = None

    def __bool__(self) -> bool:
        return self.signal is not None


_active: StopRequest | None = None  # the request of the outermost block, shared by the blocks within it


@contextmanager
def stop_on_signals():
    """Within the block, SIGINT and SIGTERM set the yielded StopRequest instead of ending the process (a second
    Ctrl-C raises KeyboardInterrupt: the user insists). Only in the main thread, and only where Python's default
    handlers are installed (a host's own handlers stay). Nested blocks share the outermost block's request."""
    global _active
    if _active is not None:
        yield _active
        return
    req = StopRequest()
    old = {}
    if threading.current_thread() is threading.main_thread():
        def handler(signum, frame):
            if req.signal is not None and signum == signal.SIGINT:
                raise KeyboardInterrupt
            req.signal = req.signal or signal.Signals(signum).name

        for s in (signal.SIGINT, signal.SIGTERM):
            if signal.getsignal(s) in (signal.default_int_handler, signal.SIG_DFL):
                old[s] = signal.signal(s, handler)
    _active = req
    try:
        yield req
    finally:
        _active = None
        for s, h in old.items():
            signal.signal(s, h)
