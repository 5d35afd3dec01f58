"""The demo scene in one call: rig + URDF + object placement + a start pose given as a tool position.

The scripted policy server (``vt-policy serve-scripted``) ignores observations: it descends 12 cm,
closes, and lifts 12 cm. So the episode works only if the tool starts exactly that far above the
grasp pose of the object; :func:`build_scene` computes the start joints by IK from a tool position
(pointing down, fingers closing along the base y axis) instead of hard-coding joint angles.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from pathlib import Path

from vt_msgs_py.errors import ConfigError
from vt_overlay.geometry import pose_matrix
from vt_overlay.kinematics import RobotModel
from vt_overlay.rig import load_rig
from vt_sim.config import ObjectConfig, SimConfig
from vt_sim.errors import SimModelError
from vt_sim.ik import IkSolver
from vt_sim.model import SimRig
from vt_sim.paths import default_rig_file, workspace_root
from vt_sim.urdf_chain import load_urdf

#: Tool orientation of the scene's start pose: z down, fingers closing along the base y axis.
TOOL_DOWN_RPY = (math.pi, 0.0, 0.0)
#: Nominal arm joints that seed the start-pose IK (tool above the table, pointing down).
_SEED = (0.0, -0.27, 0.0, 1.1, 0.0, 1.36, 0.0)


def resolve_rig_file(path: str) -> Path:
    """The rig file for a ``rig`` parameter: empty = the default; relative = to the CWD, else the checkout.

    :raises ConfigError: naming the parameter when the file exists in neither place.
    """
    if not path:
        return default_rig_file()
    candidate = Path(path).expanduser()
    if candidate.is_absolute() or candidate.is_file():
        return candidate
    in_checkout = workspace_root() / candidate
    if in_checkout.is_file():
        return in_checkout
    raise ConfigError('vt_sim', 'rig', f'{path!r} is neither a file nor one relative to {workspace_root()}')


def build_scene(rig_file: str | Path = '', tool_frame: str = 'link_tcp',
                start_tool_xyz: Sequence[float] = (0.42, 0.0, 0.128),
                object_xy: Sequence[float] = (0.42, 0.0), config: SimConfig | None = None) -> tuple[SimRig, IkSolver]:
    """The rig with the object at ``object_xy`` and the arm at rest with ``tool_frame`` at ``start_tool_xyz``.

    :param start_tool_xyz: metres, base frame; the tool points down.
    :param object_xy: the object's centre on the table, metres, base frame.
    :return: the sim and the IK solver for ``tool_frame`` (for Cartesian commands).
    :raises SimModelError: when the start pose is out of reach.
    """
    rig = load_rig(resolve_rig_file(str(rig_file)))
    if rig.robot.urdf is None:
        raise SimModelError(f'{rig.source.name}: robot.urdf: the sim needs a URDF file, not a topic')
    robot = RobotModel.from_file(rig.robot.urdf)
    ik = IkSolver(robot, tool_frame, rig.robot.base_frame)
    start = ik.solve(pose_matrix(list(start_tool_xyz), TOOL_DOWN_RPY), ik.arm_seed(_SEED), max_iterations=300)
    if not start.converged():
        raise SimModelError(f'start_tool_xyz {list(start_tool_xyz)} m is out of reach of {tool_frame} '
                            f'({start.position_error * 1000:.1f} mm left)')
    base = config or SimConfig()
    scene = dataclasses.replace(base, home=tuple(float(v) for v in start.q),
                                object=dataclasses.replace(base.object or ObjectConfig(), xy=tuple(object_xy)))
    return SimRig(rig, load_urdf(rig.robot.urdf), scene), ik
