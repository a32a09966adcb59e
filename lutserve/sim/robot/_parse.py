"""The robot command line's comma lists of numbers (``--push``,
``--command``, ``--patch``), read one way."""

from __future__ import annotations

import math

from lutgen import InputError

__all__ = ["option_floats"]

_WORDS = {2: "two", 3: "three", 4: "four", 5: "five"}


def option_floats(text: str, option: str, fields: str, units: str) -> list[float]:
    """``text`` as the finite numbers ``fields`` names (``"T,VX,VY,WZ"``),
    for ``option`` (``"--command"``) with their ``units``; an
    :class:`InputError` that names the option and shows the form."""
    n = fields.count(",") + 1
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"{option} takes {fields} ({units}), got {text!r}") from None
    if len(vals) != n or not all(math.isfinite(v) for v in vals):
        raise InputError(f"{option} takes {_WORDS.get(n, n)} finite numbers {fields}, got "
                         f"{text!r}")
    return vals
