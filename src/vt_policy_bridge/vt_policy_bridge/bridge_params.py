"""The bridge node's parameters, one table (declared with descriptors, rendered into the README)."""

from __future__ import annotations

import dataclasses

from vt_policy_bridge.kinematics import DEFAULT_ARM_JOINTS
from vt_runtime.params import param


@dataclasses.dataclass(frozen=True)
class Params:
    # observation schema: a preset name or a YAML path
    schema: str = param('visible_touch_xarm', 'observation schema: preset (visible_touch_xarm, '
                        'visible_touch_xarm_proprio, visible_touch_xarm_tacview, droid) or a YAML file', read_only=True)
    # image key -> topic overrides, e.g. observation/image=/vt/tac_view
    image_topics: list[str] = param([], 'image topic overrides as key=topic (any image topic can fill a slot)',
                                    read_only=True)
    # the policy server
    policy_host: str = param('127.0.0.1', 'policy server host (openpi websocket protocol)', read_only=True)
    policy_port: int = param(8000, 'policy server TCP port', read_only=True, range=(1, 65535))
    policy_api_key: str = param('', 'sent as Authorization: Api-Key <key> when set', read_only=True)
    connect_timeout_s: float = param(5.0, 'connect + handshake + metadata timeout, s', read_only=True,
                                     range=(0.1, 60.0))
    infer_timeout_s: float = param(2.0, 'inference reply timeout, s (the connection is dropped after it)',
                                   read_only=True, range=(0.05, 60.0))
    backoff_max_s: float = param(5.0, 'longest wait between reconnect attempts, s', read_only=True,
                                 range=(0.1, 60.0))
    # async: requests in flight at once; only a server computing them in parallel gains from more than 1
    policy_connections: int = param(1, 'async: connections, i.e. requests in flight at once; more than 1 only '
                                    'for servers that compute them in parallel (replicas), never for one openpi '
                                    'server', read_only=True, range=(1, 16))
    # further servers (replicas) the connections are spread over, round robin after policy_host:policy_port
    policy_endpoints: list[str] = param([], 'more servers as host:port (replicas); connection i dials entry '
                                        'i mod n of [policy_host:policy_port, *policy_endpoints]', read_only=True)
    # chunk execution
    execution_mode: str = param('async', 'sync: execute steps_per_chunk then infer; async: infer ahead and '
                                'stitch by time', read_only=True, choices=('sync', 'async'))
    control_rate_hz: float = param(0.0, 'control rate, Hz (0: the schema\'s, 10 for visible_touch_xarm)',
                                   read_only=True, range=(0.0, 100.0))
    async_margin_steps: float = param(1.0, 'async: request this many steps before the latency estimate says',
                                      read_only=True, range=(0.0, 10.0))
    initial_latency_s: float = param(0.5, 'async: latency assumed before the first chunk is timed, s',
                                     read_only=True, range=(0.0, 10.0))
    delta_reference: str = param('auto', 'delta actions apply to the last commanded target (re-anchored to '
                                 'the measured robot after a hold) or always to the measured robot; auto: '
                                 'commanded for ee_delta schemas, measured for joint_velocity ones (as DROID)',
                                 choices=('auto', 'commanded', 'measured'))
    max_hold_s: float = param(10.0, 'end the episode after holding this long without a break, s (0: never)',
                              range=(0.0, 600.0))
    # tasks and evaluation
    task: str = param('lift', 'task preset when StartEpisode.task is empty')
    tasks_file: str = param('', 'task presets YAML (empty: the shipped table of the paper)', read_only=True)
    condition: str = param('', 'evaluation condition recorded when StartEpisode.condition is empty')
    record_dir: str = param('vt_episodes', 'one MCAP recording per episode under this folder (empty: none)',
                            read_only=True)
    # tactile baseline
    zero_service: str = param('/vt/zero', 'std_srvs/Trigger that re-zeroes the tactile baseline before each '
                              'episode (empty: skip)', read_only=True)
    zero_timeout_s: float = param(8.0, 'how long to wait for the zero service, s (the driver answers within 5 s)', range=(0.1, 60.0))
    # robot
    backend: str = param('dry_run', 'robot backend', read_only=True,
                         choices=('dry_run', 'xarm_sdk', 'xarm_ros2', 'sim'))
    urdf_path: str = param('', 'URDF file (empty: the latched /robot_description topic)', read_only=True)
    base_frame: str = param('link_base', 'frame of all poses (the policy\'s world frame)', read_only=True)
    ee_frame: str = param('link_tcp', 'controlled frame; must match the arm controller\'s TCP offset',
                          read_only=True)
    arm_joints: list[str] = param(list(DEFAULT_ARM_JOINTS), 'arm joint names (URDF), in controller order',
                                  read_only=True)
    gripper_joint: str = param('drive_joint', 'joint measuring the gripper (0 open)', read_only=True)
    gripper_closed_position: float = param(0.85, 'gripper_joint position when closed, rad', read_only=True,
                                           range=(0.001, 10.0))
    gripper_max_age_ms: float = param(1000.0, 'age limit of the gripper joint, ms (apart from the arm joints\' '
                                      'joint_state_max_age_ms; xarm_ros2 publishes the gripper every 500 ms)',
                                      read_only=True, range=(10.0, 10000.0))
    joint_states_topic: str = param('/joint_states', 'joint states: published from the backend\'s reads, or '
                                    'subscribed with xarm_ros2 (/xarm/joint_states)', read_only=True)
    state_rate_hz: float = param(30.0, 'rate of reading (and publishing) the robot state, Hz', read_only=True,
                                 range=(1.0, 250.0))
    status_rate_hz: float = param(2.0, 'status topic rate, Hz', read_only=True, range=(0.1, 50.0))
    xarm_ip: str = param('', 'xarm_sdk: controller IP', read_only=True)
    xarm_mode: int = param(1, 'xarm_sdk: 1 servo (interpolated and streamed) or 7 online planning',
                           read_only=True, range=(1, 7))
    servo_rate_hz: float = param(200.0, 'servo-mode streaming rate, Hz (xarm_ros2 caps it at 100)',
                                 read_only=True, range=(100.0, 500.0))
    xarm_ros2_namespace: str = param('/xarm', 'xarm_ros2: namespace of the xarm_api services', read_only=True)
    xarm_ros2_rotation: str = param('axis_angle', 'xarm_ros2: set_servo_cartesian_aa (axis_angle) or '
                                    'set_servo_cartesian (rpy)', read_only=True, choices=('axis_angle', 'rpy'))
    dry_run_initial_joints: list[float] = param([], 'dry_run: starting arm joints, rad (empty: TCP at '
                                                '(0.4, 0, 0.3) m pointing down)', read_only=True)
    # safety limits (base frame)
    workspace_min: list[float] = param([0.15, -0.45, 0.0], 'lower corner of the TCP box, m (x, y, z)')
    workspace_max: list[float] = param([0.75, 0.45, 0.65], 'upper corner of the TCP box, m (x, y, z)')
    max_step_translation_m: float = param(0.03, 'largest TCP move per step, m', range=(0.0001, 0.5))
    max_step_rotation_rad: float = param(0.15, 'largest TCP rotation per step, rad', range=(0.001, 3.2))
    max_step_joint_rad: float = param(0.25, 'largest joint move per step (joint actions, and the predicted IK move '
                                      'of a pose step; URDF velocity x period if smaller), rad', range=(0.001, 3.2))
    joint_margin_rad: float = param(0.05, 'keep joints this far inside their URDF limits, rad', range=(0.0, 1.0))
