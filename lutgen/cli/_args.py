"""What the ``lutgen`` and ``lutserve`` commands share: argument types and
:func:`run`, which turns a :class:`lutgen.LutError` into one line."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence

from .._errors import LutError

__all__ = ["finite", "positive_int", "run"]


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _drop_unretrieved_os_errors(record: logging.LogRecord) -> bool:
    """zarr writes a store's files in concurrent asyncio tasks; when one hits
    a full disk the others' errors are never retrieved, and asyncio logs each
    with its traceback at exit. The command has already said it in one line."""
    exc = record.exc_info[1] if record.exc_info else None
    return not (isinstance(exc, OSError) and "never retrieved" in str(record.msg))


def run(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    """Parse, dispatch to the sub-command, and turn a :class:`lutgen.LutError`
    into a one-line message and its ``exit_code`` (no traceback for a user's
    mistake; anything else is a bug and keeps its traceback)."""
    args = parser.parse_args(argv)
    logging.getLogger("asyncio").addFilter(_drop_unretrieved_os_errors)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except BrokenPipeError:  # output piped into head and the like
        sys.stderr.close()
        return 0
    except LutError as exc:
        print(f"{parser.prog}: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except OSError as exc:
        # an output the machine cannot write (--out under /proc, a full
        # disk, a read-only folder): the file and the cause, not a traceback
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"{parser.prog}: error: {where}{exc.strerror or exc}; choose an output this "
              "machine can write", file=sys.stderr)
        return 1


def finite(text: str) -> float:
    """argparse type: a finite float."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def positive(text: str) -> float:
    """argparse type: a finite float > 0."""
    value = finite(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value
