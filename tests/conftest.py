import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).parent))

SMALL_TOML = """
[params]
W1 = [10.0, 1.0]
W2 = [10.0, 1.0]

[grid.x]
min = -0.5
max = 0.5
num = {nx}

[grid.xdot]
min = -2.0
max = 2.0
num = {nv}

[store]
chunks = [{cx}, {cv}]
"""


@pytest.fixture
def small_config(tmp_path):
    """Write a small table config and return its path."""

    def make(nx=21, nv=41, cx=8, cv=8, name="small.toml"):
        p = tmp_path / name
        p.write_text(SMALL_TOML.format(nx=nx, nv=nv, cx=cx, cv=cv))
        return p

    return make


@pytest.fixture(scope="session")
def env():
    """Environment for subprocesses: the project importable, no terminal bar."""
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


def paper_toml(nx: int, nv: int) -> str:
    """The paper's setup (default params) over its domain on ``nx x nv`` points."""
    return f"""
[grid.x]
min = -0.5
max = 0.5
num = {nx}

[grid.xdot]
min = -2.0
max = 2.0
num = {nv}

[store]
chunks = [16, 16]
"""


PAPER_SMALL_TOML = paper_toml(41, 81)


def _build(tmp_path_factory, text: str, name: str):
    """Generate the table of a TOML config text into a session folder."""
    import tomllib

    from lutgen import generate, parse_config

    out = tmp_path_factory.mktemp("tables") / name
    generate(parse_config(tomllib.loads(text)), out, workers=1, progress=False)
    return out


@pytest.fixture(scope="session")
def paper_small_table(tmp_path_factory):
    """A complete table of the paper's setup on a coarse 41 x 81 grid."""
    return _build(tmp_path_factory, PAPER_SMALL_TOML, "paper_small.zarr")


PHASE_SPEED_TOML = """
[params]
v_d = 1.0

[grid.x]
min = -0.5
max = 0.5
num = 21

[grid.xdot]
min = -2.0
max = 2.0
num = 41

[grid.t_elapsed]
min = 0.0
max = 0.6
num = 4
{speed}
[store]
chunks = [8, 16, 4{speed_chunk}]
"""


def phase_speed_toml(speed: bool) -> str:
    """A small table with a t_elapsed axis, and a v_d axis with ``speed``."""
    return PHASE_SPEED_TOML.format(
        speed="\n[grid.v_d]\nmin = 0.6\nmax = 1.4\nnum = 3\n" if speed else "",
        speed_chunk=", 3" if speed else "")


@pytest.fixture(scope="session")
def phase_table(tmp_path_factory):
    """A complete (x, xdot, t_elapsed) table of the paper's setup, 21 x 41 x 4."""
    return _build(tmp_path_factory, phase_speed_toml(False), "phase.zarr")


@pytest.fixture(scope="session")
def speed_table(tmp_path_factory):
    """A complete (x, xdot, t_elapsed, v_d) table, 21 x 41 x 4 x 3."""
    return _build(tmp_path_factory, phase_speed_toml(True), "speed.zarr")


TABLE_3D_TOML = """
[params]
w_d = 0.2

[grid.x]
min = -0.45
max = 0.45
num = 9

[grid.xdot]
min = -1.8
max = 1.8
num = 13

[grid.y]
min = -0.2
max = 0.45
num = 7

[grid.ydot]
min = -1.2
max = 1.2
num = 9
{phase}
[store]
chunks = [4, 5, 4, 4{phase_chunk}]
{touchdown}"""


def table_3d_toml(phase: bool) -> str:
    """A small 3-D table (x, xdot, y, ydot), with a t_elapsed axis with ``phase``;
    without one, with a small touchdown table (101 x 101)."""
    return TABLE_3D_TOML.format(
        phase="\n[grid.t_elapsed]\nmin = 0.0\nmax = 0.6\nnum = 3\n" if phase else "",
        phase_chunk=", 3" if phase else "",
        touchdown="" if phase else "\n[touchdown]\nnum = [101, 101]\n")


@pytest.fixture(scope="session")
def table_3d(tmp_path_factory):
    """A complete 3-D table, 9 x 13 x 7 x 9 (x, xdot, y, ydot)."""
    return _build(tmp_path_factory, table_3d_toml(False), "t3d.zarr")


@pytest.fixture(scope="session")
def phase_table_3d(tmp_path_factory):
    """A complete 3-D table with a t_elapsed axis, 9 x 13 x 7 x 9 x 3."""
    return _build(tmp_path_factory, table_3d_toml(True), "t3d_phase.zarr")


# Tables with a friction cone (issue 41): a mu axis, or one mu of their own.
MU_AXIS = "\n[grid.mu]\nmin = 0.2\nmax = 0.8\nnum = 4\n"


@pytest.fixture(scope="session")
def mu_table(tmp_path_factory):
    """A 2-D table of the paper's robot over (x, xdot, mu), 21 x 41 x 4; a
    query without mu is answered at mu = 0.6."""
    text = "[params]\nmu = 0.6\n" + paper_toml(21, 41).replace(
        "[store]\nchunks = [16, 16]", MU_AXIS + "[store]\nchunks = [16, 16, 4]")
    return _build(tmp_path_factory, text, "mu.zarr")


