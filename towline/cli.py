"""The `towline` command: subcommands are contributed by the packages' cli modules.

Each package's cli module exposes ``register(subparsers)``, which adds its parsers and sets
``func`` on each (a callable taking the parsed args and returning an exit code).  Those modules
import nothing heavy at module level (numba kernels, rerun) so that ``towline steady`` starts fast.
A command module that cannot be imported is a broken install: the command says which one and
exits 1 (it never runs on with a command missing).
"""

from __future__ import annotations

import argparse
import gc
import importlib
import sys

from . import __version__
from .errors import EXIT_SIGINT, EXIT_SIGTERM, TowlineError
from .signals import Terminated, terminate_as_interrupt

# the command modules, in the order of the help text
COMMAND_MODULES = (
    "towline.steady.cli",
    "towline.lumped.cli",
    "towline.logs.cli",
    "towline.history_cli",
    "towline.validation.cli",
    "towline.study_cli",
)


class BrokenInstall(Exception):
    """A command module failed to import: the install is incomplete or shadowed."""


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors (no usage dump), as every other bad input gets."""

    def error(self, message: str):
        hint = ""
        if "expected one argument" in message:
            hint = " (a negative value is written with '=': --speed=-3kn)"
        self.exit(2, f"{self.prog}: error: {message}{hint}; see {self.prog} --help\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="towline",
        description="Cable and towed body behind a turning vehicle: steady solutions "
                    "(Choo & Casarella 1971) and lumped-mass transients.")
    p.add_argument("--version", action="version", version=f"towline {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    for modname in COMMAND_MODULES:
        try:
            mod = importlib.import_module(modname)
        except Exception as e:  # noqa: BLE001  (any failure here is a broken install)
            raise BrokenInstall(f"{modname} cannot be imported ({type(e).__name__}: {e}); "
                                "reinstall towline (pip install .)") from e
        mod.register(sub)
    return p


#: Python's cyclic garbage collector during a command: its first threshold (Python's default:
#: 700 allocations).  A command's imports (numba, llvmlite, numpy, the kernels' modules) build
#: a heap of ~0.5 million objects, and at the default the collector ran ~150 times in a warm
#: `towline steady`, one of them a full pass over that heap, and once more at exit: ~0.1 CPU s
#: in all (benchmarks/bench_warm_phases.py "garbage collection").  Objects are freed by
#: reference counting; the few cycles a command makes are still collected, in fewer passes.
GC_THRESHOLD0 = 10_000


def main(argv: list[str] | None = None, *, exiting: bool = False) -> int:
    """Run one command; its exit code.  The collector runs less often meanwhile
    (GC_THRESHOLD0), not at all while the parser is built (which imports the commands), and
    the imports' heap is then frozen out of its passes; both are undone at the end, as main
    may run in-process -- unless ``exiting`` (the program itself, :func:`run`): at exit
    Python's collector makes one last full pass over every object not frozen, ~0.03 CPU s
    over the heap of numba's imports, for a process about to free it all anyway."""
    old = gc.get_threshold()
    gc.set_threshold(GC_THRESHOLD0, *old[1:])
    try:
        return _main(argv)
    finally:
        gc.set_threshold(*old)
        if not exiting:
            gc.unfreeze()


def run() -> None:
    """The ``towline`` program (its console script, and ``python -m towline``)."""
    sys.exit(main(exiting=True))


def _main(argv: list[str] | None) -> int:
    # building the parser imports the commands (and numpy, numba, llvmlite): objects that
    # live to the end, which the collector's passes would only walk (~0.05 CPU s of a warm
    # run); no passes meanwhile, and that heap frozen out of the later ones
    enabled = gc.isenabled()
    gc.disable()
    try:
        parser = build_parser()
    except BrokenInstall as e:
        print(f"towline: error: {e}", file=sys.stderr)
        return 1
    finally:
        gc.freeze()
        if enabled:
            gc.enable()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    from . import jit

    jit.report_compiles(sys.stderr)  # a first run says that it compiles, and what
    try:
        with terminate_as_interrupt():  # SIGTERM stops a command like Ctrl-C (exit 143)
            return int(args.func(args) or 0)
    except TowlineError as e:
        print(f"towline {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except Terminated:
        print(f"towline {args.command}: terminated (SIGTERM)", file=sys.stderr)
        return EXIT_SIGTERM
    except KeyboardInterrupt:
        print(f"towline {args.command}: interrupted", file=sys.stderr)
        return EXIT_SIGINT
    finally:
        jit.end_report(stop=True)


if __name__ == "__main__":  # pragma: no cover
    run()
