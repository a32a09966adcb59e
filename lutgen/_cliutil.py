"""Pieces shared by the ``lutgen`` and ``lutserve`` commands."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

__all__ = ["positive_int", "run"]


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def run(parser: argparse.ArgumentParser, argv: Sequence[str] | None,
        failures: tuple[type[BaseException], ...] = (RuntimeError,)) -> int:
    """Parse, dispatch to the sub-command, and turn errors into a message (no
    traceback for a user's mistake): ``failures`` (a store or table that cannot
    be used, a cluster out of reach, ...) exit 1, other ``ValueError`` (bad
    values) exit 2."""
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except BrokenPipeError:  # output piped into head and the like
        sys.stderr.close()
        return 0
    except failures as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return 2
