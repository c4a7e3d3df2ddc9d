"""numba's njit with an on-disk cache that works from a read-only or fresh checkout, and the
first run's compile report.

Before numba is imported we point NUMBA_CACHE_DIR, when the user has not set one, at a folder
named after a hash of the package's sources (:func:`source_stamp`: numba alone would keep a
compiled kernel whose callees in other files changed): ``towline/__pycache__/numba-<stamp>``
where that is writable, else ``$XDG_CACHE_HOME/towline/numba-<stamp>`` (default ``~/.cache``),
else a folder in the temp dir.  Caches of other stamps in the same place are removed.

Compile report.  numba announces each real compilation (not a load from the cache) with a
``numba:compile`` event; a listener here counts the seconds spent in the outermost ones
(:func:`compile_seconds`: 0 with a warm cache) and, once the command line turns it on
(:func:`report_compiles`), says on stderr that the first run compiles, which kernel, how many
so far and the time elapsed, instead of a progress bar frozen at 0.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import struct
import sys
import tempfile
import threading
import time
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


_PACKAGES = ("towline", "towline/study", "steady", "lumped", "logs")


def _source_dirs() -> list[Path]:
    """The folders of the package's own .py files: in an install they sit under ``towline/``;
    in a checkout (editable install) steady/, lumped/ and logs/ sit beside it."""
    here = Path(__file__).resolve().parent
    dirs = []
    for name in _PACKAGES:
        rel = name.removeprefix("towline").lstrip("/")
        for d in ((here / rel) if rel else here, here.parent / name):
            if (d / "__init__.py").is_file():
                dirs.append(d)
                break
    return dirs


def source_stamp() -> str:
    """A hash of every .py source of the package (name and content).  numba checks a cached
    kernel only against its own file's time stamp, not against the files of the kernels it
    calls and inlines (lumped/kernel.py inlines lumped/path.py's vehicle_state, for example),
    so after a change or an upgrade a stale compiled caller could run.  The cache therefore
    lives in a folder named after this stamp: any source change starts a fresh one."""
    h = hashlib.sha1()
    for d in _source_dirs():
        for f in sorted(d.glob("*.py")):
            h.update(f"{d.name}/{f.name}\0".encode())
            h.update(f.read_bytes())
    return h.hexdigest()[:16]


def _choose_cache_dir() -> str | None:
    """NUMBA_CACHE_DIR when the user has not set one (None: theirs is used as it is)."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return None
    stamp = f"numba-{source_stamp()}"
    candidates = [Path(__file__).resolve().parent / "__pycache__"]
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg:
        candidates.append(Path(xdg) / "towline")
    candidates.append(Path.home() / ".cache" / "towline")
    candidates.append(Path(tempfile.gettempdir()) / f"towline-numba-{os.getuid()}")
    for c in candidates:
        if _writable(c / stamp):
            for old in c.glob("numba-*"):  # caches of other sources: never valid again
                if old.name != stamp and old.is_dir():
                    shutil.rmtree(old, ignore_errors=True)
            return str(c / stamp)
    return None


_dir = _choose_cache_dir()
if _dir is not None:
    os.environ["NUMBA_CACHE_DIR"] = _dir


class _SkipNumbaBlasProbe:
    """Import hook: while numba's ``numba.np.arraymath`` initializes (on the first compile or
    cache load of any kernel) it probes for BLAS by importing ``scipy.linalg`` (0.25-0.45 s
    here); without it numba only sets ``_HAVE_BLAS = False``, which changes nothing but
    np.correlate/np.convolve in jitted code (a plain loop), which no kernel of ours uses.  The
    probe is refused; any other import of scipy.linalg (numba compiling np.dot or np.linalg,
    scipy itself) goes through untouched."""

    @staticmethod
    def find_spec(name, path=None, target=None):
        if name != "scipy.linalg":
            return None
        mod = sys.modules.get("numba.np.arraymath")
        if mod is not None and getattr(getattr(mod, "__spec__", None), "_initializing", False):
            raise ImportError("towline: numba's BLAS probe skipped (no kernel uses BLAS)")
        return None


if "numba.np.arraymath" not in sys.modules:
    sys.meta_path.insert(0, _SkipNumbaBlasProbe)

import numba  # noqa: E402  (must come after NUMBA_CACHE_DIR is set)
from numba.core import event as _event  # noqa: E402
from numba.core import sigutils  # noqa: E402
from numba.core import types as _types  # noqa: E402
import numpy as np  # noqa: E402
from numba.core import entrypoints as _entrypoints  # noqa: E402
from numba.core import environment as _environment  # noqa: E402
from numba.core import errors as _errors  # noqa: E402
from numba.np import numpy_support as _numpy_support  # noqa: E402
from numba.core.codegen import JITCodeLibrary  # noqa: E402
from numba.core.caching import FunctionCache  # noqa: E402
from numba.core.registry import CPUDispatcher  # noqa: E402
from llvmlite import binding as _llvm  # noqa: E402
from numba.core.runtime import nrt as _nrt  # noqa: E402

#: the numba versions (major.minor) whose cache-load internals the fast load below
#: (:class:`_LoadCache`, :class:`_LoadedLibrary`, :func:`_rebuild_env`, the argument typing
#: of :class:`_TypeDispatcher`) was written against and tested with; with any other numba,
#: or when one of those internals is missing, kernels load and type as numba does
#: (correct, ~0.45 s slower for a warm ``towline steady``: docs/performance.md); the
#: environment variable ``TOWLINE_FAST_LOAD=0`` asks for numba's own loading too
FAST_LOAD_NUMBA = ("0.68",)


def _fast_load_possible() -> bool:
    if os.environ.get("TOWLINE_FAST_LOAD", "1") == "0":  # numba's own loader, asked for
        return False
    if ".".join(numba.__version__.split(".")[:2]) not in FAST_LOAD_NUMBA:
        return False
    try:
        from numba.core.runtime import _nrt_python  # noqa: F401
    except ImportError:
        return False
    return (hasattr(_environment, "_rebuild_env") and hasattr(_environment, "Environment")
            and hasattr(JITCodeLibrary, "_unserialize")
            and hasattr(JITCodeLibrary, "_get_module_for_linking")
            and hasattr(FunctionCache, "_guard_against_spurious_io_errors")
            and hasattr(_nrt.rtsys, "_init")
            and hasattr(CPUDispatcher, "_compilation_chain_init_hook")
            and hasattr(CPUDispatcher, "typeof_pyval"))


#: whether this process loads cached kernels the fast way (towline/jit.py's own loader)
FAST_LOAD = _fast_load_possible()
if FAST_LOAD:
    from numba.core.runtime import _nrt_python as _nrt_c  # noqa: E402


class _CallTypes:
    """numba's typing of a call of a built-in function or operator
    (``types.BaseFunction.get_call_type``), remembered per function type, typing context,
    target, the caller's compile flags and argument types.  numba types each call anew: it tries the function's templates
    in order (an arithmetic operator's NumPy ufunc rules before the scalar ones), for every
    ``a * b`` of every kernel; a first run's kernels type ~6000 calls of ~160 distinct kinds,
    ~8 % of their compile time.  The answer is the same signature every time (a function type
    is interned by its templates: a registration that adds templates makes a new type), so
    the remembered one is returned; a typing that fails is not remembered (numba goes on to
    its next candidate, as before).  The compiled code is the same (tests/test_jit_cache.py
    compares the LLVM IR with and without: equal but for the counter numba puts in names).  Only with the numba
    versions the fast load was checked against (:data:`FAST_LOAD`); ``TOWLINE_FAST_LOAD=0``
    types every call as numba does."""

    def __init__(self, original):
        self.original = original
        self.memo: dict = {}

    def install(self):
        from numba.core import targetconfig
        from numba.core.target_extension import get_local_target
        from numba.core.types import functions as _functions

        flags = targetconfig.ConfigStack.top_or_none

        memo, original = self.memo, self.original

        def get_call_type(fnty, context, args, kws):
            try:
                # the compile flags of the caller too: an @overload's implementation is
                # compiled with them (numba keys its own cache of those on them)
                key = (id(fnty), id(context), get_local_target(context), flags(), args,
                       tuple(sorted(kws.items())) if kws else ())
                hit = memo.get(key)
            except TypeError:  # an unhashable argument type: numba's own way
                return original(fnty, context, args, kws)
            if hit is not None and hit[0] is fnty and hit[1] is context:
                return hit[2]
            sig = original(fnty, context, args, kws)
            if sig is not None:
                memo[key] = (fnty, context, sig)  # (the objects: their ids stay theirs)
            return sig

        _functions.BaseFunction.get_call_type = get_call_type


if FAST_LOAD:
    from numba.core import targetconfig as _targetconfig  # noqa: E402
    from numba.core.types import functions as _functions  # noqa: E402

    if hasattr(_targetconfig.ConfigStack, "top_or_none"):
        _CallTypes(_functions.BaseFunction.get_call_type).install()

# numba reads NUMBA_CACHE_DIR once, when numba.core.config is first imported: a module that
# imported numba before this one (lumped/kernel.py needs numba.types, for example) left it
# empty, and numba then cached beside the sources, keyed on each file's own time stamp: an
# upgraded install ran kernels compiled against the old callees.  The setting is read again
# whenever a kernel's cache is made (after this module, through njit below), so set it here.
if _dir is not None and not numba.config.CACHE_DIR:
    numba.config.CACHE_DIR = _dir
CACHE_DIR = os.environ.get("NUMBA_CACHE_DIR", "<beside the sources>")


class _TypeDispatcher(CPUDispatcher):
    """numba's dispatcher, with one specialization per argument *type* when called from
    compiled code.  numba types a constant argument as a literal (``Literal[bool](True)``,
    ``Literal[int](7)``) and compiles the callee -- with all of its own callees re-linked and
    re-optimized -- once per distinct constant: the implicit Jacobians called with the flags
    (False, True) by the steady state and (True, False) by the stepper and the linearization
    were compiled twice each, the MCAP encoder's literal-piece helper 13 times.  Here a call
    from compiled code compiles the non-literal signature (the same code, the branch on the
    value taken at run time), so every caller shares one specialization.  Calls from Python
    are typed without literals anyway."""

    def get_call_template(self, args, kws):
        args = tuple(_types.unliteral(a) for a in args)
        kws = {k: _types.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)

    def _compile_for_args(self, *args, **kws):
        # a call from Python that finds no compiled specialization: if a second process is
        # compiling this kernel into the cache (towline/precompile.py), wait for it first,
        # so that numba loads the kernel from the cache instead of compiling it again
        if PENDING:
            wait = PENDING.pop(kernel_name(self.py_func), None)
            if wait is not None:
                wait()
        return super()._compile_for_args(*args, **kws)

    def compile(self, sig):
        # while a second process compiles into the same cache (towline/precompile.py), every
        # compilation is claimed first, so that the two never compile the same kernel
        if CLAIMS is None:
            return super().compile(sig)
        args, _ = sigutils.normalize_signature(sig)
        if tuple(args) in self.overloads:
            return super().compile(sig)
        return CLAIMS.compile(self, sig, args, super().compile)

    def _compilation_chain_init_hook(self):
        """numba runs its extensions' entry points (``numba_extensions``, read from every
        installed package's metadata: ~6 ms) before typing a first call's arguments; towline's
        arguments are numpy arrays and numbers, which no extension types.  Here they run when
        a compile follows: at a cache miss (:meth:`_LoadCache._load_overload`), or now for a
        kernel without a disk cache.  (With a numba it was not checked against, numba's
        own hook: :data:`FAST_LOAD`.)"""
        if not FAST_LOAD:
            return super()._compilation_chain_init_hook()
        if not isinstance(self._cache, (_LazyCache, _LoadCache)):
            _entrypoints.init_all()

    def typeof_pyval(self, val):
        """numba's typing of an argument of a first call from Python, with an exact
        ``np.ndarray`` typed as numba's ``_typeof_ndarray`` (numba.core.typing.typeof) types
        it, without its check against ``np.ma.MaskedArray``: the first access to ``np.ma``
        imports numpy.ma (~20 ms of a warm run), and an exact ndarray is no masked array.
        (With a numba it was not checked against, numba's own: :data:`FAST_LOAD`.)"""
        if FAST_LOAD and type(val) is np.ndarray:
            try:
                dtype = _numpy_support.from_dtype(val.dtype)
            except _errors.NumbaNotImplementedError:
                return super().typeof_pyval(val)
            tp = _types.Array(dtype, val.ndim, _numpy_support.map_layout(val),
                              readonly=not val.flags.writeable)
            self._types_active_call.add(tp)
            return tp
        return super().typeof_pyval(val)


class _LoadCache(FunctionCache):
    """numba's per-kernel disk cache, loading without the compiler's set-up.

    numba's ``Cache.load_overload`` starts with ``target_context.refresh()``: at the first
    load of a process that imports some 40 of numba's implementation modules (numba.cpython.*,
    numba.np.*, numba.typed, numba.experimental, ...) and installs their typing and lowering
    registries, ~0.19 CPU s of a warm ``towline steady``, which only compiling uses; and it
    initializes numba's runtime (NRT), compiling the runtime's own LLVM functions (~25 ms).
    A load unpickles the kernel's descriptors and environments and links its object code,
    which needs the runtime's C functions as symbols (:func:`_runtime_symbols`) and nothing
    else: every compiled kernel has the runtime's LLVM functions linked into its own object
    code (numba.core.cpu ``CPUContext.post_lowering``); only a kernel with calls left
    unresolved at its compile (recursion) needs the runtime's library at load, and then gets
    numba's whole initialization (:func:`_needs_runtime_library`).  The environments of
    numba's own modules are rebuilt without importing them (:func:`_rebuild_env`), and the
    kernel's library is made without parsing its LLVM bitcode until a compile links it
    (:class:`_LoadedLibrary`).  The loaded machine code is the same bytes.  Compiling still sets everything up: numba's
    compiler calls ``refresh()`` itself before typing anything (``CompilerBase`` in
    numba.core.compiler), so a cache miss, or a kernel compiled later in the process, gets
    the full set-up then."""

    def load_overload(self, sig, target_context):
        _runtime_symbols()
        # (numba's compiler lock is held: no other load, or compile, runs meanwhile)
        codegen = target_context.codegen()
        _environment._rebuild_env = _rebuild_env
        codegen._library_class = _LoadedLibrary
        try:
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)
        finally:
            _environment._rebuild_env = _NUMBA_REBUILD_ENV
            del codegen._library_class  # numba's class attribute again

    def _load_overload(self, sig, target_context):  # numba's, with the runtime check
        if not self._enabled:
            _entrypoints.init_all()
            return None
        key = self._index_key(sig, target_context.codegen())
        data = self._cache_file.load(key)
        if data is None:  # numba compiles it next: its extensions first (_TypeDispatcher)
            _entrypoints.init_all()
            return None
        if _needs_runtime_library(data):
            _nrt.rtsys.initialize(target_context)
        return self._impl.rebuild(target_context, data)


