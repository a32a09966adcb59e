"""Table sub-commands of ``lutgen`` (generate, info, plot)."""

from __future__ import annotations

import argparse


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register the table commands on the ``lutgen`` parser."""
