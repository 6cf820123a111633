"""The ``seqmotion`` command line.

Each sub-command lives in its own module that exposes ``register(subparsers)``; the module
adds its parser and sets ``func`` to the function that runs it. Options shared by several
commands are defined once in :mod:`seqmotion.cli.options`.

Errors the user can fix (:class:`~seqmotion.errors.SeqmotionError`) are printed as one line
on stderr with exit code 2; nothing else is caught, so real bugs keep their traceback.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from typing import NoReturn

from seqmotion import __version__
from seqmotion.errors import SeqmotionError

log = logging.getLogger("seqmotion")

# Sub-command modules, in the order ``--help`` lists them.
_COMMAND_MODULES = ("convert", "convert_checkpoint", "render", "data", "train", "generate", "actions", "evaluate",
                    "quality",
                    "experiments", "demo")


class _OneLineErrors(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line (and a pointer to --help), like every
    other error of the command line; sub-command parsers inherit it."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    import importlib

    parser = _OneLineErrors(
        prog="seqmotion",
        description="Sequential texts to one continuous human motion (HumanML3D format, SMPL 22 joints, 20 fps).",
    )
    parser.add_argument("--version", action="version", version=f"seqmotion {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in _COMMAND_MODULES:
        try:
            module = importlib.import_module(f"seqmotion.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name == f"seqmotion.cli.{name}":
                continue  # command not built yet
            raise
        module.register(subparsers)
    return parser


def check_outputs(args: argparse.Namespace) -> None:
    """Every declared output path (:func:`seqmotion.cli.options.declare_outputs`) is writable."""
    from seqmotion.fileio import check_output_location

    for dest, kind in (getattr(args, "output_kinds", None) or {}).items():
        value = getattr(args, dest)
        for path in value if isinstance(value, list) else [value]:
            if path is not None:
                check_output_location(path, kind)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    try:
        check_outputs(args)
        result = args.func(args)
    except SeqmotionError as exc:
        print(f"seqmotion {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        # The file system refused something the checks above could not foresee (a disk that
        # filled up, a folder removed meanwhile): one line, like any other error of the user's.
        where = f" {exc.filename}" if exc.filename else ""
        print(f"seqmotion {args.command}: error: cannot access{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"seqmotion {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":
    sys.exit(main())
