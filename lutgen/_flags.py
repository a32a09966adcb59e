"""The per-cell interpolation-safety flags of a table, and the rule that sets them.

Pure numerics: no I/O.
"""

from __future__ import annotations

import enum
from typing import Any

__all__ = ["Flag", "REGRET_ABS", "REGRET_REL", "flag_rule"]


class Flag(enum.IntFlag):
    """Bits of a table's uint8 ``flag`` array, one value per grid cell.

    A cell is the box between neighbouring grid points on every axis; the
    policy answers a query from its cell's corners only when no bit is set.
    The bits are listed in the order the policy reports them.
    """

    #: the cell's corners straddle (or touch) the critical line x = -T_c xdot
    CRITICAL_LINE = 1
    #: the corners differ in which foothold bound |p| = L_max is active
    FOOTHOLD_BOUND = 2
    #: the multilinear plan at the cell centre costs more than the regret rule allows
    REGRET = 4


#: The regret rule: a cell is flagged when its interpolated plan at the centre
#: costs more than ``(1 + REGRET_REL) * optimum + REGRET_ABS``.
REGRET_REL = 0.01
REGRET_ABS = 1e-3


def flag_rule() -> dict[str, Any]:
    """The rule as stored in a table's attributes (JSON-ready)."""
    return {
        "bits": {f.name.lower(): int(f) for f in Flag if f.name is not None},
        "critical_line": "the cell's corners straddle (or touch) x = -T_c * xdot",
        "foothold_bound": "the corners differ in which foothold bound |p| = L_max is active",
        "regret": "bilinear plan at the cell centre costs more than "
                  f"(1 + {REGRET_REL}) * optimum + {REGRET_ABS}",
        "regret_rel": REGRET_REL,
        "regret_abs": REGRET_ABS,
    }