class _LoadedLibrary(JITCodeLibrary):
    """numba's code library of a kernel loaded from the cache, its LLVM bitcode parsed when a
    compile first links it.

    A cached kernel is its object code (the machine code, linked into the process) and its
    optimized LLVM module as bitcode, which numba needs only to link the kernel into a
    caller compiled later (``_get_module_for_linking``) -- yet numba's ``_unserialize``
    parses it at every load, and walks its functions and globals for the names it defines
    (``JitEngine._load_defined_symbols``, a few llvmlite calls per symbol): 60-70 % of a
    load, ~0.14 CPU s of a warm default ``towline simulate``.  Here the names come from the
    object code's own symbol table (:func:`_elf_defined_symbols`: every global or weak symbol
    it defines -- the functions, their wrappers, the environments; what numba's walk also
    adds are the module's private constants, which nothing looks up by name), and the
    bitcode is parsed, and numba's walk made, when a compile asks for the module.  An object
    file that is not ELF (another platform) is loaded as numba loads it."""

    _shared_bitcode = None

    @classmethod
    def _unserialize(cls, codegen, state):
        name, kind, data = state
        symbols = _elf_defined_symbols(data[0]) if kind == "object" else None
        if symbols is None:
            return super()._unserialize(codegen, state)
        object_code, shared_bitcode = data
        self = codegen.create_library(name)
        self.enable_object_caching()
        self._set_compiled_object(object_code)
        self._shared_bitcode = shared_bitcode
        self._finalize_final_module()
        codegen._engine._defined_symbols |= symbols
        return self

    def _get_module_for_linking(self):
        if self._shared_module is None and self._shared_bitcode is not None:
            self._shared_module = _llvm.parse_bitcode(self._shared_bitcode)
            self._codegen._engine._load_defined_symbols(self._shared_module)
            self._shared_bitcode = None
        return super()._get_module_for_linking()


