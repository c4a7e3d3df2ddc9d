"""numba's njit with an on-disk cache that works from a read-only or fresh checkout.

numba writes its cache beside the source file (``__pycache__``).  Where that folder is not
writable (a read-only checkout, a system install) numba would fail or silently stop caching, so
before numba is imported we point NUMBA_CACHE_DIR at a writable folder when the user has not set
one: ``$XDG_CACHE_HOME/towline/numba`` (default ``~/.cache``), else a folder in the temp dir.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / ".towline-write-probe"
        probe.write_text("")
        probe.unlink()
        return True
    except OSError:
        return False


def _choose_cache_dir() -> str | None:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    here = Path(__file__).resolve().parent.parent
    if _writable(here / "towline" / "__pycache__"):
        return None  # numba's default (beside the sources) works
    candidates = []
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        candidates.append(Path(xdg) / "towline" / "numba")
    candidates.append(Path.home() / ".cache" / "towline" / "numba")
    candidates.append(Path(tempfile.gettempdir()) / f"towline-numba-{os.getuid()}")
    for c in candidates:
        if _writable(c):
            return str(c)
    return None


_dir = _choose_cache_dir()
if _dir is not None:
    os.environ["NUMBA_CACHE_DIR"] = _dir

import numba  # noqa: E402  (must come after NUMBA_CACHE_DIR is set)

CACHE_DIR = os.environ.get("NUMBA_CACHE_DIR", "<beside the sources>")


def njit(*args, **kwargs):
    """numba.njit with cache=True by default (fastmath off: results must be reproducible)."""
    kwargs.setdefault("cache", True)
    if args and callable(args[0]) and len(args) == 1 and not kwargs.get("_sig"):
        return numba.njit(cache=kwargs["cache"])(args[0])
    return numba.njit(*args, **kwargs)
