"""Ctrl-C, SIGTERM and SIGHUP that leave recordings valid.

Python's default SIGTERM ends the process at once (no `finally`, no footer: a truncated .rrd
and an MCAP without its summary), and so does SIGHUP (the terminal was closed). `install()`
turns the three into SystemExit(128 + signal) raised in the main thread, so the CLI's `finally`
closes every sink. A signal that lands
inside a write is held until the write is done (a half-added message would corrupt the chunk),
and once closing has begun further signals (an impatient second Ctrl-C) are only noted. Sinks
still open at interpreter exit are closed by an atexit hook (a signal during start-up).
"""
from __future__ import annotations

import atexit
import signal
import threading
from contextlib import contextmanager


class _State:
    def __init__(self):
        self.depth = 0          # nesting of critical sections in the main thread
        self.pending = None     # a signal held back while in a critical section
        self.closing = False    # closing has begun: signals no longer interrupt
        self.raised = False
        self.installed = False
        self.sinks = []


_state = _State()


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _handler(signum, _frame):
    if _state.closing or _state.raised:
        _state.pending = _state.pending or signum
        return
    if _state.depth > 0:
        _state.pending = signum
        return
    _state.raised = True
    raise SystemExit(128 + signum)


@contextmanager
def critical():
    """A region a signal must not interrupt (writing one message)."""
    if not _in_main_thread():
        yield
        return
    _state.depth += 1
    try:
        yield
    finally:
        _state.depth -= 1
    if (_state.depth == 0 and _state.pending is not None and not _state.closing
            and not _state.raised):
        _state.raised = True
        raise SystemExit(128 + _state.pending)


def begin_closing():
    """From here on a signal only gets noted: closing files must run to the end."""
    _state.closing = True


def _close_all():
    begin_closing()
    for group in _state.sinks:
        for sink in group:
            try:
                sink.close()
            except Exception:  # at exit nothing is left to report to; the others still close
                pass


def install(sinks: list):
    """Route SIGINT/SIGTERM through the handler above and close the sinks of the list `sinks`
    at exit, including those appended to it later (CLI only: signal handlers can only be set
    from the main thread)."""
    _state.sinks.append(sinks)
    if _state.installed or not _in_main_thread():
        return
    _state.installed = True
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, _handler)
    atexit.register(_close_all)