def _elf_defined_symbols(obj: bytes) -> set[str] | None:
    """The names of the global and weak symbols an ELF64 little-endian object file defines
    (its .symtab entries with a section), or None if it is not one (or not readable)."""
    try:
        if obj[:4] != b"\x7fELF" or obj[4] != 2 or obj[5] != 1:  # ELFCLASS64, ELFDATA2LSB
            return None
        shoff, = struct.unpack_from("<Q", obj, 0x28)
        shentsize, shnum = struct.unpack_from("<HH", obj, 0x3A)
        # section headers: (name, type, flags, addr, offset, size, link, info, align, entsize)
        secs = [struct.unpack_from("<IIQQQQIIQQ", obj, shoff + i * shentsize)
                for i in range(shnum)]
        names = set()
        for sec in secs:
            if sec[1] != 2:  # SHT_SYMTAB
                continue
            off, size, link, entsize = sec[4], sec[5], sec[6], sec[9]
            strtab = secs[link][4]
            for k in range(size // entsize):
                # Elf64_Sym: name, info, other, section index, value, size
                nm, info, _other, shndx, _v, _sz = struct.unpack_from(
                    "<IBBHQQ", obj, off + k * entsize)
                if shndx != 0 and (info >> 4) in (1, 2):  # defined; STB_GLOBAL or STB_WEAK
                    start = strtab + nm
                    names.add(obj[start:obj.index(b"\0", start)].decode())
        return names
    except (struct.error, ValueError, IndexError, UnicodeDecodeError):
        return None


_SYMBOLS_ADDED = []


def _runtime_symbols() -> None:
    """The runtime's C functions as symbols for the linker: the first part of numba's
    ``rtsys.initialize`` (numba.core.runtime.nrt), without compiling its LLVM functions;
    numba's own initialization, at the first compile, adds them again (the same
    addresses) and compiles those."""
    if _SYMBOLS_ADDED or _nrt.rtsys._init:
        return
    if numba.config.NRT_STATS:
        _nrt_c.memsys_enable_stats()
    for py_name, address in _nrt_c.c_helpers.items():
        _llvm.add_symbol(py_name if py_name.startswith("_") else "NRT_" + py_name, address)
    _SYMBOLS_ADDED.append(True)


def _needs_runtime_library(payload) -> bool:
    """Whether a cached kernel (numba's CompileResult payload; its library is
    ``(name, 'object', (object code, bitcode))``) needs the runtime's compiled library to
    load: when it is not object code, or has calls left unresolved at its compile, which
    numba points at the runtime's abort function (numba.core.codegen ``RuntimeLinker``)."""
    try:
        _name, kind, (obj, bitcode) = payload[0]
    except (TypeError, ValueError):
        return True
    marker = b".numba.unresolved$"
    return kind != "object" or marker in obj or marker in bitcode


_NUMBA_REBUILD_ENV = _environment._rebuild_env


def _rebuild_env(modname, consts, env_name):
    """numba.core.environment._rebuild_env (what unpickling a cached kernel's environments
    calls), except for an environment of one of numba's own implementation modules not
    imported yet.  numba makes the environment's globals the module's dict, importing the
    module: a kernel using np.zeros or np.empty has environments of numba.np.arrayobj, whose
    import (with numba.cpython.unicode and the rest it imports) is ~45 ms of a warm
    ``towline steady``.  Compiled nopython code never reads those globals (only object mode
    does, numba.core.pylowering; numba's implementations are all nopython); numba itself
    reads only ``__name__`` from them, to cache an environment again.  So such an
    environment gets ``{"__name__": modname}`` for globals, its constants as numba's."""
    if modname in sys.modules or not modname.startswith("numba."):
        return _NUMBA_REBUILD_ENV(modname, consts, env_name)
    env = _environment.lookup_environment(env_name)
    if env is not None:
        return env
    env = _environment.Environment({"__name__": modname})
    env.consts[:] = consts
    env.env_name = env_name
    _environment.Environment._memo[env_name] = env
    return env


#: kernel name (module.qualname, as :func:`kernel_name`) -> a function that waits until a
#: second process has compiled it into the cache (filled by towline/precompile.py)
PENDING: dict = {}

#: towline/precompile.py's claims (an object with ``compile(dispatcher, sig, args,
#: compile)``) while a second process compiles into the same cache; None: compile as numba does
CLAIMS = None


def kernel_name(fn) -> str:
    """``module.qualname`` of a kernel's Python function, without the leading ``towline.``."""
    return f"{fn.__module__.removeprefix('towline.')}.{fn.__qualname__}"


class _PythonCallDispatcher(_TypeDispatcher):
    """A kernel that compiled code calls (inlined or linked in, as any other) but that Python
    calls as the plain Python function it is: ``njit(python=True)``.  For a few lines of
    arithmetic on scalars called a handful of times from Python (the packing's offsets, a
    force law's coefficients), loading the compiled code from the cache costs ~2 ms a kernel
    (its own object file linked, a library and an environment built) for microseconds of
    work.  The Python function does the same IEEE operations in the same order (numba
    compiles without fastmath, so no reassociation or fused multiply-add), so it returns the
    same numbers."""

    def __call__(self, *args, **kws):
        return self.py_func(*args, **kws)


class _LazyCache:
    """A kernel's disk cache (:class:`_LoadCache`), made when the dispatcher first needs it:
    when Python calls the kernel, or a compile types a call to it.  numba makes each
    dispatcher's cache at decoration time (the source file's time stamp, the cache folder
    created and probed with a temporary file: ~0.1 ms a kernel); a warm run imports ~100
    kernels and calls ~15 from Python, the rest being in their callers' compiled code."""

    __slots__ = ("_py_func", "_real")

    def __init__(self, py_func):
        self._py_func = py_func
        self._real = None

    def _made(self) -> FunctionCache:
        if self._real is None:
            self._real = (_LoadCache if FAST_LOAD else FunctionCache)(self._py_func)
        return self._real

    def __getattr__(self, name):  # load_overload, save_overload, flush, cache_path, ...
        return getattr(self._made(), name)


def _typed(disp, python=False, cache=True):
    if type(disp) is CPUDispatcher:
        disp.__class__ = _PythonCallDispatcher if python else _TypeDispatcher
    if type(disp._cache) is FunctionCache:  # made by numba (an eagerly compiled signature)
        if FAST_LOAD:
            disp._cache.__class__ = _LoadCache
    elif cache:
        disp._cache = _LazyCache(disp.py_func)
    return disp


def njit(*args, python=False, **kwargs):
    """numba.njit with cache=True by default (fastmath off: results must be reproducible),
    the cache made on first use (:class:`_LazyCache`), and one specialization per argument
    type (:class:`_TypeDispatcher`).  ``python=True``: calls from Python run the Python
    function (:class:`_PythonCallDispatcher`), for tiny scalar kernels whose compiled code
    only their compiled callers need."""
    cache = kwargs.pop("cache", True)
    if args and callable(args[0]) and len(args) == 1 and not kwargs.get("_sig"):
        return _typed(numba.njit(cache=False)(args[0]), python, cache)
    # with a signature numba compiles at decoration time: it makes the cache itself then
    deco = numba.njit(*args, cache=cache and bool(args), **kwargs)
    if isinstance(deco, CPUDispatcher):  # njit(signature, ...)(fn) returns the decorator
        return _typed(deco, python, cache)
    return lambda fn: _typed(deco(fn), python, cache)


# ----------------------------------------------------------------------------- compile report
class _CompileWatch(_event.Listener):
    """Listener of numba's ``numba:compile`` events (outermost ones: a kernel and the callees
    it compiles count once).  seconds: total compile time in this process; kernels: how many
    outermost compilations; stream: where the first-run message goes (None: silent)."""

    def __init__(self):
        self.depth = 0
        self.seconds = 0.0
        self.kernels = 0
        self.stream = None
        self.t_first = None
        self.t_start = 0.0
        self.current = ""
        self._lock = threading.Lock()
        self._ticker: threading.Thread | None = None

    def on_start(self, event):
        self.depth += 1
        if self.depth != 1:
            return
        now = time.perf_counter()
        self.t_start = now
        disp = (event.data or {}).get("dispatcher")
        fn = getattr(disp, "py_func", None)
        name = kernel_name(fn) if fn is not None else "kernel"
        with self._lock:
            self.kernels += 1
            self.current = name
            if self.stream is None:
                return
            if self.t_first is None:
                self.t_first = now
                self._write(f"towline: compiling the numerical kernels (first run only; cached "
                            f"in {CACHE_DIR} for the next runs)\n")
            self._progress(now)
            if self._tty() and (self._ticker is None or not self._ticker.is_alive()):
                # a terminal line that keeps counting the seconds while numba works
                self._ticker = threading.Thread(target=self._tick, daemon=True)
                self._ticker.start()

    def on_end(self, event):
        self.depth -= 1
        if self.depth == 0:
            now = time.perf_counter()
            self.seconds += now - self.t_start
            with self._lock:
                if self.stream is not None and self.t_first is not None and not self._tty():
                    self._write(f"  kernel {self.kernels}: {self.current} compiled in "
                                f"{now - self.t_start:.1f} s ({now - self.t_first:.0f} s "
                                f"elapsed)\n")
                self.current = ""

    # the message
    def _write(self, text):
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken stderr: compile silently
            self.stream = None

    def _tty(self):
        try:
            return bool(self.stream is not None and self.stream.isatty())
        except (OSError, ValueError):
            return False

    def _progress(self, now):
        """On a terminal, one line that changes: which kernel, how many so far, the time
        elapsed; elsewhere a line per kernel when it is done (on_end)."""
        if self._tty():
            self._write(f"\r\033[K  kernel {self.kernels}: {self.current}  "
                        f"({now - self.t_first:.0f} s elapsed)")

    def _tick(self):
        while True:
            time.sleep(1.0)
            with self._lock:
                if self.stream is None or not self.current or self.t_first is None:
                    return
                self._progress(time.perf_counter())

    def finish(self):
        """End the message with a summary line if anything was compiled since the last one (a
        later compilation starts a new message)."""
        with self._lock:
            if self.stream is not None and self.t_first is not None:
                self._write(("\r\033[K" if self._tty() else "") +
                            f"towline: compiled {self.kernels} kernel"
                            f"{'s' if self.kernels != 1 else ''} in {self.seconds:.1f} s\n")
            self.t_first = None


_WATCH = _CompileWatch()
_event.register("numba:compile", _WATCH)


def compile_seconds() -> float:
    """Seconds this process has spent compiling kernels (loads from the cache not counted):
    0 with a warm cache.  Differences of two calls time a stretch of work."""
    return _WATCH.seconds


def waited(seconds: float, what: str, share: str = "") -> None:
    """Count seconds spent waiting for a second process compiling ``what`` as compile time,
    and say so in the first-run message (share: how many of them it compiled, "3 of 11")."""
    _WATCH.seconds += seconds
    with _WATCH._lock:
        if _WATCH.stream is not None and (seconds >= 0.05 or share):
            if _WATCH.t_first is None:
                _WATCH.t_first = time.perf_counter() - seconds
                _WATCH._write(f"towline: compiling the numerical kernels (first run only; cached "
                              f"in {CACHE_DIR} for the next runs)\n")
            _WATCH._write(("\r\033[K" if _WATCH._tty() else "") +
                          f"  {what}: {share + ' ' if share else ''}compiled by a second "
                          f"process (waited {seconds:.1f} s)"
                          + ("" if _WATCH._tty() else "\n"))


def report_compiles(stream=None) -> None:
    """Say on ``stream`` (default stderr) when a kernel is compiled (the command line turns this
    on; the library itself prints nothing)."""
    _WATCH.stream = stream if stream is not None else sys.stderr


def end_report(stop: bool = False) -> None:
    """Close the compile message with a summary line (if anything was compiled), before other
    output such as a progress bar; ``stop``: report no more."""
    _WATCH.finish()
    if stop:
        _WATCH.stream = None
