"""The C library's constants are written from lutgen's definitions
(lutgen/export/_constants.py), not copied by hand: the parameter layout,
the header size, the sequential solve's grid and tolerance, the reason
codes, the flag bits and the format version."""

import pytest

from lutgen.export import _constants as consts
from lutgen.export._export import FORMAT_VERSION, HEADER_SIZE, c_sources, source_text
from lutgen.solvers import _kernels, _lip, _search


def test_the_shipped_sources_hold_the_written_blocks():
    h, c = c_sources()
    assert consts.c_block(HEADER_SIZE) in c.read_text()
    assert consts.h_block(FORMAT_VERSION) in h.read_text()
    # what export writes is the shipped file itself
    assert source_text("steptiming.c") == c.read_text()
    assert source_text("steptiming.h") == h.read_text()


def test_the_block_follows_the_python_definitions(monkeypatch):
    monkeypatch.setattr(_kernels, "N_SEQ_GRID", 61)
    monkeypatch.setattr(_search, "_XTOL", 2.5e-12)
    block = consts.c_block(HEADER_SIZE)
    assert "#define N_SEQ_GRID 61\n" in block and "#define XTOL 2.5e-12\n" in block
    # every parameter index in order, then the count
    enum = block[block.index("enum {"):block.index("};")]
    names = [n.strip() for n in enum.removeprefix("enum {").split(",")]
    assert names == [*_lip.PARAM_LAYOUT, "N_PARAMS_3D"]
    assert [getattr(_lip, n) for n in _lip.PARAM_LAYOUT] == list(range(_lip.N_PARAMS_3D))
    assert "ST_REASON_ELAPSED_BOUND = 5" in consts.h_block(FORMAT_VERSION)


def test_a_stale_block_is_replaced_and_a_missing_one_refused():
    stale = f"head\n{consts.BEGIN}\n#define N_SEQ_GRID 13\n{consts.END}\ntail\n"
    fresh = consts.with_block(stale, consts.c_block(HEADER_SIZE))
    assert fresh.startswith("head\n") and fresh.endswith("\ntail\n")
    assert "#define N_SEQ_GRID 13" not in fresh and "#define N_SEQ_GRID 57" in fresh
    for bad in ("no block here", f"{consts.END}\n{consts.BEGIN}"):
        with pytest.raises(ValueError, match="no block of lutgen's constants"):
            consts.with_block(bad, "x")
