r"""The floor a robot walks on: its friction, and strips of other friction.

MuJoCo takes a contact's friction from the geom of higher ``priority`` (the
larger of the two at equal priority), so a floor of friction ``mu`` is
given the scene's highest priority plus one: then ``mu`` is what its
contacts get, whatever the feet's geoms say. A strip (``--patch``) cannot be
laid on the scene's plane, whose contacts would go on beside it; instead
the plane stops colliding (it is still drawn, 1 mm lower) and the floor is
laid as boxes whose tops are where the plane was, one per strip and one per stretch between
them, each with its friction. They are not the robot's, so the stance
detection takes them for floor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from lutgen import InputError

from ._parse import option_floats

__all__ = ["Floor", "FloorPatch", "parse_patch"]

#: The boxes' half-extent along the floor [m] and half-thickness [m].
_REACH = 100.0
_HALF_THICK = 0.05
#: How far under the floor the scene's plane is drawn once boxes replace it [m].
_SINK = 0.001


@dataclass(frozen=True)
class FloorPatch:
    """A strip across the floor from ``x0`` to ``x1`` [m] (world x, within
    +-100 m) with sliding friction ``mu`` (> 0)."""

    x0: float
    x1: float
    mu: float

    def __post_init__(self) -> None:
        shown = f"--patch {self.x0:g},{self.x1:g},{self.mu:g}"
        if not self.x0 < self.x1:
            raise InputError(f"{shown}: X0 must be below X1 [m]")
        if not -_REACH < self.x0 < self.x1 < _REACH:
            raise InputError(f"{shown}: a strip lies within +-{_REACH:g} m of the origin")
        if not (math.isfinite(self.mu) and self.mu > 0):
            raise InputError(f"{shown}: its friction MU must be > 0")


def parse_patch(text: str) -> FloorPatch:
    """``X0,X1,MU`` [m, m, -] (``lutserve robot --patch``)."""
    return FloorPatch(*option_floats(text, "--patch", "X0,X1,MU", "m, m, friction"))


@dataclass(frozen=True)
class Floor:
    """What the robot walks on.

    Parameters
    ----------
    friction : float or None
        The floor's sliding friction; None: the scene's.
    patches : tuple of FloorPatch
        Strips of their own friction, apart from one another (they may
        touch).
    """

    friction: float | None = None
    patches: tuple[FloorPatch, ...] = ()

    def __post_init__(self) -> None:
        f = self.friction
        if f is not None and not (isinstance(f, (int, float)) and math.isfinite(f) and f > 0):
            raise InputError(f"the floor's friction must be a finite number > 0, got {f!r}")
        if not all(isinstance(p, FloorPatch) for p in self.patches):
            raise InputError("patches must be FloorPatch (lutserve.sim.robot.parse_patch)")
        ps = sorted(self.patches, key=lambda p: p.x0)  # each checked itself (FloorPatch)
        for a, b in zip(ps, ps[1:], strict=False):
            if b.x0 < a.x1:
                raise InputError(f"--patch {a.x0:g},{a.x1:g},{a.mu:g} and {b.x0:g},{b.x1:g},"
                                 f"{b.mu:g} overlap; lay them apart")
        object.__setattr__(self, "patches", tuple(ps))

    @property
    def is_scene(self) -> bool:
        """The scene's own floor: nothing to change."""
        return self.friction is None and not self.patches

    def mu_at(self, x: float, base: float) -> float:
        """The sliding friction at world ``x`` [m]: a strip's, or ``base``
        (the floor's) between them."""
        for p in self.patches:
            if p.x0 <= x < p.x1:
                return p.mu
        return base

    def lay(self, spec: Any, floor_name: str | None) -> float:
        """Change a scene's :class:`mujoco.MjSpec` in place to this floor and
        return the floor's own friction (between the strips). ``floor_name``:
        the floor geom (the robot file's ``[model].floor``); None: every
        colliding geom of the world body."""
        geoms = [g for g in spec.worldbody.geoms
                 if (g.name == floor_name if floor_name else (g.contype or g.conaffinity))]
        if not geoms:
            raise InputError("the scene has no floor geom to change (a colliding geom of the "
                             "world body)")
        top = max(int(g.priority) for g in spec.geoms) + 1
        base = float(self.friction if self.friction is not None else geoms[0].friction[0])
        for g in geoms:
            g.friction = [base, g.friction[1], g.friction[2]]
            g.priority = top
        if not self.patches:
            return base
        import mujoco

        g0 = geoms[0]
        z, rest = float(g0.pos[2]), (g0.friction[1], g0.friction[2])
        kind = (int(g0.contype), int(g0.conaffinity), int(g0.condim))
        for g in geoms:
            g.contype = g.conaffinity = 0
            # drawn 1 mm under the boxes' tops, which would flicker through it
            g.pos = [g.pos[0], g.pos[1], g.pos[2] - _SINK]
        edges = [-_REACH]
        stretches: list[tuple[float, float, float, bool]] = []
        for p in self.patches:
            if p.x0 > edges[-1]:
                stretches.append((edges[-1], p.x0, base, False))
            stretches.append((p.x0, p.x1, p.mu, True))
            edges.append(p.x1)
        stretches.append((edges[-1], _REACH, base, False))
        for a, b, mu, strip in stretches:
            box = spec.worldbody.add_geom()
            box.type = mujoco.mjtGeom.mjGEOM_BOX
            box.size = [(b - a) / 2.0, _REACH, _HALF_THICK]
            box.pos = [(a + b) / 2.0, 0.0, z - _HALF_THICK]
            box.friction = [mu, *rest]
            box.priority = top
            box.contype, box.conaffinity, box.condim = kind
            # a strip shows blue; between them the scene's floor shows through
            box.rgba = [0.45, 0.65, 0.95, 1.0] if strip else [0.0, 0.0, 0.0, 0.0]
        return base
