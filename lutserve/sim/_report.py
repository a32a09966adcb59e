"""Run simulations and write their files: CSV trajectories, JSON steps and
summary, figures. The numerics are in :mod:`lutserve.sim._simulate`."""

from __future__ import annotations

import csv
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from lutgen import InputError, LipParams, LipParams3D

from ..policy._policy import Policy
from ._simulate import (
    Push,
    SimResult,
    SpeedChange,
    check_settings,
    make_controller,
    max_survivable_push,
    simulate,
)
from ._simulate3d import (
    Push3D,
    SimResult3D,
    make_controller_3d,
    max_survivable_push_3d,
    simulate_3d,
)

__all__ = ["REC_DIRECTIONS", "REC_DIRECTIONS_3D", "recoverability_table",
           "recoverability_table_3d", "run_simulations"]

# Pushes of the recoverability map: 0.3 s (the paper's), in the fourth step of
# the nominal gait, at ten onsets across the step.
REC_DURATION = 0.3
REC_PHASES = np.linspace(0.0, 0.9, 10)
# Directions of the planar recoverability map: the sign of the push.
REC_DIRECTIONS = {"forward": 1.0, "backward": -1.0}


def _summary(r: SimResult | SimResult3D) -> dict[str, Any]:
    us = r.ticks["compute_us"]
    src = r.ticks["source"]
    return {
        "controller": r.controller,
        "fell": r.fell,
        "fall_t": r.fall_t,
        "recovered": r.recovered,
        "settle_time_s": r.settle_time,
        "steps": len(r.steps),
        "plans": int(us.size),
        "compute_us_mean": float(us.mean()),
        "compute_us_p50": float(np.percentile(us, 50)),
        "compute_us_p99": float(np.percentile(us, 99)),
        "compute_us_max": float(us.max()),
        "live_share": float(np.mean(src == "live")),
    }


def _outcome(s: dict[str, Any], push: Push | Push3D | None,
             speed: SpeedChange | None = None) -> str:
    if s["fell"]:
        return f"FELL at {s['fall_t']:.2f} s"
    if push is None and speed is not None:
        if s["settle_time_s"] is None:
            return f"did not settle at the new speed {speed.v_to:g} m/s"
        return (f"tracks the new speed {speed.v_to:g} m/s within 2% from "
                f"{s['settle_time_s']:.2f} s after the change")
    if push is None:
        return "walked"
    if s["settle_time_s"] is None:
        return "did not fall; velocity not settled"
    return f"recovered, velocity settled {s['settle_time_s']:.2f} s after the push"


def _result_lines(summaries: list[dict[str, Any]], push: Push | Push3D | None,
                  speed: SpeedChange | None = None) -> list[str]:
    """One line per controller: the outcome, steps, compute time, live share."""
    return [f"  {s['controller']:10s} {_outcome(s, push, speed)}; {s['steps']} steps; "
            f"compute per plan mean {s['compute_us_mean']:.1f} us, "
            f"p99 {s['compute_us_p99']:.1f} us; live {100 * s['live_share']:.1f}%"
            for s in summaries]


