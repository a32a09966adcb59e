r"""The push the plan is told of: an estimate of the horizontal force still
acting on the CoM.

The robot's momentum changes by the forces on it: gravity, the floor's
contact forces (what force sensors in the feet measure) and anything else.
So the measured CoM acceleration (the CoM velocity's difference over a
control tick) less the floor's horizontal force over that tick divided by
the mass is the rest of the horizontal force per unit mass, one tick late:
the push, and nothing of the whole-body layer's tracking error (the
acceleration it asked for is not in it). Above ``threshold`` it is a push;
its remaining duration is the prior ``duration`` less the time since it
was first seen (docs/robot.md, "A plan that knows the push").
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lutgen import InputError, Push

__all__ = ["PUSH_THRESHOLD", "PushEstimate", "check_prior", "floor_force"]

#: [m/s^2] the unexplained acceleration that is a push: above the G1's
#: residual in walks that do not fall (below 0.1 m/s^2 unpushed, below 1
#: after a push; the implicit integrator's), below the random-push
#: benchmark's least force (3.6 m/s^2 on the G1).
PUSH_THRESHOLD = 1.5


def floor_force(m: Any, d: Any, is_floor: Any) -> np.ndarray:
    """The floor's horizontal force on the robot now [N], world frame: its
    contacts' forces (``mujoco.mj_contactForce``, in each contact's frame,
    on ``geom2`` from ``geom1``), robot on floor only."""
    import mujoco

    out = np.zeros(3)
    f6 = np.zeros(6)
    for i in range(d.ncon):
        c = d.contact[i]
        g1, g2 = is_floor(c.geom1), is_floor(c.geom2)
        if g1 == g2:  # the robot on itself, or nothing of it
            continue
        mujoco.mj_contactForce(m, d, i, f6)
        f = c.frame.reshape(3, 3).T @ f6[:3]
        out += f if g1 else -f
    return out[:2]


def check_prior(duration: Any) -> None:
    """Refuse a prior push duration that is not a number in (0, 1] s."""
    if not (isinstance(duration, (int, float)) and math.isfinite(duration)
            and 0 < duration <= 1.0):
        raise InputError(f"the push model's duration must be in (0, 1] s, got {duration!r}")


class PushEstimate:
    """The force per unit mass a push applies, and how long it lasts yet.

    Parameters
    ----------
    dt : float
        The control period [s].
    duration : float
        The prior: how long a push lasts from when it is first seen [s].
    mass : float
        The robot's [kg].
    threshold : float
        [m/s^2], see :data:`PUSH_THRESHOLD`.

    Attributes
    ----------
    a : ndarray, shape (2,)
        The last tick's unexplained acceleration, world frame [m/s^2].
    onset : float or None
        When the push in progress was first seen [s]; None: no push.
    """

    def __init__(self, dt: float, duration: float, mass: float = 1.0,
                 threshold: float = PUSH_THRESHOLD) -> None:
        check_prior(duration)
        self.dt, self.duration, self.mass, self.threshold = dt, float(duration), mass, threshold
        self.a = np.zeros(2)
        self.onset: float | None = None
        self._v_prev: np.ndarray | None = None
        self._force = np.zeros(2)
        self._n = 0

    def felt(self, force: np.ndarray) -> None:
        """The floor's horizontal force on the robot over one physics step
        [N] (:func:`floor_force` after it): averaged over the tick's."""
        self._force = self._force + force
        self._n += 1

    def update(self, t: float, v: np.ndarray) -> None:
        """Take the CoM velocity ``v`` [m/s] measured at ``t`` [s], after the
        tick whose floor forces :meth:`felt` was given."""
        vh = np.array(v[:2], dtype=float)
        if self._v_prev is not None and self._n:
            self.a = (vh - self._v_prev) / self.dt - self._force / (self._n * self.mass)
            if math.hypot(*self.a) > self.threshold:
                if self.onset is None:
                    self.onset = t - self.dt  # it acted over the last tick
            else:
                self.onset = None
        self._v_prev = vh
        self._force = np.zeros(2)
        self._n = 0

    def push(self, t: float, R: np.ndarray) -> Push | None:
        """The push in the plan's frame (``R``: its rotation from the
        world's), or None when there is none."""
        if self.onset is None:
            return None
        a = R[:2, :2].T @ self.a
        return Push(float(a[0]), float(a[1]), self.remaining(t))

    def remaining(self, t: float) -> float:
        """How long the push seen lasts yet at ``t`` [s] by the prior (0
        past it; nan with no push)."""
        if self.onset is None:
            return math.nan
        return max(self.duration - (t - self.onset), 0.0)
