"""Ctrl-C and SIGTERM during a run: a flag, set by the handler and checked by the master.

An exception raised by a signal handler while C code calls back into Python (CVODE's
right-hand side, an FMU's logger) is printed and dropped by ctypes, and the run would go on
with different numbers. So within `handling()` the handlers only set a flag; both engines
call `check()` after every solver or kernel call and every fmi2DoStep, which raises
`Interrupted` from plain Python, where it unwinds normally.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager

_state = {"signal": None}


class Interrupted(BaseException):
    """The run was stopped by SIGINT/SIGTERM (a BaseException: `except Exception` in callers
    must not swallow it). `signum` says which; exit code 128 + 2 for Ctrl-C."""

    def __init__(self, signum: int):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def requested() -> int | None:
    """The signal number received since `handling()` began, or None."""
    return _state["signal"]


def check() -> None:
    """Raise Interrupted if a signal arrived (call after every solver / kernel call)."""
    if _state["signal"] is not None:
        raise Interrupted(_state["signal"])


def _handler(signum, frame):
    if _state["signal"] is None:
        _state["signal"] = signum


@contextmanager
def handling():
    """Within the block SIGINT and SIGTERM set the flag instead of raising (main thread only;
    elsewhere, e.g. a worker thread, the block changes nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {s: signal.signal(s, _handler) for s in (signal.SIGINT, signal.SIGTERM)}
    _state["signal"] = None
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


@contextmanager
def deferred():
    """Signals held back during a short critical section (renaming results into place)."""
    sigs = {signal.SIGINT, signal.SIGTERM}
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    signal.pthread_sigmask(signal.SIG_BLOCK, sigs)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, sigs)
