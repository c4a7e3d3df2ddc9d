"""Small helpers shared by the sinks: Ctrl-C deferral, fsync, a periodic flusher thread."""

from __future__ import annotations

import contextlib
import os
import signal
import threading
from collections.abc import Callable, Iterator


@contextlib.contextmanager
def defer_sigint() -> Iterator[None]:
    """Hold back Ctrl-C (SIGINT) while a file is in a state that must not be interrupted
    (half a record in a buffer).  A SIGINT that arrives meanwhile is raised as KeyboardInterrupt
    when the section ends.  Outside the main thread (where Python cannot install handlers) this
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


def fsync(f) -> None:
    try:
        f.flush()
        os.fsync(f.fileno())
    except (OSError, ValueError, AttributeError):
        pass


class Flusher:
    """Calls ``fn`` every ``interval_s`` seconds of wall time on a daemon thread, so data handed
    to a sink reaches the disk within about one interval even if no further block arrives."""

    def __init__(self, interval_s: float, fn: Callable[[], None], name: str):
        self._interval = float(interval_s)
        self._fn = fn
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self._interval):
            try:
                self._fn()
            except Exception:  # a flush failure shows again, loudly, at close()
                pass

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=10.0)


class BlockBuffer:
    """Sample blocks a sink holds back so that it writes a thousand samples in one go rather
    than a few per simulator block (the per-write costs are fixed).  The sink decides when to
    write: when :meth:`add` says the buffer is full, at its wall-clock flush and at close."""

    def __init__(self, limit: int):
        self.limit = max(1, int(limit))
        self._blocks: list = []
        self.n = 0

    def add(self, block) -> bool:
        """Keep the block; True when ``limit`` samples or more are waiting."""
        self._blocks.append(block)
        self.n += len(block)
        return self.n >= self.limit

    def peek(self):
        """(every waiting sample as one block, how many blocks it joins), or (None, 0)."""
        from lumped.stream import concat_blocks

        k = len(self._blocks)
        if k == 0:
            return None, 0
        return (self._blocks[0] if k == 1 else concat_blocks(self._blocks)), k

    def drop(self, k: int) -> None:
        """Forget the first k blocks (once they are written)."""
        self.n -= sum(len(b) for b in self._blocks[:k])
        del self._blocks[:k]