def _write(r: SimResult, out: Path) -> None:
    with open(out / f"trajectory_{r.controller}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "com_m", "com_v_mps", "stance_foot_m"])
        for row in zip(r.t, r.com, r.com_v, r.foot, strict=True):
            w.writerow([f"{v:.6f}" for v in row])
    _write_plans(r, out, ["t", "t_elapsed", "v_d", "T_s0", "T_s1", "p", "source", "reason",
                          "compute_us"])


def _write_plans(r: SimResult | SimResult3D, out: Path, keys: list[str]) -> None:
    """The plans (the tick columns ``keys``) as CSV and the steps as JSON."""
    with open(out / f"plans_{r.controller}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(keys)
        for i in range(r.ticks["t"].size):
            w.writerow([r.ticks[k][i] for k in keys])
    (out / f"steps_{r.controller}.json").write_text(json.dumps(r.steps, indent=1))


def recoverability_table(params: LipParams, controllers: dict[str, Any], phases: np.ndarray,
                         duration: float, step_start: float, progress: bool, *,
                         tick: float = 0.01, dt: float = 1e-3, fall_x: float = 1.0
                         ) -> dict[str, dict[str, np.ndarray]]:
    """Largest survivable push per controller, direction and onset phase."""

    def survived(ctl: Any, sign: Any, ph: float) -> float:
        return max_survivable_push(params, ctl, step_start + ph * params.T_sd, duration, sign,
                                   a_max=20.0, iters=8, horizon=4.0, tick=tick, dt=dt,
                                   fall_x=fall_x)

    return _by_direction(controllers, REC_DIRECTIONS, phases, survived, progress)


def _by_direction(controllers: dict[str, Any], directions: dict[str, Any], phases: np.ndarray,
                  survived: Callable[[Any, Any, float], float],
                  progress: bool) -> dict[str, dict[str, np.ndarray]]:
    """``survived(controller, direction, phase)`` for every controller,
    direction and onset phase, with a progress bar on a terminal."""
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(controllers) * len(directions) * len(phases),
                   desc="recoverability", unit="case", file=sys.stderr)
    table: dict[str, dict[str, np.ndarray]] = {}
    for name, ctl in controllers.items():
        table[name] = {}
        for direction, value in directions.items():
            vals = []
            for ph in phases:
                vals.append(survived(ctl, value, ph))
                if bar is not None:
                    bar.update(1)
            table[name][direction] = np.asarray(vals)
    if bar is not None:
        bar.close()
    return table


# Directions of the 3-D recoverability map, in the world frame (x forward, y
# to the left). Its pushes fall in the fourth step of the nominal gait, a left
# stance: a push to the right is outward (away from the stance foot, towards
# the swing side), one to the left inward (over the stance foot).
REC_DIRECTIONS_3D = {
    "forward": (1.0, 0.0),
    "backward": (-1.0, 0.0),
    "outward": (0.0, -1.0),
    "inward": (0.0, 1.0),
    "forward-outward": (1.0, -1.0),
}


def recoverability_table_3d(params: LipParams3D, controllers: dict[str, Any],
                            phases: np.ndarray, duration: float, step_start: float,
                            progress: bool, *, tick: float = 0.01, dt: float = 1e-3
                            ) -> dict[str, dict[str, np.ndarray]]:
    """Largest survivable push per controller, direction
    (:data:`REC_DIRECTIONS_3D`) and onset phase."""

    def survived(ctl: Any, vec: Any, ph: float) -> float:
        return max_survivable_push_3d(params, ctl, step_start + ph * params.T_sd, duration, vec,
                                      a_max=20.0, iters=8, horizon=4.0, tick=tick, dt=dt)

    return _by_direction(controllers, REC_DIRECTIONS_3D, phases, survived, progress)


def _write_3d(r: SimResult3D, out: Path) -> None:
    with open(out / f"trajectory_{r.controller}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["t_s", "com_x_m", "com_y_m", "com_vx_mps", "com_vy_mps", "foot_x_m",
                    "foot_y_m"])
        for t, c, v, f in zip(r.t, r.com, r.com_v, r.foot, strict=True):
            w.writerow([f"{t:.6f}", *(f"{a:.6f}" for a in (*c, *v, *f))])
    _write_plans(r, out, ["t", "t_elapsed", "stance", "T_s0", "T_s1", "p_x", "p_y", "source",
                          "reason", "compute_us"])


