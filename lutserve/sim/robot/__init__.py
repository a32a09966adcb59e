"""A multibody robot in MuJoCo walking with a step-timing plan.

Layers, each a module: the robot file (``_spec``), what is read from the
model itself (``_model``), the floor it walks on (``_floor``), the
whole-body QP (``_wholebody``), the commands that steer a walk
(``_command``), the gait the loop ticks (``_gait``), the loop and push
survival (``_walk``), frames (``_video``), and
``robot-init``, which writes a robot file from a model (``_init``).
"""

from ._command import RobotCommand, Steering, gait_speed_limit, parse_command, v_d_for
from ._floor import Floor, FloorPatch, parse_patch
from ._gait import CONTROLLERS
from ._init import RobotInit, robot_init
from ._spec import RobotError, RobotSpec, check_table, load_robot, robot_names
from ._video import write_gif
from ._walk import PUSH_DIRECTIONS, RobotPush, RobotRun, parse_push, push_survival, simulate_robot

__all__ = ["CONTROLLERS", "PUSH_DIRECTIONS", "Floor", "FloorPatch", "RobotCommand", "RobotError",
           "RobotInit", "RobotPush", "RobotRun", "RobotSpec", "Steering", "check_table",
           "gait_speed_limit", "load_robot", "parse_command", "parse_patch", "parse_push",
           "push_survival", "robot_init", "robot_names", "simulate_robot", "v_d_for", "write_gif"]
