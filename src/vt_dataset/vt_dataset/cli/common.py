"""Options shared by the verbs that read recordings (export, accept, stats)."""

from __future__ import annotations

import argparse
import glob
import math
from pathlib import Path

from vt_dataset.acceptance import AcceptanceCriteria
from vt_dataset.errors import DatasetError
from vt_dataset.export import ExportOptions
from vt_dataset.gripper import GripperConfig
from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS


def add_recording_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('bags', nargs='+', metavar='BAG', help='rosbag2 folders or .mcap files (globs are expanded)')
    parser.add_argument('--rig', required=True, help='rig file: URDF, joint-state and taxel topics, cameras')
    parser.add_argument('--schema', default='visible_touch_xarm',
                        help='observation schema preset or YAML file (vt_policy_bridge); gives fps, state, actions')
    parser.add_argument('--fps', type=float, default=None, help='control rate in Hz (default: the schema\'s, 10)')
    parser.add_argument('--urdf', default=None, help='URDF file, when the rig reads robot_description instead')
    parser.add_argument('--ee-frame', default='link_tcp', help='URDF frame of the end effector (default link_tcp)')
    parser.add_argument('--arm-joints', default=','.join(DEFAULT_ARM_JOINTS),
                        help='comma-separated arm joints the FK uses (default joint1..joint7)')
    parser.add_argument('--ee-pose-topic', default=None,
                        help='geometry_msgs/PoseStamped of the end effector in the base frame, instead of FK')
    parser.add_argument('--gripper-joint', default='drive_joint', help='JointState name of the gripper joint')
    parser.add_argument('--gripper-open', type=float, default=0.0, help='gripper joint position when open')
    parser.add_argument('--gripper-closed', type=float, default=0.85, help='gripper joint position when closed')
    parser.add_argument('--close-above', type=float, default=0.3,
                        help='closure fraction (0 open .. 1 closed) above which the gripper counts as closed (0.3: '
                             'a gripper stalls on the object it grasps)')
    parser.add_argument('--open-below', type=float, default=0.15,
                        help='closure fraction below which a closed gripper counts as open again (0.15)')
    parser.add_argument('--taxel-topic', default=None,
                        help='normalized TaxelArray topic, its raw twin being TOPIC/raw (default: the rig\'s '
                             'sensor.taxel_topic)')
    parser.add_argument('--scale', default=None,
                        help='per-channel scale file: normalize /vt/taxels/raw with it, as vt-overlay replay --scale '
                             'does (default: the recorded normalized topic, else raw with the rig\'s scale_file)')
    parser.add_argument('--baseline-samples', type=int, default=0, metavar='K',
                        help='subtract the mean of the first K raw samples of each recording (raw recordings '
                             'without a baseline), as vt-overlay replay --baseline-samples; default 0')
    parser.add_argument('--contact-threshold', type=float, default=0.05,
                        help='normalized reading norm above which a taxel is in contact (default 0.05)')
    parser.add_argument('--task', default=None, help='use this task for every recording instead of its metadata')
    parser.add_argument('--idle-mm', type=float, default=0.5, help='idle step: translation below this, mm (0.5)')
    parser.add_argument('--idle-deg', type=float, default=0.5, help='... and rotation below this, degrees (0.5)')
    parser.add_argument('--min-steps', type=int, default=5, help='non-paused steps required after the trim (5)')
    parser.add_argument('--min-grasps', type=int, default=1, help='gripper open->close transitions required (1)')


def expand(patterns: list[str]) -> list[str]:
    """Shell-style globs expanded (sorted), plain paths kept; nothing matching is an error."""
    out: list[str] = []
    for pattern in patterns:
        found = sorted(glob.glob(pattern)) if any(c in pattern for c in '*?[') else [pattern]
        if not found:
            raise DatasetError(f'{pattern}: matches no recording')
        out += found
    missing = [p for p in out if not Path(p).exists()]
    if missing:
        raise DatasetError(f'{missing[0]}: no such recording')
    return out


def options_from(args: argparse.Namespace, **extra: object) -> ExportOptions:
    return ExportOptions(
        rig=args.rig, schema=args.schema, fps=args.fps, urdf=args.urdf, ee_frame=args.ee_frame,
        arm_joints=tuple(j for j in args.arm_joints.split(',') if j), ee_pose_topic=args.ee_pose_topic,
        gripper=GripperConfig(args.gripper_joint, args.gripper_open, args.gripper_closed, args.close_above,
                              args.open_below),
        criteria=AcceptanceCriteria(args.min_grasps, args.min_steps, args.idle_mm / 1000.0,
                                    math.radians(args.idle_deg)),
        taxel_topic=args.taxel_topic, scale=args.scale, baseline_samples=args.baseline_samples,
        contact_threshold=args.contact_threshold,
        task=args.task, **extra,  # type: ignore[arg-type]
    )
