r"""The push the plan is told of: an estimate of the horizontal force still
acting on the CoM.

The whole-body layer asks for the LIP's CoM acceleration over the stance
foot each tick. A force it does not know of adds :math:`f / m` to the
acceleration the physics gives, so the measured acceleration (the CoM
velocity's difference over a tick) less the one asked for the tick before
is the force per unit mass, one tick late. Unpushed, the difference is the
QP's tracking error: below 2 m/s^2 on the G1 but in the ticks just after a
touchdown (the impact, and the pivot the acceleration is asked about
moving), which the estimate skips (:data:`BLANK_TICKS`). Two ticks' mean
above ``threshold`` is a push; its remaining duration is the prior
``duration`` less the time since it was first seen (docs/robot.md, "A plan
that knows the push").
"""

from __future__ import annotations

import math

import numpy as np

from lutgen import InputError, Push

__all__ = ["BLANK_TICKS", "PUSH_THRESHOLD", "PushEstimate"]

#: [m/s^2] the two-tick mean of the acceleration mismatch that is a push:
#: above the G1's unpushed tracking error (docs/robot.md), below the
#: random-push benchmark's least force (3.6 m/s^2 on the G1).
PUSH_THRESHOLD = 2.5

#: The control ticks after a touchdown whose mismatch is the impact's, not
#: a push's: the estimate keeps what it had before it (the G1's unpushed
#: walks cross the threshold up to two ticks after a touchdown).
BLANK_TICKS = 3


class PushEstimate:
    """The force per unit mass a push applies, and how long it lasts yet.

    Parameters
    ----------
    dt : float
        The control period [s].
    duration : float
        The prior: how long a push lasts from when it is first seen [s].
    threshold : float
        [m/s^2], see :data:`PUSH_THRESHOLD`.

    Attributes
    ----------
    a : ndarray, shape (2,)
        The last two ticks' mean mismatch, world frame [m/s^2].
    onset : float or None
        When the push in progress was first seen [s]; None: no push.
    """

    def __init__(self, dt: float, duration: float, threshold: float = PUSH_THRESHOLD) -> None:
        if not (isinstance(duration, (int, float)) and math.isfinite(duration)
                and 0 < duration <= 1.0):
            raise InputError(f"the push model's duration must be in (0, 1] s, got {duration!r}")
        self.dt, self.duration, self.threshold = dt, float(duration), threshold
        self.a = np.zeros(2)
        self.onset: float | None = None
        self._v_prev: np.ndarray | None = None
        self._asked: np.ndarray | None = None
        self._last: np.ndarray | None = np.zeros(2)
        self._blank = 0

    def update(self, t: float, v: np.ndarray) -> None:
        """Take the CoM velocity ``v`` [m/s] measured at ``t`` [s] (after the
        tick whose acceleration :meth:`asked` recorded)."""
        vh = np.array(v[:2], dtype=float)
        if self._blank > 0:
            self._blank -= 1
        elif self._v_prev is not None and self._asked is not None:
            e = (vh - self._v_prev) / self.dt - self._asked
            # the first tick after a touchdown's skipped ticks has no mean yet
            self.a = e if self._last is None else 0.5 * (e + self._last)
            self._last = e
            if math.hypot(*self.a) > self.threshold:
                if self.onset is None:
                    self.onset = t - self.dt  # it acted over the last tick
            else:
                self.onset = None
        self._v_prev = vh

    def touched(self) -> None:
        """A foot has landed: skip the next :data:`BLANK_TICKS` ticks (a push
        seen before them goes on, by its first onset)."""
        self._blank = BLANK_TICKS
        self._last = None

    def asked(self, a: np.ndarray) -> None:
        """The horizontal CoM acceleration the whole-body layer is asked for
        this tick [m/s^2], world."""
        self._asked = np.array(a[:2], dtype=float)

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
