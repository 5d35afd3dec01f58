"""A scripted grasp-and-lift directly on the physics (no bridge, no policy): tests, benchmarks, scale files.

The closed-loop demo drives the sim through the policy bridge; this is the open-loop reference
episode: approach above the object, descend, close, lift, each segment a straight joint-space
interpolation between IK solutions (Pinocchio on the rig's URDF). ``on_step`` sees every physics
step, so a caller can sample the pads at its own rate.

Example::

    sim = SimRig.from_rig_file(default_rig_file())
    result = run_grasp_and_lift(sim)
    result.lifted, result.peak_forces.max()
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from vt_overlay.geometry import pose_matrix
from vt_overlay.kinematics import RobotModel
from vt_sim.config import GRIPPER_JOINT
from vt_sim.errors import SimModelError
from vt_sim.ik import IkSolver
from vt_sim.model import SimRig

#: Tool pointing straight down (link_eef z = -world z), fingers closing along world y.
DOWN_RPY = (math.pi, 0.0, 0.0)


@dataclasses.dataclass(frozen=True)
class Segment:
    """Move the tool (``link_eef``) to ``xyz`` above the object's start and the gripper to ``drive``.

    :param name: phase name (``approach``, ``descend``, ``close``, ``lift``, ...).
    :param offset: tool position relative to the object's start centre, metres, base frame.
    :param drive: drive_joint target at the end of the segment, radians.
    :param duration_s: seconds of sim time (the last 20 % holds the end targets).
    """

    name: str
    offset: tuple[float, float, float]
    drive: float
    duration_s: float


#: The pads' centres are ~0.15 m from link_eef along its z: a tool 0.15 m above the box centre
#: puts them level with it.
GRASP_HEIGHT = 0.15
DEFAULT_SEGMENTS = (
    Segment('approach', (0.0, 0.0, GRASP_HEIGHT + 0.12), 0.0, 1.5),
    Segment('descend', (0.0, 0.0, GRASP_HEIGHT), 0.0, 1.2),
    Segment('close', (0.0, 0.0, GRASP_HEIGHT), 0.85, 0.8),
    Segment('lift', (0.0, 0.0, GRASP_HEIGHT + 0.15), 0.85, 1.5),
    Segment('hold', (0.0, 0.0, GRASP_HEIGHT + 0.15), 0.85, 0.5),
)


@dataclasses.dataclass(frozen=True)
class EpisodeResult:
    """:param lifted: the object ended more than 5 cm above the table.
    :param object_height: metres above the table at the end.
    :param peak_forces: ``(P, N, 3)`` largest |kernel-weighted force| per channel over the episode (N).
    :param phase_end_times: sim time at the end of each segment, seconds.
    """

    lifted: bool
    object_height: float
    peak_forces: np.ndarray
    phase_end_times: dict[str, float]


def run_grasp_and_lift(sim: SimRig, segments: tuple[Segment, ...] = DEFAULT_SEGMENTS,
                       on_step: Callable[[SimRig, str], None] | None = None,
                       readings: Callable[[], np.ndarray] | None = None) -> EpisodeResult:
    """Play ``segments`` on ``sim`` from its current state; see the module docstring.

    :param on_step: called after every physics step with the sim and the phase name.
    :param readings: returns ``(P, N, 3)`` forces; sampled every 10 steps for ``peak_forces``.
    :raises SimModelError: when a waypoint is out of the arm's reach (IK does not converge).
    """
    robot = RobotModel.from_file(sim.rig.robot.urdf)  # type: ignore[arg-type]
    ik = IkSolver(robot, 'link_eef')
    start = sim.object_pose()[:3, 3].copy()
    peak = np.zeros((len(sim.pad_names), sim.rig.sensor.taxels_per_pad, 3))
    ends: dict[str, float] = {}
    for segment in segments:
        target = pose_matrix(start + np.asarray(segment.offset), DOWN_RPY)
        seed = ik.arm_seed(sim.arm_target(), sim.joint_positions()[GRIPPER_JOINT])
        solution = ik.solve(target, seed)
        if not solution.converged():
            raise SimModelError(f'scripted segment {segment.name!r}: tool pose {target[:3, 3]} is out of reach '
                                f'({solution.position_error * 1000:.1f} mm left)')
        q0, g0 = sim.arm_target(), sim.gripper_target()
        steps = max(1, int(round(segment.duration_s / sim.config.timestep)))
        moving = max(1, int(0.8 * steps))
        for i in range(steps):
            a = min(1.0, (i + 1) / moving)
            a = 0.5 - 0.5 * math.cos(math.pi * a)  # smooth start and stop
            sim.set_arm_target(q0 + a * (solution.q - q0))
            sim.set_gripper_target(g0 + a * (segment.drive - g0))
            sim.step()
            if on_step is not None:
                on_step(sim, segment.name)
            if readings is not None and i % 10 == 0:
                peak = np.maximum(peak, np.abs(readings()))
        ends[segment.name] = sim.time
    height = sim.object_height()
    return EpisodeResult(height > 0.05, height, peak, ends)
