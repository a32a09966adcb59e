"""Analysis that uses a :class:`lutserve.Policy`, not serving: push-recovery
simulation on the LIP (planar and 3-D), accuracy against the live optimum,
a MuJoCo robot walking with the plan, and their figures.

Importing it loads neither MuJoCo nor matplotlib; they are imported by the
calls that need them (the ``robot`` extra brings MuJoCo).
"""

from ._evaluate import PolicyScore, evaluate
from ._simulate import (
    PRESETS,
    SPEED_PRESETS,
    Push,
    SimResult,
    SpeedChange,
    WalkResult,
    make_controller,
    max_survivable_push,
    simulate,
)
from ._simulate3d import (
    PRESETS_3D,
    Push3D,
    SimResult3D,
    make_controller_3d,
    max_survivable_push_3d,
    simulate_3d,
)
from .robot import (
    PUSH_DIRECTIONS,
    RobotCommand,
    RobotError,
    RobotPush,
    RobotRun,
    RobotSpec,
    load_robot,
    parse_command,
    push_survival,
    robot_names,
    simulate_robot,
    write_gif,
)

__all__ = [
    "PRESETS",
    "PRESETS_3D",
    "PUSH_DIRECTIONS",
    "SPEED_PRESETS",
    "PolicyScore",
    "Push",
    "Push3D",
    "RobotCommand",
    "RobotError",
    "RobotPush",
    "RobotRun",
    "RobotSpec",
    "SimResult",
    "SimResult3D",
    "SpeedChange",
    "WalkResult",
    "evaluate",
    "load_robot",
    "make_controller",
    "make_controller_3d",
    "max_survivable_push",
    "max_survivable_push_3d",
    "parse_command",
    "push_survival",
    "robot_names",
    "simulate",
    "simulate_3d",
    "simulate_robot",
    "write_gif",
]
