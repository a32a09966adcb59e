"""Parameters of the Linear Inverted Pendulum step-timing problem.

Pure numerics: no I/O. The conventions are derived in ``docs/paper.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Self

import numpy as np

from .._errors import ParameterError

__all__ = ["PARAM_FIELDS", "PARAM_FIELDS_3D", "LipParams", "LipParams3D"]

_WEIGHT_FIELDS = ("W1", "W2", "Q")
_SCALAR_FIELDS = ("z_c", "g", "T_sd", "v_d", "T_min", "T_max", "L_max")
#: The constructor's fields, in the order of the docs and of ``to_dict``.
PARAM_FIELDS = _SCALAR_FIELDS + _WEIGHT_FIELDS + ("mu",)
_SCALAR_FIELDS_Y = ("w_d", "Ly_min", "Ly_max", "v_y")
_WEIGHT_FIELDS_Y = ("W1y", "W2y", "Qy")
#: :class:`LipParams3D`'s fields: those of :class:`LipParams`, then the lateral ones.
PARAM_FIELDS_3D = PARAM_FIELDS + _SCALAR_FIELDS_Y + _WEIGHT_FIELDS_Y


def _as_weight(name: str, value: Any) -> tuple[float, float]:
    try:
        pair = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ParameterError(
            name, f"{name} must be a pair of numbers (w_x, w_xdot), got {value!r}"
        ) from None
    if len(pair) != 2:
        raise ParameterError(
            name, f"{name} must have exactly 2 entries (w_x, w_xdot), got {len(pair)}")
    if not all(math.isfinite(v) for v in pair):
        raise ParameterError(name, f"{name} must be finite, got {pair}")
    if any(v < 0 for v in pair):
        raise ParameterError(name, f"{name} must be non-negative, got {pair}")
    if all(v == 0 for v in pair):
        raise ParameterError(name, f"{name} must not be all zero, got {pair}")
    return (pair[0], pair[1])


def _as_number(name: str, raw: Any) -> float:
    """A finite number as float, or a :class:`ParameterError` naming ``name``."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float, np.floating, np.integer)):
        raise ParameterError(name, f"{name} must be a number, got {raw!r}")
    value = float(raw)
    if not math.isfinite(value):
        raise ParameterError(name, f"{name} must be finite, got {value}")
    return value


def _as_mu(raw: Any) -> float:
    """The friction coefficient as float: a number > 0, ``inf`` allowed."""
    if isinstance(raw, bool) or not isinstance(raw, (int, float, np.floating, np.integer)):
        raise ParameterError("mu", f"mu must be a number > 0 (inf: no friction cone), got {raw!r}")
    value = float(raw)
    if not value > 0:  # NaN too
        raise ParameterError("mu", f"mu must be > 0 (inf: no friction cone), got {value}")
    return value


