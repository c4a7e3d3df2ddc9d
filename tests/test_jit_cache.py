"""numba's on-disk cache works from a read-only or fresh checkout."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

import towline.jit as J


def test_falls_back_to_a_writable_dir_when_the_checkout_is_read_only(monkeypatch, tmp_path):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    real = J._writable
    monkeypatch.setattr(J, "_writable", lambda p: False if "__pycache__" in str(p) else real(p))
    chosen = J._choose_cache_dir()
    assert chosen == str(tmp_path / "xdg" / "towline" / f"numba-{J.source_stamp()}")
    assert Path(chosen).is_dir()


def test_the_cache_folder_follows_every_source_so_no_stale_callee_runs(monkeypatch, tmp_path):
    """numba checks a cached kernel against its own file only: a caller cached before its
    callee in another file changed would run the old callee.  The cache folder is named after
    a hash of all sources, so one changed file gives a fresh folder, and the old one goes."""
    src = tmp_path / "src" / "lumped"
    src.mkdir(parents=True)
    (src / "__init__.py").write_text("")
    (src / "path.py").write_text("def vehicle_state(): return 1\n")
    monkeypatch.setattr(J, "_source_dirs", lambda: [src])
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    real = J._writable
    monkeypatch.setattr(J, "_writable", lambda p: False if "__pycache__" in str(p) else real(p))
    first = J._choose_cache_dir()
    assert J._choose_cache_dir() == first  # same sources: same folder, kept
    (src / "path.py").write_text("def vehicle_state(): return 2\n")
    second = J._choose_cache_dir()
    assert second != first and Path(second).is_dir()
    assert not Path(first).exists(), "the stale cache was left behind"


def test_the_stamp_covers_the_kernels_of_every_package():
    names = {d.name for d in J._source_dirs()}
    assert {"towline", "study", "steady", "lumped", "logs"} <= names


def test_user_setting_is_respected(monkeypatch, tmp_path):
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert J._choose_cache_dir() is None


def test_kernels_are_cached_in_the_chosen_dir(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"), HOME=str(tmp_path / "home"))
    code = "from towline.steady import forces as F; print(F.cd_paper(100.0))"
    for _ in range(2):  # the second process loads from the cache
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
        assert out.stdout.strip() == "1.5"
    assert list((tmp_path / "cache").rglob("*.nbi")), "no numba index file written"
    assert not (tmp_path / "home").exists(), "wrote into HOME"


def test_numba_blas_probe_skipped_and_blas_still_works(tmp_path):
    """towline.jit refuses only numba's start-up probe of scipy.linalg (a quarter to half a
    second of every run): a kernel runs without importing scipy.linalg, and a jitted np.dot
    (which needs BLAS) still compiles and runs, importing it then."""
    code = ("import sys\n"
            "import numpy as np\n"
            "from towline.steady import forces as F\n"
            "print(F.cd_paper(100.0), 'scipy.linalg' in sys.modules)\n"
            "import numba\n"
            "dot = numba.njit(lambda a, b: np.dot(a, b))\n"
            "print(dot(np.ones(3), np.ones(3)), 'scipy.linalg' in sys.modules)\n")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert out.stdout.split() == ["1.5", "False", "3.0", "True"]


def test_the_chosen_dir_holds_even_when_numba_was_imported_first(tmp_path):
    """numba reads NUMBA_CACHE_DIR when it is first imported; a module that imports numba
    before towline.jit (lumped/kernel.py does, for numba.types) must not send the cache back
    beside the sources, where numba checks a kernel against its own file only (a wheel
    upgraded in place then ran kernels compiled against the old callees)."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
    code = ("import numba\n"
            "import towline.jit as J\n"
            "from towline.lumped import kernel as K\n"
            "import os\n"
            "print(numba.config.CACHE_DIR == os.environ['NUMBA_CACHE_DIR'] != '')\n"
            "print(K._run_block_soa._cache._cache_path.startswith(numba.config.CACHE_DIR))\n")
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=True, cwd=tmp_path)
    assert out.stdout.split() == ["True", "True"], out.stdout + out.stderr


