"""The C library's constants, written from lutgen's own definitions.

``steptiming.h`` and ``steptiming.c`` each hold one block between
:data:`BEGIN` and :data:`END`; :func:`export_table
<lutgen.export._export.export_table>` rewrites it from the Python
definitions as it copies the sources, so the exported library cannot
disagree with the kernels about the parameter layout, the solver's grid and
tolerance, the reason codes or the flag bits. The shipped sources hold the
same blocks (``tests/test_export.py`` checks it), so that they build in
place too.
"""

from __future__ import annotations

from ..solvers import _cone, _kernels, _lip, _search
from ..table._flags import CONE_ABS, REASON_CODES, SOURCE_CODES, Flag

__all__ = ["BEGIN", "END", "c_block", "h_block", "with_block"]

BEGIN = "/* BEGIN written by lutgen export from lutgen's definitions: do not edit */"
END = "/* END written by lutgen export */"


def _wrap(names: list[str], head: str, indent: str) -> list[str]:
    """``head`` then the comma-separated ``names`` on lines of at most 88."""
    lines, line = [], head
    for n in names:
        piece = f"{n}, "
        if len(line) + len(piece) > 88:
            lines.append(line.rstrip())
            line = indent
        line += piece
    lines.append(line.rstrip().rstrip(","))
    return lines


def c_block(header_size: int) -> str:
    """The block of ``steptiming.c``: the parameter layout
    (``LipParams(3D).as_array``), the size of ``table.bin``'s header, the
    sequential solve's grid, refinements and tolerance, the reason codes,
    the flag bits and the friction cone's search bracket, rounding and
    tolerance."""
    layout = list(_lip.PARAM_LAYOUT)
    assert [getattr(_lip, n) for n in layout] == list(range(_lip.N_PARAMS_3D))
    reasons = ["OK" if r == "" else r.upper() for r in REASON_CODES]
    enum = _wrap([*layout, "N_PARAMS_3D"], "enum { ", "       ")
    enum[-1] += " };"
    return "\n".join([
        BEGIN,
        "/* the packed parameters (lutgen.LipParams.as_array, LipParams3D) */",
        *enum,
        f"#define N_PARAMS_2D {_lip.N_PARAMS_2D}",
        f"#define HEADER_SIZE {header_size}",
        "/* sequential solve: T_s1 grid points, candidate minima refined, tolerance [s] */",
        f"#define N_SEQ_GRID {_kernels.N_SEQ_GRID}",
        f"#define N_REFINE {_search.N_REFINE}",
        f"#define XTOL {_search._XTOL!r}",
        "/* why a plan was solved live, in the order of precedence */",
        "enum { " + ", ".join(reasons) + " };",
        f"#define BIT_CRITICAL_LINE {int(Flag.CRITICAL_LINE)}u",
        f"#define BIT_FOOTHOLD_BOUND {int(Flag.FOOTHOLD_BOUND)}u",
        f"#define BIT_CONE_EDGE {int(Flag.CONE_EDGE)}u",
        "/* the friction cone: its edges' bracket (relative), an excess read as 0 [m],",
        " * the excess a table with a cone answers within [m] */",
        f"#define CONE_FUZZ {_cone._FUZZ!r}",
        f"#define CONE_ROUNDING {_cone._ROUNDING!r}",
        f"#define CONE_ABS {CONE_ABS!r}",
        END,
    ])


def h_block(format_version: int) -> str:
    """The block of ``steptiming.h``: the format version and the codes of
    ``st_plan.source`` and ``st_plan.reason``."""
    sources = ", ".join(f"ST_SOURCE_{s.upper()} = {i}" for i, s in enumerate(SOURCE_CODES))
    reasons = [f"    ST_REASON_{(r or 'none').upper()} = {i}" for i, r in enumerate(REASON_CODES)]
    return "\n".join([
        BEGIN,
        "/* The table.bin format version this library reads. */",
        f"#define ST_FORMAT_VERSION {format_version}",
        "",
        "/* Where a plan came from. */",
        f"enum {{ {sources} }};",
        "",
        "/* Why a plan was solved live, in the order of precedence. */",
        "enum {",
        ",\n".join(reasons),
        "};",
        END,
    ])


def with_block(source: str, block: str) -> str:
    """``source`` with its block between :data:`BEGIN` and :data:`END`
    replaced by ``block``."""
    a = source.find(BEGIN)
    b = source.find(END)
    if a < 0 or b < a:
        raise ValueError("the C source has no block of lutgen's constants")
    return source[:a] + block + source[b + len(END):]
