"""What the tests read of a command's stderr."""

from __future__ import annotations


def error_lines(stderr: str) -> list[str]:
    """The lines of ``stderr`` but the notice that numba is compiling (printed
    once per machine, before the command knows whether it will fail)."""
    return [ln for ln in stderr.strip().splitlines() if not ln.startswith("compiling ")]
