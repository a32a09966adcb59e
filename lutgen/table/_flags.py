"""The per-cell interpolation-safety flags of a table, and the rule that sets them.

Pure numerics: no I/O.
"""

from __future__ import annotations

import enum
from typing import Any

__all__ = ["CONE_ABS", "CONE_TOL", "ELAPSED_T_STEP", "FAR_NUM", "FAR_SCALE", "PROBE_ABS",
           "PROBE_AT", "PROBE_REL", "REASON_CODES", "REGRET_ABS", "REGRET_REL", "SOURCE_CODES",
           "Flag", "flag_rule"]

#: Why an answer did not come from the table, by code, in the order of
#: precedence (``PolicyPlans.reason_code``, the C library's ``ST_REASON_*``):
#: 0 none, then a query outside the grid, then the cell's flag bits in
#: order (bits 1, 2, then any with bit 4; the cone's edge alone is
#: ``friction_cone``), then an interpolated ``T_s0`` below the elapsed-time
#: bound, then a table plan that leaves the friction cone of the query's
#: ``mu``; last, a plan that lands during a push (``Policy.query(push=)``,
#: which no table holds).
REASON_CODES = ("", "out_of_domain", "critical_line", "foothold_bound", "flagged_cell",
                "elapsed_bound", "friction_cone", "push")
#: Where an answer came from, by code (``PolicyPlans.source_code``, ``ST_SOURCE_*``).
SOURCE_CODES = ("table", "live")


class Flag(enum.IntFlag):
    """Bits of a table's uint8 ``flag`` array, one value per grid cell.

    A cell is the box between neighbouring grid points on every axis; the
    policy answers a query from its cell's corners only when no bit is set.
    The bits are listed in the order the policy reports them. In a 3-D
    table bits 1 and 2 are kept only where the probe test fails
    (:data:`PROBE_REL`).
    """

    #: the cell's corners straddle (or touch) the critical line x = -T_c xdot
    CRITICAL_LINE = 1
    #: the corners differ in which foothold bound |p| = L_max is active
    FOOTHOLD_BOUND = 2
    #: the multilinear plan at the cell centre costs more than the regret rule allows
    REGRET = 4
    #: tables with a friction cone: the corners differ in whether the cone
    #: binds (or holds a plan at all), or the multilinear plan at the centre
    #: leaves the centre's cone by more than :data:`CONE_ABS`
    CONE_EDGE = 8


#: The regret rule: a cell is flagged when its interpolated plan at the centre
#: costs more than ``(1 + REGRET_REL) * optimum + REGRET_ABS``.
REGRET_REL = 0.01
REGRET_ABS = 1e-3


#: A node's plan is on its cone when its largest ``|c - p|`` is within this
#: of ``mu z_c`` [m]: inside by more, the cone does not bind; outside by
#: more, the state has no plan inside.
CONE_TOL = 1e-9
#: How far a table's interpolated plan may leave the friction cone and still
#: be answered [m]: the flag rule's centre and probe test, and the policy's
#: check of every table answer of a table with a cone (a state with no plan
#: inside is answered live: there the least-violating plan interpolates
#: worse than the regret rule's 1%).
CONE_ABS = 1e-3


#: 3-D tables only: a cell whose corners straddle the sagittal critical line
#: or a change of the active foothold bound keeps that bit only where its
#: multilinear plan costs more than ``(1 + PROBE_REL) * optimum + PROBE_ABS``
#: at its centre or at either probe of its main diagonal (``PROBE_AT`` of the
#: way along every axis). Half the regret rule's tolerance: in 3-D the plan
#: is steep there but does not jump (docs/table.md, benchmarks/jumps_3d.py).
PROBE_REL = REGRET_REL / 2
PROBE_ABS = REGRET_ABS / 2
PROBE_AT = (0.25, 0.75)


#: The elapsed-bound certificate of a 3-D table's cells (lutgen.table._touchdown):
#: its T_s0 grid's largest step [s], and the far table of V it prices with.
ELAPSED_T_STEP = 0.01
FAR_NUM = 801
FAR_SCALE = 1.0  # [m/s]


def flag_rule(three_d: bool = False, touchdown: bool = False,
              cone: bool = False) -> dict[str, Any]:
    """The rule as stored in a table's attributes (JSON-ready); ``three_d``:
    the rule of a 3-D table (with the probe test of its bits 1 and 2);
    ``touchdown``: with the elapsed-bound certificate of its cells and the
    flags of its touchdown table; ``cone``: with the friction cone's edge
    (bit 8; a table without a cone has no such bit)."""
    rule: dict[str, Any] = {
        "bits": {f.name.lower(): int(f) for f in Flag
                 if f.name is not None and (cone or f is not Flag.CONE_EDGE)},
        "critical_line": "the cell's corners straddle (or touch) x = -T_c * xdot",
        "foothold_bound": "the corners differ in which foothold bound |p| = L_max is active",
        "regret": "bilinear plan at the cell centre costs more than "
                  f"(1 + {REGRET_REL}) * optimum + {REGRET_ABS}",
        "regret_rel": REGRET_REL,
        "regret_abs": REGRET_ABS,
    }
    if cone:
        rule["cone_edge"] = (
            "the corners differ in whether their plan is inside the friction cone |c - p| <= "
            f"mu z_c (by more than {CONE_TOL} m), on it, or outside (no plan inside), or the "
            f"multilinear plan at the cell centre leaves the centre's cone by more than "
            f"{CONE_ABS} m")
        rule["cone_tol"] = CONE_TOL
        rule["cone_abs"] = CONE_ABS
    if three_d:
        edges = "critical_line, foothold_bound and cone_edge" if cone else \
            "critical_line and foothold_bound"
        rule["probe"] = (f"{edges} are kept only where the multilinear "
                         f"plan costs more than (1 + {PROBE_REL}) * optimum + {PROBE_ABS} "
                         + ("(or leaves the cone as the cone_edge rule says) " if cone else "")
                         + "at the cell centre or at the points "
                         f"{' and '.join(str(f) for f in PROBE_AT)} of the way along every axis")
        rule["probe_rel"] = PROBE_REL
        rule["probe_abs"] = PROBE_ABS
        rule["probe_at"] = list(PROBE_AT)
    if touchdown:
        rule["elapsed_from"] = (
            "a cell answers a query at its elapsed-time bound b (T_s0 = b, the rest from the "
            "touchdown table) when b >= elapsed_from, the largest over its corners of the "
            "lowest b0 from which every bound b in [b0, T_min] costs at most "
            f"(1 + {PROBE_REL}) * the bounded optimum + {PROBE_ABS} (a T_s0 grid of steps "
            f"<= {ELAPSED_T_STEP} s; V from a {FAR_NUM} x {FAR_NUM} table uniform in "
            f"asinh(v / {FAR_SCALE} m/s)); a touchdown cell is flagged where its bilinear plan "
            "fails the probe tolerance at its centre or at the probes")
        rule["elapsed_t_step"] = ELAPSED_T_STEP
        rule["far_num"] = FAR_NUM
        rule["far_scale"] = FAR_SCALE
    return rule
