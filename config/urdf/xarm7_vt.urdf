<?xml version="1.0"?>
<!--
  xarm7_vt.urdf: the Visible Touch project's own xArm7 + xArm gripper description.

  Written from the kinematic facts in shared/data/xarm7/joints.json (joint names, parent/child
  links, origins, axes, limits, damping/friction and the gripper's <mimic> table, as pulled from
  UFACTORY's xarm_ros2 default kinematics, branch humble, commit 5109131e; BSD-3-Clause). No mesh
  and no other text of the upstream URDF is used: every link has primitive geometry (cylinders
  and boxes; finger boxes = the finger meshes' bounding boxes listed in joints.json). Inertials
  are omitted: this file is for forward kinematics and drawing. The tactile pads are not links
  here; their poses come from the rig file alone (config/rig/*.yaml).
  drive_joint: 0 = open, 0.85 = closed; five joints mimic it (multiplier 1, offset 0).
-->
<robot name="xarm7_vt">
  <material name="White"><color rgba="1 1 1 1"/></material>
  <material name="Silver"><color rgba="0.753 0.753 0.753 1"/></material>
  <link name="world"/>
  <link name="link_base">
    <visual>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.06" rpy="0 0 0"/>
      <geometry><cylinder radius="0.06" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="link1">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.05" length="0.12"/></geometry>
    </collision>
  </link>
  <link name="link2">
    <visual>
      <origin xyz="0 -0.1465 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.293"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0 -0.1465 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.293"/></geometry>
    </collision>
  </link>
  <link name="link3">
    <visual>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0.026 0 0" rpy="0 0 0"/>
      <geometry><cylinder radius="0.045" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link4">
    <visual>
      <origin xyz="0.0775 -0.17125 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3425"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0.0775 -0.17125 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.045" length="0.3425"/></geometry>
    </collision>
  </link>
  <link name="link5">
    <visual>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.02" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link6">
    <visual>
      <origin xyz="0.038 0.05 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0.038 0.05 0" rpy="1.5708 0 0"/>
      <geometry><cylinder radius="0.04" length="0.1"/></geometry>
    </collision>
  </link>
  <link name="link7">
    <visual>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 0 -0.015" rpy="0 0 0"/>
      <geometry><cylinder radius="0.04" length="0.03"/></geometry>
    </collision>
  </link>
  <link name="link_eef"/>
  <link name="xarm_gripper_base_link">
    <visual>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><box size="0.06 0.11 0.09"/></geometry>
      <material name="White"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.045" rpy="0 0 0"/>
      <geometry><box size="0.06 0.11 0.09"/></geometry>
    </collision>
  </link>
  <link name="left_outer_knuckle">
    <visual>
      <origin xyz="0 0.0177 0.021" rpy="-0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 0.0177 0.021" rpy="-0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
    </collision>
  </link>
  <link name="left_finger">
    <visual>
      <origin xyz="0 -0.010038535 0.027538535" rpy="0 0 0"/>
      <geometry><box size="0.032 0.03192933 0.06692933"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 -0.010038535 0.027538535" rpy="0 0 0"/>
      <geometry><box size="0.032 0.03192933 0.06692933"/></geometry>
    </collision>
  </link>
  <link name="left_inner_knuckle">
    <visual>
      <origin xyz="0 0.0177 0.021" rpy="-0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 0.0177 0.021" rpy="-0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
    </collision>
  </link>
  <link name="right_outer_knuckle">
    <visual>
      <origin xyz="0 -0.0177 0.021" rpy="0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0177 0.021" rpy="0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
    </collision>
  </link>
  <link name="right_finger">
    <visual>
      <origin xyz="0 0.010038535 0.027538535" rpy="0 0 0"/>
      <geometry><box size="0.032 0.03192933 0.06692933"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 0.010038535 0.027538535" rpy="0 0 0"/>
      <geometry><box size="0.032 0.03192933 0.06692933"/></geometry>
    </collision>
  </link>
  <link name="right_inner_knuckle">
    <visual>
      <origin xyz="0 -0.0177 0.021" rpy="0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
      <material name="Silver"/>
    </visual>
    <collision>
      <origin xyz="0 -0.0177 0.021" rpy="0.7 0 0"/>
      <geometry><box size="0.02 0.012 0.055"/></geometry>
    </collision>
  </link>
  <link name="link_tcp"/>
  <joint name="world_joint" type="fixed">
    <parent link="world"/>
    <child link="link_base"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="joint1" type="revolute">
    <parent link="link_base"/>
    <child link="link1"/>
    <origin xyz="0 0 0.267" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="50" velocity="3.14"/>
    <dynamics damping="10" friction="1"/>
  </joint>
  <joint name="joint2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.059" upper="2.0944" effort="50" velocity="3.14"/>
    <dynamics damping="10" friction="1"/>
  </joint>
  <joint name="joint3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 -0.293 0" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="30" velocity="3.14"/>
    <dynamics damping="5" friction="1"/>
  </joint>
  <joint name="joint4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0.0525 0 0" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.19198" upper="3.927" effort="30" velocity="3.14"/>
    <dynamics damping="5" friction="1"/>
  </joint>
  <joint name="joint5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0.0775 -0.3425 0" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="30" velocity="3.14"/>
    <dynamics damping="5" friction="1"/>
  </joint>
  <joint name="joint6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0" rpy="1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-1.69297" upper="3.141592653589793" effort="20" velocity="3.14"/>
    <dynamics damping="2" friction="1"/>
  </joint>
  <joint name="joint7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0.076 0.097 0" rpy="-1.5708 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-6.283185307179586" upper="6.283185307179586" effort="20" velocity="3.14"/>
    <dynamics damping="2" friction="1"/>
  </joint>
  <joint name="joint_eef" type="fixed">
    <parent link="link7"/>
    <child link="link_eef"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="gripper_fix" type="fixed">
    <parent link="link_eef"/>
    <child link="xarm_gripper_base_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="drive_joint" type="revolute">
    <parent link="xarm_gripper_base_link"/>
    <child link="left_outer_knuckle"/>
    <origin xyz="0 0.035 0.059098" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.85" effort="50" velocity="2"/>
  </joint>
  <joint name="left_finger_joint" type="revolute">
    <parent link="left_outer_knuckle"/>
    <child link="left_finger"/>
    <origin xyz="0 0.035465 0.042039" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.85" effort="50" velocity="2"/>
    <mimic joint="drive_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="left_inner_knuckle_joint" type="revolute">
    <parent link="xarm_gripper_base_link"/>
    <child link="left_inner_knuckle"/>
    <origin xyz="0 0.02 0.074098" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.85" effort="50" velocity="2"/>
    <mimic joint="drive_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="right_outer_knuckle_joint" type="revolute">
    <parent link="xarm_gripper_base_link"/>
    <child link="right_outer_knuckle"/>
    <origin xyz="0 -0.035 0.059098" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.85" effort="50" velocity="2"/>
    <mimic joint="drive_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="right_finger_joint" type="revolute">
    <parent link="right_outer_knuckle"/>
    <child link="right_finger"/>
    <origin xyz="0 -0.035465 0.042039" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0.0" upper="0.85" effort="50" velocity="2"/>
    <mimic joint="drive_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="right_inner_knuckle_joint" type="revolute">
    <parent link="xarm_gripper_base_link"/>
    <child link="right_inner_knuckle"/>
    <origin xyz="0 -0.02 0.074098" rpy="0 0 0"/>
    <axis xyz="-1 0 0"/>
    <limit lower="0.0" upper="0.85" effort="50" velocity="2"/>
    <mimic joint="drive_joint" multiplier="1" offset="0"/>
  </joint>
  <joint name="joint_tcp" type="fixed">
    <parent link="xarm_gripper_base_link"/>
    <child link="link_tcp"/>
    <origin xyz="0 0 0.172" rpy="0 0 0"/>
  </joint>
</robot>