def run_simulations(*, table: str, controllers: list[str],
                    push: Push | Push3D | None, label: str, out: str, t_end: float,
                    tick: float, dt: float, fall_x: float, fall_y: float = 1.0,
                    with_recoverability: bool = False, figures: bool = True,
                    speed: SpeedChange | None = None) -> list[str]:
    """Simulate each controller on the policy's model (the planar LIP, or
    both planes with the stance alternating on a 3-D table), write the
    files, return summary lines."""
    check_settings(t_end=t_end, dt=dt, tick=tick, fall_x=fall_x)  # before any file
    pol = Policy.open(table)
    P = pol.params
    kind = _KIND_3D if pol.is_3d else _KIND_2D
    if pol.is_3d:
        check_settings(t_end=t_end, dt=dt, tick=tick, fall_x=fall_y)
        if speed is not None:
            raise InputError("a speed change is for 2-D tables")
    ctls = {c: kind.controller(c, P, pol) for c in controllers}
    for ctl in ctls.values():  # warm the compiled kernels so timing is of the solve
        kind.warm(ctl)
    out_dir = Path(out)
    out_dir.mkdir(parents=True, exist_ok=True)
    settings: dict[str, Any] = {"t_end": t_end, "dt": dt, "tick": tick, "fall_x": fall_x}
    if pol.is_3d:
        settings["fall_y"] = fall_y
    else:
        # a relative 2% for a speed change; the push's 0.01 m/s otherwise
        settings.update(speed=speed, settle_tol=0.02 if push is None and speed is not None
                        else 0.01)
    results = [kind.simulate(P, ctl, push=push, name=name, **settings)
               for name, ctl in ctls.items()]
    summaries = [_summary(r) for r in results]
    for r in results:
        kind.write(r, out_dir)
    lines = [f"{label}: {t_end:g} s, {kind.model}control tick {tick * 1e3:g} ms, plant step "
             f"{dt * 1e3:g} ms, table {table}"]
    if speed is not None and "v_d" not in pol.table.axis_names:
        lines.append(f"  note: {table} has no v_d axis: the policy solves every plan at a "
                     "speed other than its own live (build a table with [grid.v_d])")
    lines += _result_lines(summaries, push, speed)
    report: dict[str, Any] = {"push": None if push is None else vars(push),
                              **({} if pol.is_3d else
                                 {"speed_change": None if speed is None else vars(speed)}),
                              "label": label, "t_end": t_end, "tick": tick, "dt": dt,
                              "fall_x": fall_x, **({"fall_y": fall_y} if pol.is_3d else {}),
                              "params": P.to_dict(), "results": summaries}
    if figures:
        lines += [f"  figure {f}" for f in kind.figures(results, out_dir)]
    if with_recoverability:
        rec = kind.recoverability(P, ctls, REC_PHASES, REC_DURATION, 3 * P.T_sd,
                                  sys.stderr.isatty(), tick=tick, dt=dt,
                                  **({} if pol.is_3d else {"fall_x": fall_x}))
        report["recoverability"] = {
            "push_duration_s": REC_DURATION, "onset_phase": REC_PHASES.tolist(),
            "directions": {k: list(v) if isinstance(v, tuple) else v
                           for k, v in kind.directions.items()},
            "largest_push_mps2": {c: {d: v.tolist() for d, v in by.items()}
                                  for c, by in rec.items()}}
        for c, by in rec.items():
            means = ", ".join(f"{d} {v.mean():.2f}" for d, v in by.items())
            lines.append(f"  {c:10s} largest {REC_DURATION:g} s push, mean over the step "
                         f"[m/s^2]: {means}")
        if figures:
            f = kind.recoverability_figure(REC_PHASES, rec, REC_DURATION,
                                           out_dir / "recoverability.png")
            lines.append(f"  figure {f}")
    (out_dir / "summary.json").write_text(json.dumps(report, indent=2))
    lines.append(f"  files in {out_dir}")
    return lines



def _warm_2d(ctl: Any) -> None:
    ctl(0.0, 0.5, 0.0, None)
    ctl(0.0, 0.5, 0.0, 0.9)
    ctl(0.0, 0.5, 10.0, None)  # t_elapsed past T_min: a phase table's face


def _warm_3d(ctl: Any) -> None:
    for stance in ("right", "left"):
        ctl(0.0, 0.5, 0.1, -0.2, 0.0, stance, None)
        ctl(0.0, 0.5, 0.1, -0.2, 10.0, stance, None)


@dataclass(frozen=True)
class _Kind:
    """The simulation's functions for one walker model."""

    model: str  # how the summary's first line names the model
    controller: Callable[..., Any]
    warm: Callable[[Any], None]
    simulate: Callable[..., Any]
    write: Callable[[Any, Path], None]
    figures: Callable[[Any, Path], list[Path]]
    recoverability: Callable[..., dict[str, dict[str, np.ndarray]]]
    directions: dict[str, Any]
    recoverability_figure: Callable[..., Path]


def _figures_2d(results: Any, out_dir: Path) -> list[Path]:
    from ._figures import simulation_figures

    return simulation_figures(results, out_dir)


def _figures_3d(results: Any, out_dir: Path) -> list[Path]:
    from ._figures import simulation_figures_3d

    return simulation_figures_3d(results, out_dir)


def _rec_figure_2d(*args: Any) -> Path:
    from ._figures import recoverability_figure

    return recoverability_figure(*args)


def _rec_figure_3d(*args: Any) -> Path:
    from ._figures import recoverability_figure_3d

    return recoverability_figure_3d(*args)


_KIND_2D = _Kind("", make_controller, _warm_2d, simulate, _write, _figures_2d,
                 recoverability_table, REC_DIRECTIONS, _rec_figure_2d)
_KIND_3D = _Kind("3-D (both planes, stance alternating), ", make_controller_3d, _warm_3d,
                 simulate_3d, _write_3d, _figures_3d, recoverability_table_3d,
                 REC_DIRECTIONS_3D, _rec_figure_3d)
