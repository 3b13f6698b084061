"""The ``vsme`` command line.

Each subcommand lives in its own module and is imported only when run, so ``vsme
design`` never loads the simulation stack (numba). Any deliberate error (bad file,
key, value, violated design assumption), and any ``OSError`` (disk full,
permissions) or ``MemoryError`` that escapes a command, exits with status 2 and one
line on stderr, with echoed values shortened. Warnings raised while a command runs
are never printed raw: after an error they are dropped (the error line says what
went wrong), after a success each distinct one is summarised on one line.
"""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from collections.abc import Callable, Sequence
from typing import NoReturn

from .._version import __version__

__all__ = ["main", "build_parser", "MAX_LINE"]

#: Longest error line (characters); longer messages are cut.
MAX_LINE = 1000
#: A quoted value: an opening quote not inside a word, a closing quote not followed by
#: one (so the quotes of two short values, ``'a': ... ('b')``, never pair up across the text
#: between them).
_QUOTED = re.compile(r"(?<![\w'])'([^']{201,})'(?![\w'])")


def _one_line(text: str) -> str:
    """``text`` as one line of at most :data:`MAX_LINE` characters, quoted values of more
    than 200 characters (argparse echoes them whole) cut in the middle."""
    text = _QUOTED.sub(lambda m: f"'{m.group(1)[:97]}...{m.group(1)[-97:]}' ({len(m.group(1))} characters)", text)
    one = " ".join(text.split())
    return one if len(one) <= MAX_LINE else one[: MAX_LINE - 3] + "..."


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose usage errors are one line on stderr, exit status 2."""

    def error(self, message: str) -> NoReturn:  # noqa: D102
        sys.stderr.write(f"vsme: error: {_one_line(message)}\n")
        raise SystemExit(2)


def _cmd_design(args: argparse.Namespace) -> int:
    from .design_cmd import run

    return run(args)


def _cmd_config(args: argparse.Namespace) -> int:  # noqa: ARG001  (every command takes the parsed arguments)
    from ..config.loader import preset_toml

    sys.stdout.write(preset_toml())
    return 0


COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {"design": _cmd_design, "config": _cmd_config}


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(
        prog="vsme", description="Variable structure multi-rate estimator (Ohno & Horowitz 2005) for HDD seek control."
    )
    p.add_argument("--version", action="version", version=f"vsme {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    d = sub.add_parser("design", help="compute the paper's design (gains, hyperplane, eigenvalues)")
    d.add_argument("config", nargs="?", help="TOML configuration (default: built-in preset)")
    d.add_argument("--json", action="store_true", help="print one JSON object instead of a table")
    d.add_argument("--plot", metavar="FILE.png", default=None,
                   help="draw the Bode plot of the drive loop and its sensitivity")
    sub.add_parser("config", help="print the built-in preset as TOML")
    for register in _registrations():
        register(sub)
    return p


def _registrations() -> list[Callable[[argparse._SubParsersAction], None]]:
    """Subcommands of the simulation side register their arguments here (lazily)."""
    from . import sim_cmds

    return [sim_cmds.register]


def _fail(command: str, message: str) -> int:
    sys.stderr.write(f"vsme {command}: error: {_one_line(message)}\n")
    return 2


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``vsme`` console script; returns the exit status.

    0: done; 2: bad input or a failure reported in one line on stderr; 130:
    interrupted. Usage errors exit through ``SystemExit(2)`` with one line.
    """
    from .._errors import VsmeError

    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help(sys.stderr)
        return 2
    handler = getattr(args, "handler", None) or COMMANDS[args.command]
    with warnings.catch_warnings(record=True) as caught:
        # a library's deprecation notices are for its callers' developers (the test
        # suite shows them), not for the user of a command
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", PendingDeprecationWarning)
        try:
            rc = int(handler(args) or 0)
        except VsmeError as exc:
            return _fail(args.command, str(exc))
        except BrokenPipeError:
            return 0
        except OSError as exc:
            where = f"{exc.filename!r}: " if exc.filename else ""
            return _fail(args.command, f"{where}{exc.strerror or exc}")
        except MemoryError:
            return _fail(args.command, "out of memory; ask for less (fewer seeks, shorter records, smaller chunks)")
        except KeyboardInterrupt:
            sys.stderr.write("vsme: interrupted\n")
            return 130
    seen: list[str] = []
    for w in caught:
        line = f"{w.category.__name__}: {w.message}"
        if line not in seen:
            seen.append(line)
    for line in seen[:3]:
        sys.stderr.write(f"vsme {args.command}: warning: {_one_line(line)}\n")
    if len(seen) > 3:
        sys.stderr.write(f"vsme {args.command}: warning: ({len(seen) - 3} more)\n")
    return rc


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