KERNELS = """
import numpy as np
from towline.jit import njit


@njit
def ramp(n):
    a = np.zeros(n)  # environments of numba.np.arrayobj in the cached kernel
    for i in range(n):
        a[i] = 0.5 * i
    return a
"""

LATER = """
import numpy as np
from towline.jit import njit
from kernels import ramp


@njit
def later(n):
    d = {1: ramp(n).sum()}  # a typed dict: what the compiler's set-up registers
    return d[1] + np.ones(4).sum() + np.empty(n).shape[0]
"""


_FAST = pytest.mark.skipif(not J.FAST_LOAD, reason="towline/jit.py's fast cache load is "
                           "off with this numba (FAST_LOAD_NUMBA)")


@_FAST
def test_a_cache_load_skips_the_compilers_set_up_and_compiling_after_it_works(tmp_path):
    """A kernel loaded from the cache (towline/jit.py _LoadCache) imports neither numba's
    implementation registries (numba.typed's dictionary, for one: only compiling needs them)
    nor numba.np.arrayobj (whose environments a kernel using np.zeros has) nor numpy.ma
    (numba's typing of an array argument does), compiles no runtime library (its functions
    are in the kernel's code), runs no extension entry points and leaves the kernel's LLVM
    bitcode unparsed (only linking it into a caller needs it).  A kernel compiled afterwards
    in the same process, calling the loaded one and using what those registries implement
    (a typed dict, np.ones, np.empty), compiles, runs and is cached, and a third process
    loads both."""
    (tmp_path / "kernels.py").write_text(KERNELS)
    (tmp_path / "later_mod.py").write_text(LATER)
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))

    def run(code):
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True, cwd=tmp_path).stdout.split()

    probe = ("from numba.core.runtime import nrt\n"
             "from numba.core import entrypoints\n"
             "print(*(m in sys.modules for m in ('numba.typed.dictimpl', 'numba.np.arrayobj',"
             " 'numpy.ma')), nrt.rtsys._init, entrypoints._already_initialized)\n")
    flags = ("set-up", "arrayobj", "numpy.ma", "NRT library", "extensions")

    def state(out):  # the probe's flags, by name
        return dict(zip(flags, (v == "True" for v in out[-len(flags):])))

    compiled = {"set-up": True, "arrayobj": True, "NRT library": True, "extensions": True}
    loaded = dict.fromkeys(flags, False)
    out = run("import sys\nfrom kernels import ramp\nprint(ramp(4).sum())\n" + probe)
    assert out[0] == "3.0" and compiled.items() <= state(out).items()  # compiled here
    lazy = "print(next(iter(ramp.overloads.values())).library._shared_module is None)\n"
    out = run("import sys\nfrom kernels import ramp\nprint(ramp(4).sum())\n" + probe + lazy)
    # loaded: none of them, and the kernel's bitcode not parsed
    assert out[0] == "3.0" and state(out[:-1]) == loaded and out[-1] == "True"
    out = run("import sys\nfrom kernels import ramp\nprint(ramp(4).sum())\n"
              "from later_mod import later\nprint(later(4), ramp(5).sum())\n" + probe)
    assert out[:3] == ["3.0", "11.0", "5.0"] and compiled.items() <= state(out).items()
    out = run("import sys\nfrom later_mod import later\nprint(later(4))\n" + probe)
    assert out[0] == "11.0" and state(out) == loaded  # both loaded