@dataclass(frozen=True)
class LipParams:
    r"""Robot and gait parameters of the step-timing problem (immutable).

    The defaults are the paper's setup (Hu et al. 2018, Sec. IV).

    Parameters
    ----------
    z_c : float
        CoM height [m]; :math:`T_c = \sqrt{z_c / g}`.
    g : float
        Gravity [m/s^2].
    T_sd : float
        Desired step duration [s].
    v_d : float
        Desired CoM velocity at the end of a step [m/s] (the paper's
        :math:`\dot x_d`).
    T_min, T_max : float
        Bounds on the step durations [s]: :math:`T_{min} \le T_{s1} \le
        T_{max}` and :math:`\max(T_{min} - T_{elap}, 0) \le T_{s0} \le T_{max}`.
        ``T_min == T_max`` (a fixed step duration) is allowed.
    L_max : float
        Bound on the next foothold relative to the CoM, :math:`|p| \le
        L_{max}` [m].
    W1, W2 : pair of float
        Diagonal weights :math:`(w_x, w_{\dot x})` of the end-of-step error of
        the current and of the next step, in 1/m^2 and s^2/m^2.
    Q : pair of float or None
        Weights of the least-squares foothold of the sequential approach
        (paper eq. p_ls); ``None`` means ``Q = W2``.
    mu : float
        The floor's friction coefficient (dimensionless), ``> 0``; ``inf``
        (the default) has no friction cone. The LIP's ground force is
        :math:`m g (c - p) / z_c`, so it stays inside the cone while the CoM
        stays within :math:`\mu z_c` of the stance foot: every solver then
        keeps :math:`|c - p| \le \mu z_c` over the rest of the current step
        and the whole next step (docs/solvers.md, "The friction cone").

    Attributes
    ----------
    T_c : float
        Pendulum time constant :math:`\sqrt{z_c/g}` [s].
    x_d : tuple of float
        Desired end-of-step state
        :math:`(T_c \tanh(T_{sd} / 2T_c)\, v_d,\; v_d)` [m, m/s] (paper eq. Xd).
    """

    z_c: float = 1.0
    g: float = 9.81
    T_sd: float = 0.8
    v_d: float = 1.0
    T_min: float = 0.6
    T_max: float = 2.0
    L_max: float = 0.5
    W1: tuple[float, float] = (1.0, 1.0)
    W2: tuple[float, float] = (1.0, 1.0)
    Q: tuple[float, float] | None = None
    mu: float = math.inf
    T_c: float = field(init=False, repr=False, compare=False)
    x_d: tuple[float, float] = field(init=False, repr=False, compare=False)
    FIELDS: ClassVar[tuple[str, ...]] = PARAM_FIELDS
    _WEIGHTS: ClassVar[tuple[str, ...]] = _WEIGHT_FIELDS

    def __post_init__(self) -> None:
        for name in _SCALAR_FIELDS:
            object.__setattr__(self, name, _as_number(name, getattr(self, name)))
        object.__setattr__(self, "mu", _as_mu(self.mu))
        for name, rule in (
            ("z_c", self.z_c > 0),
            ("g", self.g > 0),
            ("T_sd", self.T_sd > 0),
            ("T_min", self.T_min > 0),
            ("L_max", self.L_max > 0),
        ):
            if not rule:
                raise ParameterError(name, f"{name} must be > 0, got {getattr(self, name)}")
        if self.T_min > self.T_max:
            raise ParameterError(
                "T_min", f"T_min must be <= T_max, got T_min={self.T_min} > T_max={self.T_max}"
            )
        for name in _WEIGHT_FIELDS:
            raw = getattr(self, name)
            if name == "Q" and raw is None:
                continue
            object.__setattr__(self, name, _as_weight(name, raw))
        T_c = math.sqrt(self.z_c / self.g)
        object.__setattr__(self, "T_c", T_c)
        object.__setattr__(
            self, "x_d", (T_c * math.tanh(self.T_sd / (2.0 * T_c)) * self.v_d, self.v_d)
        )

    @property
    def Q_eff(self) -> tuple[float, float]:
        """The foothold weights actually used: ``Q``, or ``W2`` when ``Q`` is None."""
        return self.W2 if self.Q is None else self.Q

    @property
    def foothold_bounds(self) -> tuple[float, float]:
        """The sagittal foothold's bounds relative to the CoM at touchdown,
        :math:`(-L_{max}, L_{max})` [m]: the box every solver, the flag rule
        and the C library read (a constraint that moves a bound is written
        here)."""
        return (-self.L_max, self.L_max)

    @property
    def cone_radius(self) -> float:
        r"""How far the CoM may be from the stance foot before the LIP's ground
        force leaves the friction cone, :math:`\mu z_c` [m]; ``inf`` without
        friction."""
        return self.mu * self.z_c

    def replace(self, **changes: Any) -> Self:
        """These parameters with some fields changed (``name=value``), checked
        as the constructor checks them: the parameters of a command axis'
        node, or of a query's command."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """The constructor's fields as plain JSON/TOML-compatible values."""
        out: dict[str, Any] = {name: getattr(self, name) for name in _SCALAR_FIELDS}
        out["W1"] = list(self.W1)
        out["W2"] = list(self.W2)
        out["Q"] = None if self.Q is None else list(self.Q)
        # mu only when finite: JSON and TOML have no inf, and a table built
        # without friction keeps the metadata, and so the hash, it had
        if math.isfinite(self.mu):
            out["mu"] = self.mu
        return out

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        """Inverse of :meth:`to_dict`; unknown keys are a :class:`ParameterError`."""
        unknown = sorted(set(data) - set(cls.FIELDS))
        if unknown:
            raise ParameterError(
                unknown[0], f"unknown parameter(s) {unknown}; allowed: {list(cls.FIELDS)}"
            )
        kwargs = dict(data)
        for name in cls._WEIGHTS:
            if kwargs.get(name) is not None:
                kwargs[name] = tuple(kwargs[name])
        return cls(**kwargs)

    def as_array(self) -> np.ndarray:
        """Packed float64 vector that the compiled kernels take (a fresh copy;
        packed once, since a scalar solve at 1 kHz should not pay for it).

        Layout: see :meth:`_pack`.
        """
        packed: np.ndarray | None = self.__dict__.get("_packed")
        if packed is None:
            packed = self._pack()
            object.__setattr__(self, "_packed", packed)
        return packed.copy()

    def _pack(self) -> np.ndarray:
        """The packed vector of :meth:`as_array`.

        Layout: ``[T_c, x_d, v_d, T_min, T_max, p_hi, W1x, W1v, W2x, W2v, Qx, Qv,
        T_sd, p_lo, mu z_c]`` with ``(p_lo, p_hi)`` = :attr:`foothold_bounds`
        and ``mu z_c`` = :attr:`cone_radius` (``lutgen.solvers._lip.PARAM_LAYOUT``).
        """
        p_lo, p_hi = self.foothold_bounds
        q = self.Q_eff
        return np.array(
            [
                self.T_c,
                self.x_d[0],
                self.x_d[1],
                self.T_min,
                self.T_max,
                p_hi,
                self.W1[0],
                self.W1[1],
                self.W2[0],
                self.W2[1],
                q[0],
                q[1],
                self.T_sd,
                p_lo,
                self.cone_radius,
            ],
            dtype=np.float64,
        )


