"""The overlay node: every camera of a rig file, with the contact overlay drawn in.

``ros2 run vt_overlay overlay_node --ros-args -p rig:=/path/to/xarm7_d435.yaml``

Subscribes (best-effort, topic names from the rig file, remappable):
  * ``<camera>.image_topic`` (sensor_msgs/Image, or CompressedImage for ``.../compressed`` or the
    camera's ``compressed: true``) and
    ``<camera>.info_topic`` (sensor_msgs/CameraInfo) for every camera;
  * ``robot.joint_state_topic`` (sensor_msgs/JointState; arm and gripper may come separately);
  * ``sensor.taxel_topic`` (vt_msgs/TaxelArray, normalized);
  * ``robot.robot_description`` (std_msgs/String, transient-local) when the rig has no ``urdf``.

Publishes (reliable, keep-last 5):
  * ``<camera>.overlay_topic`` (the input's type and encoding) for every camera: every frame goes
    out, unchanged when contact or kinematics are missing or stale (or dropped, with
    ``drop_unrendered``), the reason on ``/diagnostics``;
  * ``tac_view_topic`` (sensor_msgs/Image rgb8, Tac-View) when ``tac_view`` is set, once per
    frame of the rig's first camera;
  * ``/diagnostics`` (diagnostic_msgs/DiagnosticArray): per camera, what happened to the last
    frame and the counters; for ``taxels`` and each ``camera_info <camera>``, ERROR for a
    rejected message and OK again with the next good one, with accepted/rejected counts.

Parameters: see :class:`Params` (``variant``, ``sigma``, ``lambda``, ``alpha`` and ``threshold``
default to the rig file's ``overlay`` block and change at runtime).
"""

from __future__ import annotations

import dataclasses
from typing import Any

import cv2

from vt_msgs_py.convert import camera_info_to_intrinsics, taxels_to_numpy
from vt_msgs_py.errors import ConfigError, VtError
from vt_overlay.image_io import decode_frame, encode_frame, image_message
from vt_overlay.kinematics import RobotModel
from vt_overlay.overlay_engine import FrameStatus, OverlayEngine, OverlaySettings
from vt_overlay.renderers.tac_view import TacView
from vt_overlay.rig import VARIANTS, CameraConfig, Rig, load_rig
from vt_runtime.context import LATCHED, RELIABLE, SENSOR_DATA, NodeContext, Parameter, SetParametersResult
from vt_runtime.diagnostics import DiagnosticsPublisher
from vt_runtime.log_throttle import KeyedThrottle
from vt_runtime.params import check_value, descriptor_for, field_names, param, parameter_name


@dataclasses.dataclass(frozen=True)
class Params:
    # the rig file: robot, pads, cameras and overlay defaults
    rig: str = param('', 'Path of the rig YAML file (robot, pads, cameras, overlay defaults)', read_only=True)
    # which overlay to draw
    variant: str = param('avg_arrow', "Overlay variant (default: the rig's overlay.variant)", choices=VARIANTS)
    # spatial scale of taxel positions
    sigma: float = param(1.0, "Spatial scale of taxel positions (default: the rig's overlay.sigma)", range=(0.001, 100.0))
    # metres of arrow per unit reading
    lambda_: float = param(0.02, "Arrow length per unit reading, metres (default: the rig's overlay.lambda)",
                           range=(0.0, 10.0), name='lambda')
    # layer opacity
    alpha: float = param(0.8, "Overlay layer opacity (default: the rig's overlay.alpha)", range=(0.0, 1.0))
    # binary variants: contact when |s| exceeds this
    threshold: float = param(0.05, "Contact threshold on the norm of a reading, binary_1x/9x (default: the rig's overlay.threshold)", range=(0.0, 10.0))
    # time sync
    max_taxel_age: float = param(0.04, 'Largest distance between the taxel and image stamps drawn as contact, seconds (else markers only)', range=(0.0, 10.0))
    max_joint_age: float = param(0.3, 'Largest age of a joint position at the image stamp, seconds (else the frame passes unchanged)', range=(0.0, 60.0))
    # what to do with a frame that cannot be drawn
    drop_unrendered: bool = param(False, 'Drop frames that cannot be drawn instead of publishing them unchanged')
    # re-encoding of CompressedImage outputs
    jpeg_quality: int = param(95, 'JPEG quality of re-encoded CompressedImage outputs', range=(1, 100))
    # Tac-View
    tac_view: bool = param(False, "Also publish the Tac-View image (default: the rig's overlay.tac_view)", read_only=True)
    tac_view_topic: str = param('/vt/tac_view', 'Topic of the Tac-View image', read_only=True)
    diagnostics_period: float = param(1.0, 'Period of /diagnostics, seconds', read_only=True, range=(0.05, 60.0))


