"""The floor (`lutserve robot --floor-friction`, `--patch`): its friction and
strips, laid in the real G1 model, and the G1 in MuJoCo sliding on ice and
walking onto a strip."""

import math

import numpy as np
import pytest
from test_robot import _cli, _need_robot, _one_line

import lutgen
from lutgen import InputError, LipParams3D
from lutserve.sim.robot import Floor, FloorPatch, load_robot, parse_patch, simulate_robot

G1 = LipParams3D(z_c=0.65, T_sd=0.4, v_d=0.3, T_min=0.3, T_max=0.8, L_max=0.3, w_d=0.22,
                 Ly_min=0.06, Ly_max=0.3)


# --- without a robot ---------------------------------------------------------------

@pytest.mark.parametrize("text, words", [
    ("1,2", "three finite numbers"), ("1,2,0.1,4", "three finite numbers"),
    ("1,nan,0.1", "three finite numbers"), ("1,2,inf", "three finite numbers"),
    ("a,2,0.1", "X0,X1,MU"), ("2,1,0.1", "X0 must be below X1"), ("1,1,0.1", "below X1"),
    ("1,2,0", "MU must be > 0"), ("1,2,-0.3", "MU must be > 0")])
def test_a_bad_patch_is_refused(text, words):
    with pytest.raises(InputError, match=words):
        parse_patch(text)


@pytest.mark.parametrize("kwargs, words", [
    ({"friction": 0.0}, "finite number > 0"), ({"friction": math.nan}, "finite number > 0"),
    ({"friction": -1.0}, "finite number > 0"), ({"friction": "ice"}, "finite number > 0"),
    ({"patches": [(1.0, 3.0, 0.1), (2.0, 4.0, 0.2)]}, "overlap"),
    ({"patches": [(-200.0, 3.0, 0.1)]}, "within"),
    ({"patches": [(1.0, 3.0, 0.0)]}, "MU must be > 0"),
    ({"patches": [(1.0, 3.0, math.inf)]}, "MU must be > 0"),
    ({"patches": ((1.0, 3.0, 0.1),)}, "must be FloorPatch")])
def test_a_bad_floor_is_refused(kwargs, words):
    with pytest.raises(InputError, match=words):  # a strip is checked as it is made
        if isinstance(kwargs.get("patches"), list):
            kwargs = {"patches": tuple(FloorPatch(*p) for p in kwargs["patches"])}
        Floor(**kwargs)


def test_the_friction_under_a_point_is_its_strips():
    f = Floor(0.8, (FloorPatch(3.0, 5.0, 0.2), FloorPatch(1.0, 3.0, 0.1)))
    assert [p.x0 for p in f.patches] == [1.0, 3.0]  # sorted; touching is not overlapping
    assert [f.mu_at(x, 0.8) for x in (0.0, 1.0, 2.9, 3.0, 4.9, 5.0)] == \
        [0.8, 0.1, 0.1, 0.2, 0.2, 0.8]
    assert Floor().is_scene and not Floor(0.8).is_scene and not f.is_scene


# --- the G1 ------------------------------------------------------------------------

@pytest.mark.slow
def test_the_floor_is_laid_in_the_model():
    """The floor's friction wins every contact (its priority tops the
    scene's); a strip turns the plane off and lays boxes whose tops are the
    plane, covering the floor."""
    _need_robot()
    from lutserve.sim.robot._model import floored_model, model_of

    spec = load_robot("unitree_g1")
    m0 = model_of(spec)
    m, base = floored_model(spec, Floor(0.15))
    assert base == 0.15 and m.ngeom == m0.ngeom
    g = m.geom("floor").id
    assert m.geom_friction[g, 0] == 0.15 and m.geom_priority[g] > m0.geom_priority.max()
    m, base = floored_model(spec, Floor(None, (FloorPatch(1.0, 3.0, 0.1),)))
    assert base == m0.geom_friction[m0.geom("floor").id, 0]
    g = m.geom("floor").id
    assert m.geom_contype[g] == m.geom_conaffinity[g] == 0
    assert m.ngeom == m0.ngeom + 3
    boxes = np.flatnonzero((m.geom_bodyid == 0) & (m.geom_type == 6) & (m.geom_size[:, 1] == 100))
    assert len(boxes) == 3  # mjGEOM_BOX, across the floor
    x = m.geom_pos[boxes, 0]
    lo, hi = x - m.geom_size[boxes, 0], x + m.geom_size[boxes, 0]
    assert np.allclose(np.sort(np.concatenate([lo, hi])), [-100, 1, 1, 3, 3, 100])
    z0 = m0.geom_pos[m0.geom("floor").id, 2]
    assert np.allclose(m.geom_pos[boxes, 2] + m.geom_size[boxes, 2], z0)
    assert m.geom_pos[g, 2] == pytest.approx(z0 - 0.001)  # drawn under the boxes' tops
    assert (m.geom_rgba[boxes, 3] > 0).sum() == 1  # only the strip is drawn
    mu = dict(zip(np.round(lo, 6), m.geom_friction[boxes, 0], strict=True))
    assert mu == {-100.0: base, 1.0: 0.1, 3.0: base}
    assert (m.geom_priority[boxes] > m0.geom_priority.max()).all()


