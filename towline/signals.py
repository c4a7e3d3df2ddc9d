"""Ctrl-C (SIGINT) held back across a section that must not be cut in half: used by the
simulator when it hands a block of samples to its sinks (every sink gets it and the run counts
it, or none does) and by the sinks while a file is between two consistent states."""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Iterator


@contextlib.contextmanager
def defer_sigint() -> Iterator[None]:
    """Hold back Ctrl-C (SIGINT) while something must not be cut in half (a file between two
    consistent states, a block handed to every sink).  A SIGINT that arrives meanwhile is
    raised as KeyboardInterrupt when the section ends; nested sections raise it at the end of
    the outermost.  Outside the main thread (where Python cannot install handlers) this
    does nothing: there, KeyboardInterrupt is never delivered anyway."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    try:
        previous = signal.getsignal(signal.SIGINT)
    except (ValueError, TypeError):  # pragma: no cover - exotic embedding
        yield
        return
    if previous is None or previous in (signal.SIG_IGN,):
        yield
        return
    got: list[tuple] = []
    signal.signal(signal.SIGINT, lambda *a: got.append(a))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if got:
            if callable(previous):
                previous(*got[0])
            elif previous == signal.SIG_DFL:
                raise KeyboardInterrupt
