r"""A push the plan knows: a horizontal force that still acts on the CoM.

Pure numerics: no I/O. The model is derived in docs/solvers.md ("A push
that still acts"); in short, a constant horizontal force :math:`f` on the
LIP over its stance foot gives

.. math:: \ddot x = (x - p_0) / T_c^2 + a, \qquad a = f / m,

the LIP about a pivot moved by :math:`-a T_c^2`. If it acts for ``duration``
more seconds and the swing foot lands only after it has ended (``T_s0 >=
duration``), its whole effect on the plan is the state it leaves at its end,

.. math:: x(\tau) = (x + a T_c^2) \cosh(\tau/T_c) + T_c \dot x \sinh(\tau/T_c) - a T_c^2,
          \quad \dot x(\tau) = (x + a T_c^2) \sinh(\tau/T_c) / T_c + \dot x \cosh(\tau/T_c),

and from there the problem is the paper's, planned ``duration`` later
(``t_elapsed`` advanced by it). The solvers are exact for it because they
are exact for the paper's problem: ``solve_holistic_3d(..., push=)`` is
checked against a brute force that integrates the forced LIP itself
(``tests/test_push.py``).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any

from .._errors import InputError

__all__ = ["Push", "as_push"]


def _finite(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"Push.{name} must be a finite number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InputError(f"Push.{name} must be finite, got {out}")
    return out


@dataclass(frozen=True)
class Push:
    r"""A horizontal force per unit mass that acts on the CoM for a while
    longer (immutable).

    Parameters
    ----------
    a_x, a_y : float
        The force divided by the robot's mass [m/s^2], in the frame of the
        state it is given with: sagittal, and lateral positive to the left
        (a 2-D solve takes ``a_y = 0`` only).
    duration : float
        How much longer it acts from now [s], ``>= 0``; the plan's
        touchdown is no sooner (``T_s0 >= duration``).
    """

    a_x: float = 0.0
    a_y: float = 0.0
    duration: float = 0.0

    def __post_init__(self) -> None:
        for name in ("a_x", "a_y", "duration"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.duration < 0:
            raise InputError(f"Push.duration must be >= 0 [s], got {self.duration}")

    def ahead(self, x: float, xdot: float, a: float, T_c: float) -> tuple[float, float]:
        r"""One plane's ``(x, xdot)`` at the push's end under the forced LIP
        (module docstring), from ``(x, xdot)`` [m, m/s] with acceleration
        ``a`` [m/s^2] and pendulum time constant ``T_c`` [s]."""
        tau = self.duration
        if tau == 0.0:
            return x, xdot
        d = a * T_c * T_c
        C = math.cosh(tau / T_c)
        S = math.sinh(tau / T_c)
        return (x + d) * C + T_c * S * xdot - d, (x + d) * S / T_c + C * xdot

    def check(self, T_min: float, dims: int) -> None:
        """Refuse a push the model cannot plan for: one that lasts longer
        than the shortest step ``T_min`` (it would outlast the next step of
        a plan that lands at once), or a lateral one in 2-D."""
        if self.duration > T_min:
            raise InputError(f"Push.duration must be <= T_min = {T_min} s (the model's push "
                             f"ends within the next step), got {self.duration}")
        if dims == 2 and self.a_y != 0.0:
            raise InputError(f"a 2-D solve takes Push.a_y = 0 (it has no lateral plane), "
                             f"got {self.a_y}")

    def start(self, state: tuple[float, ...], T_c: float) -> tuple[float, ...]:
        """The state ``(x, xdot)`` or ``(x, xdot, y, ydot)`` at the push's
        end: :meth:`ahead` of each plane."""
        x = self.ahead(state[0], state[1], self.a_x, T_c)
        if len(state) == 4:
            return x + self.ahead(state[2], state[3], self.a_y, T_c)
        return x

    def elapsed(self, t_elapsed: float | None) -> float | None:
        """``t_elapsed`` at the push's end (None stays None: no lower bound
        but the push's own)."""
        return None if t_elapsed is None else float(t_elapsed) + self.duration


def as_push(push: Any, params: Any, dims: int) -> Push:
    """``push`` checked for a solve of ``dims`` (2 or 3) dimensions with
    these :class:`lutgen.LipParams`: a :class:`Push`, or an
    :class:`InputError`."""
    if not isinstance(push, Push):
        raise InputError(f"push must be a lutgen.Push, got {type(push).__name__}")
    push.check(params.T_min, dims)
    if math.isfinite(params.mu):
        raise InputError("a push with a friction cone (finite mu) is not modelled: plan "
                         "one or the other")
    return push
