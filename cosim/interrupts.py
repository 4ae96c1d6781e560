"""Ctrl-C and SIGTERM that stop a run where it is and still let it write its results.

- SIGTERM raises `Interrupted` (a KeyboardInterrupt) like SIGINT does, once `signals_stop_the_run` is in force
  (the CLI's commands), so a `kill` ends a run as Ctrl-C does: rows kept, side file saying so.
- A KeyboardInterrupt that lands inside a ctypes callback (CVode's right-hand side, an FMU's logger) would be
  printed and swallowed by ctypes ("Exception ignored on calling ctypes callback function"). Callbacks
  wrapped by `guarded` keep it instead; it is raised again as soon as Python runs outside any callback
  (a 1 ms timer, SIGALRM), and CVode's callbacks stop CVode at once so the solver returns. Python handles a
  signal at the next bytecode, which may be a callback's first, before its `try`: the handlers look at the
  frames they interrupted, not at a counter the callback has not yet raised.
- `shielded()` holds further signals while results are written: a second Ctrl-C during the writing is noted,
  not raised, so it cannot cut the file it is writing.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType


class Interrupted(KeyboardInterrupt):
    """The run was stopped by a signal (SIGINT, SIGTERM); `signal_name` says which."""

    def __init__(self, signal_name: str = "SIGINT"):
        self.signal_name = signal_name
        self.written = ""  # what the run had written when it stopped, for the message
        super().__init__(signal_name)


_pending: BaseException | None = None


def _main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


def _in_callback(frame: FrameType | None) -> bool:
    """Whether `frame`, the one a signal handler interrupted, is a guarded callback's or runs inside one."""
    while frame is not None:
        if frame.f_code.co_qualname == "guarded.<locals>.callback" and frame.f_code.co_filename == __file__:
            return True
        frame = frame.f_back
    return False


def _keep(error: BaseException) -> None:
    """Hold `error` until Python runs outside every callback (checked every millisecond)."""
    global _pending
    if _pending is None:
        _pending = error
        if _main_thread():
            signal.signal(signal.SIGALRM, _raise_later)
            signal.setitimer(signal.ITIMER_REAL, 0.001)


def _raise_later(signum, frame) -> None:
    """SIGALRM: raise the interrupt a callback kept, once no callback runs."""
    global _pending
    if _in_callback(frame):
        signal.setitimer(signal.ITIMER_REAL, 0.001)
        return
    error, _pending = _pending, None
    if error is not None:
        raise error


def take_pending() -> BaseException | None:
    """The interrupt a callback caught (cleared, its timer stopped), or None."""
    global _pending
    error, _pending = _pending, None
    if error is not None and _main_thread():
        signal.setitimer(signal.ITIMER_REAL, 0)
    return error


def guarded(function: Callable, on_error: Callable[[BaseException], object]) -> Callable:
    """A ctypes callback that never lets an exception reach ctypes: `on_error(error, *args)` gives its return
    value; an interrupt is kept (raised again outside the callback), and while one is kept every guarded
    callback returns at once through `on_error`."""

    def callback(*args):
        try:
            if _pending is not None:
                return on_error(_pending, *args)
            return function(*args)
        except BaseException as error:  # noqa: BLE001 - the point: nothing escapes into ctypes
            if isinstance(error, KeyboardInterrupt):  # Python's own SIGINT handler, outside signals_stop_the_run
                _keep(error)
            return on_error(error, *args)

    return callback


def _stop(signum, frame) -> None:
    error = Interrupted(signal.Signals(signum).name)
    if _in_callback(frame):
        _keep(error)  # the callback sees it pending and returns at once
        return
    raise error


@contextmanager
def signals_stop_the_run() -> Iterator[None]:
    """SIGINT and SIGTERM raise Interrupted (in the main thread; elsewhere nothing changes)."""
    if not _main_thread():
        yield
        return
    saved = {s: signal.signal(s, _stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)


@contextmanager
def shielded() -> Iterator[list[str]]:
    """SIGINT and SIGTERM are noted in the yielded list instead of raised while the block runs."""
    if not _main_thread():
        yield []
        return
    noted: list[str] = []
    saved = {s: signal.signal(s, lambda number, frame: noted.append(signal.Signals(number).name))
             for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield noted
    finally:
        for number, handler in saved.items():
            signal.signal(number, handler)