@pytest.mark.slow
def test_ice_slides_and_a_strip_is_floor():
    """Fixed timing on the G1 for 5 s: on a mu = 0.1 floor its stance feet
    slide many times further than on the scene's; a strip with the dry
    floor's friction from 0.3 m on is stood on like the floor (steps land on
    it and the walk goes on)."""
    _need_robot()
    spec = load_robot("unitree_g1")
    dry = simulate_robot(spec, "fixed-timing", params=G1, seconds=5.0)
    ice = simulate_robot(spec, "fixed-timing", params=G1, seconds=5.0, floor=Floor(0.1))
    assert not dry.fell and dry.slip() is not None
    assert ice.slip()["mean"] > 5 * dry.slip()["mean"]
    strip = simulate_robot(spec, "fixed-timing", params=G1, seconds=5.0,
                           floor=Floor(None, (FloorPatch(0.3, 50.0, 1.0),)))
    assert not strip.fell
    landed = strip.log["touchdowns"][:, 2]
    assert (landed > 0.35).sum() >= 3  # steps on the strip
    assert strip.slip()["mean"] < 2 * dry.slip()["mean"]
    with pytest.raises(InputError, match="floor must be a Floor"):
        simulate_robot(spec, "fixed-timing", params=G1, seconds=1.0, floor=0.1)


@pytest.mark.slow
@pytest.mark.parametrize("args, words", [
    (["--patch", "2,1,0.1"], "X0 must be below X1"),
    (["--patch", "1,2"], "three finite numbers"),
    (["--patch", "1,3,0.1", "--patch", "2,4,0.1"], "overlap")])
def test_a_bad_floor_on_the_cli_is_one_line(args, words, tmp_path):
    _need_robot()
    _one_line(_cli("--table", str(tmp_path / "none.zarr"), *args), 2, words)


@pytest.mark.slow
@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "ice"])
def test_a_bad_floor_friction_on_the_cli_is_refused(value, tmp_path):
    r = _cli("--table", str(tmp_path / "none.zarr"), "--floor-friction", value)
    assert r.returncode == 2 and "--floor-friction" in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_the_planner_takes_the_friction_but_fixed_timing_does_not():
    """Planner: the holistic plan with mu keeps the cone the solver keeps
    (its parameters cached per command and mu); fixed timing ignores mu."""
    from lutserve.sim.robot._gait import PLAN_FRICTION, Planner

    assert PLAN_FRICTION == 0.8  # the QP's share (lutserve/sim/robot/_wholebody.py)
    hol = Planner("holistic", G1, None)
    st = (0.02, 0.35, 0.08, -0.1)
    free = hol(*st, 0.1, "right")
    cone = hol(*st, 0.1, "right", None, 0.15)
    ref = lutgen.solve_holistic_3d(*st, G1.replace(mu=0.15), 0.1, "right")
    assert cone[:4] == (ref.T_s0, ref.T_s1, ref.p_x, ref.p_y) and cone[:4] != free[:4]
    assert hol.params(None, 0.15) is hol.params(None, 0.15)
    assert hol.params((0.2, 0.0), 0.15) == G1.replace(v_d=0.2, v_y=0.0, mu=0.15)
    fixed = Planner("fixed-timing", G1, None)
    assert fixed(*st, 0.1, "right", None, 0.15) == fixed(*st, 0.1, "right")


@pytest.mark.slow
def test_the_cone_changes_nothing_on_a_dry_floor_and_keeps_the_g1_up_on_a_wet_one():
    """On a dry floor (0.8 of friction 1: a 0.52 m cone) the walk with the
    cone is the walk without it, tick for tick; the scene's own floor plans
    without it. On a mu = 0.15 floor the holistic plan without the cone
    slides and falls within a few steps (3 of 3 starts in
    benchmarks/robot_ice.py); with it the G1 walks on."""
    _need_robot()
    spec = load_robot("unitree_g1")
    dry = Floor(1.0)
    on = simulate_robot(spec, "holistic", params=G1, seconds=2.5, floor=dry)
    off = simulate_robot(spec, "holistic", params=G1, seconds=2.5, floor=dry, cone=False)
    assert on.cone and not off.cone and on.summary()["friction_cone"]
    assert np.array_equal(on.log["com"], off.log["com"])
    assert not simulate_robot(spec, "holistic", params=G1, seconds=1.0).cone
    wet = Floor(0.15)
    with_cone = simulate_robot(spec, "holistic", params=G1, seconds=5.0, floor=wet)
    without = simulate_robot(spec, "holistic", params=G1, seconds=5.0, floor=wet, cone=False)
    assert not with_cone.fell and with_cone.steps >= 6
    assert without.fell or without.slip()["mean"] > 3 * with_cone.slip()["mean"]
    with pytest.raises(InputError, match="cone must be True or False"):
        simulate_robot(spec, "holistic", params=G1, seconds=1.0, cone="yes")


def test_the_plan_sees_a_strip_as_far_ahead_as_its_two_steps_reach():
    """Gait.plan_friction: 0.8 of the least friction under the stance foot,
    at the landing point and up to 2 L_max (0.6 m for the G1) ahead along
    the heading; a strip past that, or behind, is not the plan's."""
    from lutserve.sim.robot._gait import Gait

    def floor_with(x0):
        f = Floor(0.9, (FloorPatch(x0, x0 + 0.2, 0.2),))
        return lambda x: f.mu_at(x, 0.9)

    g = Gait.__new__(Gait)  # the friction's part of the walking state alone
    g.stance_pos, g.land, g.psi = np.array([1.0, 0.0, 0.0]), np.array([1.2, 0.1]), 0.0
    g._ahead = 2.0 * G1.L_max * np.linspace(0.25, 1.0, 4)
    for x0, seen in ((1.45, True), (1.15, True), (0.95, True), (1.65, False), (0.7, False)):
        g.friction = floor_with(x0)
        assert g.plan_friction() == pytest.approx(0.8 * (0.2 if seen else 0.9)), x0
    g.psi = math.pi  # walking the other way: ahead is at lower x
    g.land = np.array([0.8, 0.1])
    g.friction = floor_with(0.5)
    assert g.plan_friction() == pytest.approx(0.16)
    g.friction = floor_with(1.45)
    assert g.plan_friction() == pytest.approx(0.72)
