"""Entry point: ``main(argv=None) -> int`` builds the parser from the subcommand modules.

Exit status (README "Exit status"): 0 success; 2 a usage error (the command line cannot be
understood: an unknown flag, a malformed value, flags that exclude each other; argparse's
errors and :class:`~meshlight.errors.UsageError`); 1 a runtime error (every other
:class:`~meshlight.errors.MeshlightError`: an input file that is missing or invalid, an
output that cannot be written, a size past its limit or the memory); 130 interrupted
(Ctrl-C or SIGTERM). Errors are one line on stderr, ``error: ...``, and warnings
``warning: ...`` (``meshlight_cli._messages``); a traceback means a bug in meshlight.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import signal
import sys
import threading
import warnings

import meshlight_cli
from meshlight import __version__
from meshlight.errors import MeshlightError, UsageError
from meshlight_cli._messages import print_error, show_warning

# The order subcommands are listed in --help; modules not named here follow alphabetically.
_ORDER = ["demo", "subdivide", "normals", "info", "shade", "study", "simplify", "refine", "sample"]

EXIT_OK, EXIT_RUNTIME, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130


class Parser(argparse.ArgumentParser):
    """argparse with its errors as one ``error: ...`` line (exit 2) instead of the usage
    block, pointing at ``--help``."""

    def error(self, message: str):
        print_error(f"{self.prog}: {message} (see {self.prog} --help)")
        raise SystemExit(EXIT_USAGE)


def _subcommand_modules():
    names = [
        m.name
        for m in pkgutil.iter_modules(meshlight_cli.__path__)
        if not m.name.startswith("_") and m.name != "main"
    ]
    names.sort(key=lambda n: (_ORDER.index(n) if n in _ORDER else len(_ORDER), n))
    return [importlib.import_module(f"meshlight_cli.{n}") for n in names]


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="meshlight",
        description="Tessellation and shading studies: spheres, normals, OpenGL-style "
        "rendering and error metrics against an exact reference.",
        epilog="Exit status: 0 done, 1 runtime error, 2 usage error, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"meshlight {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _subcommand_modules():
        p = sub.add_parser(module.COMMAND, help=module.HELP, description=module.HELP)
        module.add_arguments(p)
        p.set_defaults(_run=module.run)
    return parser


class _InterruptWatch:
    """While a command runs, Ctrl-C (and SIGTERM, which would otherwise kill the process at
    once: exit 143, a temporary file of an atomic write left behind) raises
    KeyboardInterrupt as Python's own handler does, and is also remembered: an interrupt
    that arrives inside a finaliser or a callback is printed by Python as "Exception ignored
    ..." and lost, and the command would go on and exit 0. With the flag, it still ends the
    command with status 130."""

    _DEFAULTS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}

    def __init__(self):
        self.seen = False
        self._previous = {}

    def _handler(self, signum, frame):
        self.seen = True
        raise KeyboardInterrupt

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for signum, default in self._DEFAULTS.items():
                if signal.getsignal(signum) is default:
                    self._previous[signum] = signal.signal(signum, self._handler)
        return self

    def __exit__(self, *exc):
        for signum, previous in self._previous.items():
            signal.signal(signum, previous)
        return False


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    with warnings.catch_warnings(), _InterruptWatch() as interrupts:
        warnings.showwarning = show_warning
        code = _run(args)
    if interrupts.seen and code == EXIT_OK:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return code


def _run(args) -> int:
    from meshlight.files import os_error

    try:
        return int(args._run(args) or 0)
    except UsageError as exc:
        print_error(exc)
        return EXIT_USAGE
    except MeshlightError as exc:
        print_error(exc)
        return EXIT_RUNTIME
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader of stdout went away (`meshlight info X | head`): not an error. Point
        # stdout at /dev/null so the interpreter's final flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except OSError as exc:  # the system refused something no meshlight check foresaw
        print_error(os_error(getattr(exc, "filename", None) or "meshlight", exc, "cannot use"))
        return EXIT_RUNTIME
    except MemoryError:
        print_error(
            f"meshlight {args.command}: ran out of memory; ask for a smaller size (fewer "
            "faces, pixels or samples)"
        )
        return EXIT_RUNTIME


if __name__ == "__main__":
    raise SystemExit(main())