#: seconds after start at which inputs that never published are reported
INPUT_CHECK_S = 5.0
_RUNTIME = ('variant', 'sigma', 'lambda', 'alpha', 'threshold', 'max_taxel_age', 'max_joint_age',
            'drop_unrendered', 'jpeg_quality')
_FIELDS = field_names(Params)  # ROS name -> field ('lambda' -> 'lambda_')


def declare_overlay_params(ctx: NodeContext) -> tuple[Params, Rig]:
    """Declare ``rig`` first, then every other parameter with the rig's overlay values as defaults.

    :raises ConfigError: no rig file, a bad rig file, or an override of the wrong type or range.
    """
    fields = {f.name: f for f in dataclasses.fields(Params)}
    rig_path = ctx.declare_parameter('rig', '', descriptor_for(Params, fields['rig']))
    if not rig_path:
        raise ConfigError(f'node {ctx.name!r} parameters', 'rig', 'give the rig file: -p rig:=/path/to/rig.yaml')
    rig = load_rig(rig_path)
    ov = rig.overlay
    defaults = {'variant': ov.variant, 'sigma': ov.sigma, 'lambda_': ov.lambda_, 'alpha': ov.alpha,
                'threshold': ov.threshold, 'tac_view': ov.tac_view}
    values: dict[str, Any] = {'rig': rig_path}
    hints = {f.name: f.type for f in dataclasses.fields(Params)}
    expected_types = {'str': str, 'float': float, 'int': int, 'bool': bool}
    for name, field in fields.items():
        if name == 'rig':
            continue
        default = defaults.get(name, field.default)
        descriptor = descriptor_for(Params, field)
        value = ctx.declare_parameter(parameter_name(field), default, descriptor)
        expected = expected_types[str(hints[name])]
        if expected is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        reason = check_value(parameter_name(field), value, descriptor, expected)
        if reason:
            raise ConfigError(f'node {ctx.name!r} parameters', parameter_name(field), reason.split(': ', 1)[1])
        values[name] = value
    return Params(**values), rig


def settings_from(params: Params, rig: Rig) -> OverlaySettings:
    return OverlaySettings.from_rig(
        rig,
        variant=params.variant,
        sigma=params.sigma,
        lambda_=params.lambda_,
        alpha=params.alpha,
        threshold=params.threshold,
        max_taxel_age_ns=round(params.max_taxel_age * 1e9),
        max_joint_age_ns=round(params.max_joint_age * 1e9),
    )