@dataclass(frozen=True)
class LipParams3D(LipParams):
    r"""Parameters of the 3-D problem: the sagittal plane of :class:`LipParams`
    and the lateral plane, with one step timing for both (immutable).

    Parameters
    ----------
    (every :class:`LipParams` field, the sagittal plane), and:
    w_d : float
        Desired step width [m]: the mean lateral distance between the feet of
        the periodic gait.
    v_y : float
        Desired lateral speed [m/s], positive to the left: the periodic gait's
        mean lateral CoM velocity (each step moves the feet ``v_y T_sd``
        sideways; docs/solvers.md derives the targets). 0 walks straight.
    Ly_min, Ly_max : float
        Bounds of the lateral foothold :math:`L_{y,min} \le p_y \le L_{y,max}`
        [m]: the swing foot relative to the CoM at touchdown, on its own side
        (positive to the left for a right stance; mirrored for a left one).
    W1y, W2y : pair of float
        Diagonal weights of the lateral end-of-step errors of the current and
        of the next step, in 1/m^2 and s^2/m^2.
    Qy : pair of float or None
        Weights of the sequential lateral least-squares foothold; ``None``
        means ``Qy = W2y``.

    Attributes
    ----------
    y_R : tuple of float
        The end of a right-stance step of the periodic gait, relative to the
        right foot [m, m/s]:
        :math:`y_R = (w_d/2 + u/2,\; w_d/(2T_c) \tanh(T_{sd}/2T_c) + u/(2T_c)
        \coth(T_{sd}/2T_c))` with :math:`u = v_y T_{sd}`.
    y_L : tuple of float
        The end of the next (left-stance) step, relative to the left foot
        [m, m/s]: :math:`y_L = (-w_d/2 + u/2,\; -w_d/(2T_c) \tanh(T_{sd}/2T_c)
        + u/(2T_c) \coth(T_{sd}/2T_c))`; :math:`-y_R` when ``v_y = 0``.
        A left stance is the mirror image with ``v_y`` negated
        (:meth:`mirrored`).
    """

    w_d: float = 0.2
    Ly_min: float = 0.0
    Ly_max: float = 0.4
    W1y: tuple[float, float] = (1.0, 1.0)
    W2y: tuple[float, float] = (1.0, 1.0)
    Qy: tuple[float, float] | None = None
    v_y: float = 0.0
    y_R: tuple[float, float] = field(init=False, repr=False, compare=False)
    y_L: tuple[float, float] = field(init=False, repr=False, compare=False)
    FIELDS: ClassVar[tuple[str, ...]] = PARAM_FIELDS_3D
    _WEIGHTS: ClassVar[tuple[str, ...]] = _WEIGHT_FIELDS + _WEIGHT_FIELDS_Y

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in _SCALAR_FIELDS_Y:
            object.__setattr__(self, name, _as_number(name, getattr(self, name)))
        if self.w_d < 0:
            raise ParameterError("w_d", f"w_d must be >= 0, got {self.w_d}")
        if not self.Ly_min < self.Ly_max:
            raise ParameterError("Ly_min", f"Ly_min must be < Ly_max, got Ly_min={self.Ly_min} "
                                 f">= Ly_max={self.Ly_max}")
        for name in _WEIGHT_FIELDS_Y:
            raw = getattr(self, name)
            if name == "Qy" and raw is None:
                continue
            object.__setattr__(self, name, _as_weight(name, raw))
        T_c = self.T_c
        th = math.tanh(self.T_sd / (2.0 * T_c))
        # the symmetric gait's swing and the drift's one-step orbit, added:
        # a drift of 0 adds +0.0, so v_y = 0 keeps y_R's bits and y_L = -y_R
        sway = (0.5 * self.w_d, self.w_d / (2.0 * T_c) * th)
        u = self.v_y * self.T_sd
        drift = (0.5 * u, u / (2.0 * T_c) / th)
        object.__setattr__(self, "y_R", (sway[0] + drift[0], sway[1] + drift[1]))
        object.__setattr__(self, "y_L", (-sway[0] + drift[0], -sway[1] + drift[1]))

    def mirrored(self) -> Self:
        """These parameters seen from a left stance in its mirror frame (``y``
        negated): ``v_y`` negated; ``self`` itself when ``v_y == 0``, the
        gait's own mirror image."""
        return self if self.v_y == 0.0 else self.replace(v_y=-self.v_y)

    @property
    def Qy_eff(self) -> tuple[float, float]:
        """The lateral foothold weights actually used: ``Qy``, or ``W2y``."""
        return self.W2y if self.Qy is None else self.Qy

    @property
    def sagittal(self) -> LipParams:
        """The sagittal plane alone, as a :class:`LipParams`."""
        return LipParams.from_dict(LipParams.to_dict(self))

    def to_dict(self) -> dict[str, Any]:
        out = super().to_dict()
        # v_y only when it is not 0 (its default): a straight gait's tables
        # keep the metadata, and so the hash, they were written with
        out.update({name: getattr(self, name) for name in _SCALAR_FIELDS_Y
                    if name != "v_y" or self.v_y != 0.0})
        out["W1y"] = list(self.W1y)
        out["W2y"] = list(self.W2y)
        out["Qy"] = None if self.Qy is None else list(self.Qy)
        return out

    def _pack(self) -> np.ndarray:
        """Packed float64 vector of the 3-D kernels: :meth:`LipParams._pack`,
        then ``[y_R, ydot_R, Ly_min, Ly_max, W1y_y, W1y_v, W2y_y, W2y_v, Qy_y,
        Qy_v, y_L, ydot_L, w_d, v_y]`` (a right stance's; a left stance packs
        :meth:`mirrored`)."""
        qy = self.Qy_eff
        return np.concatenate([super()._pack(), np.array(
            [self.y_R[0], self.y_R[1], self.Ly_min, self.Ly_max, self.W1y[0], self.W1y[1],
             self.W2y[0], self.W2y[1], qy[0], qy[1], self.y_L[0], self.y_L[1], self.w_d,
             self.v_y], dtype=np.float64)])