def test_numbas_own_loading_reads_the_same_cache(tmp_path):
    """With numba's own loader (TOWLINE_FAST_LOAD=0, what any numba but the versions of
    FAST_LOAD_NUMBA gets) kernels cached by the fast path load and give the same numbers, and
    kernels it caches load the fast way: the two share one cache format."""
    (tmp_path / "kernels.py").write_text(KERNELS)
    (tmp_path / "later_mod.py").write_text(LATER)
    base = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cache"))

    def run(code, fast):
        env = dict(base, TOWLINE_FAST_LOAD="1" if fast else "0")
        return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                              text=True, check=True, cwd=tmp_path).stdout.split()

    flag = "import towline.jit as j\nprint(j.FAST_LOAD)\n"
    assert run(flag, False) == ["False"]
    assert run("from kernels import ramp\nprint(ramp(4).sum())\n", True) == ["3.0"]
    code = ("from kernels import ramp\nfrom later_mod import later\n"
            "print(ramp(4).sum(), later(4))\n")
    assert run(code, False) == ["3.0", "11.0"]  # ramp loaded by numba, later compiled
    assert run(code, True) == ["3.0", "11.0"]   # both loaded the fast way
    assert run(code, False) == ["3.0", "11.0"]  # both loaded by numba


IR = r"""
import re, sys
from numba.core.types import functions
import towline.jit as j
from towline import precompile
from towline.lumped import kernel
from towline.logs import _encode
print("memo" if functions.BaseFunction.get_call_type.__qualname__.startswith("_CallTypes")
      else "numba")
kernels = [(getattr(m, n), sig) for m, n, sig in
           [(kernel, *x[1:]) for x in precompile._groups()["stability"][:1]]
           + [(_encode, *x[1:]) for x in precompile._groups()["logs"][1:2]]]
with open(sys.argv[1], "w") as f:
    for d, sig in kernels:
        d.compile(sig)
        for ir in d.inspect_llvm().values():
            # names carry a counter of the functions compiled so far in the process
            f.write(re.sub(r"B[0-9]+v[0-9]+B", "BvB", ir))
"""


@_FAST
def test_typing_with_the_remembered_call_types_compiles_the_same_code(tmp_path):
    """towline/jit.py remembers numba's typing of each kind of call (_CallTypes): the
    right-hand side (an error_model="numpy" kernel, scalar arithmetic, inlined helpers, the
    current profile's table) and the MCAP scene encoder (integer @overloads: int(), min,
    max, compiled per caller's flags) compiled that way give the LLVM IR numba's own typing
    gives (TOWLINE_FAST_LOAD=0), character for character but the counter in the names."""
    out = {}
    for fast in ("0", "1"):
        env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / f"cache{fast}"),
                   TOWLINE_FAST_LOAD=fast, TOWLINE_PRECOMPILE="0")
        ir = tmp_path / f"ir{fast}.ll"
        p = subprocess.run([sys.executable, "-c", IR, str(ir)], env=env, capture_output=True,
                           text=True, timeout=600)
        assert p.returncode == 0, p.stderr[-2000:]
        out[fast] = (p.stdout.split(), ir.read_text())
    assert out["0"][0] == ["numba"] and out["1"][0] == ["memo"]
    assert len(out["1"][1]) > 100_000 and "define" in out["1"][1]
    assert out["1"][1] == out["0"][1]


@_FAST
def test_first_call_typing_of_arrays_is_numbas():
    """towline/jit.py types an exact ndarray argument itself (numba's own rule, without the
    masked-array check that imports numpy.ma): the same numba type as numba's typeof for
    every layout, dtype and flag, and anything else is numba's."""
    import numpy as np
    from numba.core.registry import CPUDispatcher

    from towline.steady import forces as F

    def numbas(v):
        return CPUDispatcher.typeof_pyval(F.cd_paper, v)

    a = np.arange(24.0).reshape(4, 6)
    ro = a.copy()
    ro.flags.writeable = False
    rec = np.zeros(3, dtype=[("x", "f8"), ("n", "i4")])
    for v in (a, a.T, a[:, ::2], a[1], a[:, 1], ro, np.zeros(()), np.zeros((2, 0)),
              np.zeros(5, np.uint8), np.zeros((2, 2), np.float32), np.zeros(3, bool),
              np.zeros(3, np.complex128), np.zeros(3, "M8[s]"), rec,
              np.zeros(2, dtype=">f8")):
        assert F.cd_paper.typeof_pyval(v) == numbas(v), v.dtype
    for v in (1.5, 3, None, np.float64(2.0), (1.0, 2.0)):
        assert F.cd_paper.typeof_pyval(v) == numbas(v)