@pytest.fixture(scope="session")
def mu_table_3d(tmp_path_factory):
    """A 3-D table over (x, xdot, y, ydot, mu), 9 x 13 x 7 x 9 x 4, mu 0.6 own."""
    text = TABLE_3D_TOML.format(phase="", phase_chunk=", 4", touchdown="")
    text = text.replace("w_d = 0.2\n", "w_d = 0.2\nmu = 0.6\n").replace("[store]",
                                                                      MU_AXIS + "[store]")
    return _build(tmp_path_factory, text, "mu3d.zarr")


@pytest.fixture(scope="session")
def mu_speed_table(tmp_path_factory):
    """:func:`speed_table`'s axes and a mu axis (x, xdot, t_elapsed, v_d,
    mu), 21 x 41 x 4 x 3 x 4, mu 0.6 own."""
    text = PHASE_SPEED_TOML.format(speed="\n[grid.v_d]\nmin = 0.6\nmax = 1.4\nnum = 3\n"
                                   + MU_AXIS, speed_chunk=", 3, 4")
    return _build(tmp_path_factory, text.replace("v_d = 1.0\n", "v_d = 1.0\nmu = 0.6\n"),
                  "mu_speed.zarr")


@pytest.fixture(scope="session")
def one_mu_table_3d(tmp_path_factory):
    """A 3-D table on its state axes alone, 9 x 13 x 7 x 9, with one friction
    of its own (mu = 0.5) and no mu axis."""
    text = TABLE_3D_TOML.format(phase="", phase_chunk="", touchdown="")
    return _build(tmp_path_factory, text.replace("w_d = 0.2\n", "w_d = 0.2\nmu = 0.5\n"),
                  "mu1_3d.zarr")


# A foothold weight Q far from W2 and a short reach: the live stage 2 meets
# clip breakpoints in a tenth (2-D) to a third (3-D) of the live solves.
OWN_Q_PARAMS = """
[params]
L_max = 0.15
Q = [8.0, 0.3]
W2 = [1.0, 4.0]
{lateral}"""


@pytest.fixture(scope="session")
def own_q_table(tmp_path_factory):
    """A complete 2-D table, 21 x 41, whose Q is not its W2 (OWN_Q_PARAMS)."""
    return _build(tmp_path_factory, OWN_Q_PARAMS.format(lateral="") + paper_toml(21, 41),
                  "own_q.zarr")


@pytest.fixture(scope="session")
def own_q_table_3d(tmp_path_factory):
    """A complete 3-D table, 9 x 13 x 7 x 9, whose Q and Qy are not its W2, W2y."""
    text = TABLE_3D_TOML.format(phase="", phase_chunk="", touchdown="")
    text = text.replace("[params]\nw_d = 0.2\n", OWN_Q_PARAMS.format(
        lateral="w_d = 0.2\nQy = [0.2, 6.0]\n"))
    return _build(tmp_path_factory, text, "own_q_3d.zarr")


#: Every kind of table the generator writes, by fixture name.
TABLE_KINDS = ("paper_small_table", "phase_table", "speed_table", "table_3d", "phase_table_3d")


@pytest.fixture(params=TABLE_KINDS)
def any_table(request):
    """Each kind of table in turn (a test of it is written once for all)."""
    return request.getfixturevalue(request.param)


def shifted_state(table, t_elapsed=0.3):
    """``(x, xdot)`` of a 2-D table that goes live with ``t_elapsed`` without
    the time shift and is answered from the table with it."""
    import numpy as np

    from lutserve import Policy

    g = np.stack(np.meshgrid(np.linspace(-0.4, 0.4, 41), np.linspace(-1.5, 1.5, 41)),
                 -1).reshape(-1, 2)
    on = Policy.open(table, time_shift=True, warm=False).query_batch(g, t_elapsed)
    off = Policy.open(table, warm=False).query_batch(g, t_elapsed)
    i = np.flatnonzero((on.source == "table") & (off.source == "live"))[0]
    return float(g[i, 0]), float(g[i, 1])


# A steered 3-D table: v_d and v_y command axes ({own}: more [params] lines).
STEER_TOML = """
[params]
v_d = 0.5
w_d = 0.2
{own}
[grid.x]
min = -0.4
max = 0.4
num = 7

[grid.xdot]
min = -0.6
max = 1.6
num = 9

[grid.y]
min = -0.15
max = 0.4
num = 7

[grid.ydot]
min = -1.0
max = 1.0
num = 7

[grid.v_d]
min = 0.0
max = 1.0
num = 3

[grid.v_y]
min = -0.2
max = 0.2
num = 3

[store]
chunks = [7, 9, 7, 7, 3, 3]
"""


@pytest.fixture(scope="session")
def steer_table(tmp_path_factory):
    """A complete 3-D table with v_d and v_y axes, 7 x 9 x 7 x 7 x 3 x 3."""
    return _build(tmp_path_factory, STEER_TOML.format(own=""), "steer.zarr")