class OverlayNode:
    """Draws the rig's contact overlay into every camera stream (see the module docstring)."""

    def __init__(self, ctx: NodeContext) -> None:
        self.ctx = ctx
        self.log = ctx.get_logger()
        self._throttle = KeyedThrottle(ctx.now_ns)
        self.params, self.rig = declare_overlay_params(ctx)
        robot = RobotModel.from_file(self.rig.robot.urdf) if self.rig.robot.urdf is not None else None
        self.engine = OverlayEngine(self.rig, robot, settings_from(self.params, self.rig))
        self.counts = {cam.name: dict.fromkeys(('frames', 'drawn', 'markers_only', 'unchanged', 'dropped', 'failures'), 0)
                       for cam in self.rig.cameras}
        self.diagnostics = DiagnosticsPublisher(ctx, 'vt_overlay', self.params.diagnostics_period)
        #: per input status (``taxels``, ``camera_info <camera>``): messages accepted and rejected
        self.input_counts = {name: {'accepted': 0, 'rejected': 0}
                             for name in ['taxels'] + [f'camera_info {c.name}' for c in self.rig.cameras if c.info_topic]}
        self._last_rejection: dict[str, str] = {}
        self.tac_view: TacView | None = None
        self._tac_pub = None
        if self.params.tac_view:
            pads = self.rig.sensor.pads
            self.tac_view = TacView(self.rig.sensor.positions, [p.name for p in pads], [p.color for p in pads])
            self._tac_pub = ctx.create_publisher('sensor_msgs/msg/Image', self.params.tac_view_topic, RELIABLE)
        self._publishers: dict[str, Any] = {}
        for cam in self.rig.cameras:
            self._publishers[cam.name] = ctx.create_publisher(cam.msg_type, cam.overlay_topic, RELIABLE)
            ctx.create_subscription(cam.msg_type, cam.image_topic, self._image_callback(cam), SENSOR_DATA)
            if cam.info_topic:
                ctx.create_subscription('sensor_msgs/msg/CameraInfo', cam.info_topic, self._info_callback(cam), SENSOR_DATA)
            self.diagnostics.update(f'camera {cam.name}', 'WARN', f'no frame received yet on {ctx.resolve_topic_name(cam.image_topic)}')
            self.log.info(f'camera {cam.name!r}: {ctx.resolve_topic_name(cam.image_topic)} -> '
                          f'{ctx.resolve_topic_name(cam.overlay_topic)} ({cam.msg_type})')
        ctx.create_subscription('sensor_msgs/msg/JointState', self.rig.robot.joint_state_topic, self._on_joints, SENSOR_DATA)
        ctx.create_subscription('vt_msgs/msg/TaxelArray', self.rig.sensor.taxel_topic, self._on_taxels, SENSOR_DATA)
        if robot is None:
            topic = self.rig.robot.robot_description or '/robot_description'
            ctx.create_subscription('std_msgs/msg/String', topic, self._on_description, LATCHED)
            self.diagnostics.update('kinematics', 'WARN', f'waiting for the URDF on {ctx.resolve_topic_name(topic)}')
        else:
            self.diagnostics.update('kinematics', 'OK', f'URDF {self.rig.robot.urdf}')
        ctx.add_on_set_parameters_callback(self._on_set_parameters)
        self._seen = {'joints': False, 'taxels': False}
        self._input_check = ctx.create_timer(INPUT_CHECK_S, self._check_inputs)

    # --- inputs ---------------------------------------------------------------------------------
    def _on_joints(self, msg: Any) -> None:
        self._seen['joints'] = True
        self.engine.joints.update_msg(msg)

    def _check_inputs(self) -> None:
        """Once, a few seconds after start: warn about every input that has never published."""
        self._input_check.cancel()
        silent = [self.ctx.resolve_topic_name(cam.image_topic) for cam in self.rig.cameras if not self.counts[cam.name]['frames']]
        if not self._seen['joints']:
            silent.append(self.ctx.resolve_topic_name(self.rig.robot.joint_state_topic))
        if not self._seen['taxels']:
            silent.append(self.ctx.resolve_topic_name(self.rig.sensor.taxel_topic))
        if silent:
            self.log.warning(f'no message after {INPUT_CHECK_S:g} s on: {", ".join(silent)} (remapped as intended?)')

    def _on_taxels(self, msg: Any) -> None:
        self._seen['taxels'] = True
        try:
            self.engine.add_taxels(taxels_to_numpy(msg))
        except VtError as exc:
            self._rejected('taxels', 'TaxelArray', str(exc))
            self.log.warning(f'rejected a TaxelArray: {exc}', throttle_duration_sec=5.0)
            return
        self._accepted('taxels', 'TaxelArray')

    def _accepted(self, name: str, what: str) -> None:
        """A good message on input ``name``: its status is OK again (a fault survived is history, in the counts)."""
        counts = self.input_counts[name]
        counts['accepted'] += 1
        last = f' ({counts["rejected"]} rejected, the last: {self._last_rejection[name]})' if counts['rejected'] else ''
        self.diagnostics.update(name, 'OK', f'{what} accepted{last}', counts)

    def _rejected(self, name: str, what: str, reason: str) -> None:
        counts = self.input_counts[name]
        counts['rejected'] += 1
        self._last_rejection[name] = reason
        self.diagnostics.update(name, 'ERROR', f'rejected a {what}: {reason}', counts)

    def _on_description(self, msg: Any) -> None:
        try:
            self.engine.set_robot(RobotModel(str(msg.data), 'robot_description'))
        except VtError as exc:
            self.diagnostics.update('kinematics', 'ERROR', str(exc))
            self.log.error(f'cannot use robot_description: {exc}')
            return
        self.diagnostics.update('kinematics', 'OK', 'URDF from robot_description')

    def _info_callback(self, cam: CameraConfig) -> Any:
        def on_info(msg: Any) -> None:
            try:
                self.engine.set_intrinsics(cam.name, camera_info_to_intrinsics(msg))
            except VtError as exc:
                self._rejected(f'camera_info {cam.name}', 'CameraInfo', str(exc))
                if self._throttle.due(('camera_info', cam.name), 5.0):  # per camera: rclpy's is per call site
                    self.log.warning(f'camera {cam.name!r}: bad CameraInfo: {exc}')
                return
            self._accepted(f'camera_info {cam.name}', 'CameraInfo')
        return on_info

    def _image_callback(self, cam: CameraConfig) -> Any:
        def on_image(msg: Any) -> None:
            self.on_image(cam, msg)
        return on_image

    # --- frames ---------------------------------------------------------------------------------
    def on_image(self, cam: CameraConfig, msg: Any) -> None:
        """Draw one frame and publish it (or the input unchanged); never raises for bad input."""
        counts = self.counts[cam.name]
        counts['frames'] += 1
        out = msg
        try:
            frame = decode_frame(msg, cam.compressed)
            status = self.engine.render(cam.name, frame.pixels, frame.encoding, frame.stamp_ns)
            if status.drawn:
                out = encode_frame(frame, self.params.jpeg_quality)
            if self.tac_view is not None and cam is self.rig.cameras[0]:
                self._publish_tac_view(frame.stamp_ns, frame.frame_id)
        except (VtError, cv2.error) as exc:
            counts['failures'] += 1
            status = FrameStatus(False, level='ERROR', reason=f'{type(exc).__name__}: {exc}')
            if self._throttle.due(('frame', cam.name), 5.0):  # per camera: rclpy's is per call site
                self.log.error(f'camera {cam.name!r}: frame failed, passed unchanged: {exc}')
        if status.drawn:
            counts['markers_only' if status.markers_only else 'drawn'] += 1
        elif self.params.drop_unrendered and self.engine.settings.variant != 'none':
            counts['dropped'] += 1
            out = None
        else:
            counts['unchanged'] += 1
        if out is not None:
            self._publishers[cam.name].publish(out)
        what = 'drawn' if status.drawn and not status.markers_only else (
            'markers only' if status.drawn else ('dropped' if out is None else 'passed unchanged'))
        message = f'{self.engine.settings.variant}: {what}' + (f': {status.reason}' if status.reason else '')
        self.diagnostics.update(f'camera {cam.name}', status.level, message, counts)

    def _publish_tac_view(self, stamp_ns: int, frame_id: str) -> None:
        assert self.tac_view is not None and self._tac_pub is not None
        readings, _ = self.engine.readings_at(stamp_ns)
        image = self.tac_view.render(readings)
        self._tac_pub.publish(image_message(image.copy(), 'rgb8', stamp_ns, frame_id))

    # --- parameters -----------------------------------------------------------------------------
    def _on_set_parameters(self, changes: list[Parameter]) -> SetParametersResult:
        """Apply runtime changes of the overlay parameters (names this node does not know pass)."""
        updates = {_FIELDS[c.name]: c.value for c in changes if c.name in _RUNTIME}
        if not updates:
            return SetParametersResult(True)
        params = dataclasses.replace(self.params, **updates)
        self.params = params
        self.engine.settings = settings_from(params, self.rig)
        self.log.info(f'overlay parameters changed: {updates}')
        return SetParametersResult(True)

    def shutdown(self) -> None:
        self._input_check.cancel()
        self.diagnostics.cancel()


def main(args: list[str] | None = None) -> int:
    """``ros2 run vt_overlay overlay_node``: the node under rclpy (imported here, never at module load)."""
    from vt_runtime.ros_adapter import spin_node

    return spin_node(OverlayNode, 'overlay_node', args)
