# Bridge on the xArm7 through xarm_ros2's xarm_api services (enable set_servo_cartesian_aa and
# set_gripper_position in xarm_api/config/xarm_user_params.yaml first; see the package README).
# The driver publishes /xarm/joint_states (arm and gripper separately); the bridge subscribes.
#   ros2 launch xarm_api xarm7_driver.launch.py robot_ip:=192.168.1.185 add_gripper:=true report_type:=dev
#   ros2 run vt_policy_bridge bridge_node --ros-args --params-file config/policy/bridge_xarm_ros2.yaml
bridge_node:
  ros__parameters:
    schema: visible_touch_xarm
    backend: xarm_ros2
    xarm_ros2_namespace: /xarm
    xarm_ros2_rotation: axis_angle
    joint_states_topic: /xarm/joint_states
    urdf_path: config/urdf/xarm7_vt.urdf
    policy_host: 192.168.1.50
    policy_port: 8000
    execution_mode: async
    record_dir: /data/vt_episodes
    zero_service: /vt/zero
