<?xml version="1.0"?>
<!-- A dual-arm robot on a yawing torso, for the URDF import tests: fixed
     joints to merge (chest, head, camera, tools), a continuous joint (torso
     yaw), a gripper with a mimic joint, rotated link frames, realistic
     inertias and limits, and elements trident ignores (meshes are kept, not
     loaded; gazebo, transmission, sensor, ros2_control). Each arm: shoulder
     pitch, roll and yaw, elbow, wrist roll and pitch. -->
<robot name="dual_arm">
  <material name="grey">
    <color rgba="0.6 0.6 0.6 1"/>
  </material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.12"/>
      <mass value="25"/>
      <inertia ixx="0.5" iyy="0.5" izz="0.6" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://dual_arm/meshes/base.dae" scale="0.001 0.001 0.001"/>
      </geometry>
      <material name="grey"/>
    </visual>
    <collision>
      <geometry>
        <mesh filename="package://dual_arm/meshes/base_collision.stl"/>
      </geometry>
    </collision>
  </link>

  <joint name="torso_yaw" type="continuous">
    <parent link="base_link"/>
    <child link="torso_link"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit effort="150" velocity="0.8"/>
    <dynamics damping="0.5" friction="0.1"/>
    <calibration rising="0.0"/>
  </joint>

  <link name="torso_link">
    <inertial>
      <origin xyz="0 0 0.2"/>
      <mass value="12"/>
      <inertia ixx="0.25" iyy="0.22" izz="0.08" ixy="0" ixz="0.004" iyz="0"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://dual_arm/meshes/torso.dae"/>
      </geometry>
    </visual>
    <collision>
      <origin xyz="0 0 0.2"/>
      <geometry>
        <cylinder radius="0.12" length="0.4"/>
      </geometry>
    </collision>
  </link>

  <joint name="chest_joint" type="fixed">
    <parent link="torso_link"/>
    <child link="chest"/>
    <origin xyz="0.02 0 0.45" rpy="0 0.05 0"/>
  </joint>

  <link name="chest">
    <inertial>
      <origin xyz="0 0 0.05" rpy="0 0 0.3"/>
      <mass value="6"/>
      <inertia ixx="0.05" iyy="0.04" izz="0.06" ixy="0.002" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="head_joint" type="fixed">
    <parent link="chest"/>
    <child link="head"/>
    <origin xyz="0 0 0.25"/>
  </joint>

  <link name="head">
    <inertial>
      <origin xyz="0.02 0 0.06"/>
      <mass value="2.2"/>
      <inertia ixx="0.011" iyy="0.012" izz="0.009" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://dual_arm/meshes/head.stl"/>
      </geometry>
    </visual>
  </link>

  <joint name="camera_joint" type="fixed">
    <parent link="head"/>
    <child link="camera_optical"/>
    <origin xyz="0.1 0 0.05" rpy="-1.5707963267948966 0 -1.5707963267948966"/>
  </joint>

  <link name="camera_optical"/>

  <!-- left arm -->
  <joint name="left_shoulder_pitch" type="revolute">
    <parent link="chest"/>
    <child link="left_shoulder"/>
    <origin xyz="0 0.22 0.15" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="60" velocity="1.5"/>
  </joint>

  <link name="left_shoulder">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="1.8"/>
      <inertia ixx="0.004" iyy="0.004" izz="0.003" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="left_shoulder_roll" type="revolute">
    <parent link="left_shoulder"/>
    <child link="left_upper_arm"/>
    <origin xyz="0 0 0.08" rpy="1.5707963267948966 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.3" upper="2.8" effort="60" velocity="1.5"/>
  </joint>

  <link name="left_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.14"/>
      <mass value="2.4"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.003" ixy="0.0005" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://dual_arm/meshes/upper_arm.dae"/>
      </geometry>
    </visual>
  </link>

  <joint name="left_shoulder_yaw" type="revolute">
    <parent link="left_upper_arm"/>
    <child link="left_arm_link"/>
    <origin xyz="0 0 -0.28"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="40" velocity="2.0"/>
  </joint>

  <link name="left_arm_link">
    <inertial>
      <origin xyz="0 0 -0.05"/>
      <mass value="1.1"/>
      <inertia ixx="0.003" iyy="0.003" izz="0.0015" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="left_elbow" type="revolute">
    <parent link="left_arm_link"/>
    <child link="left_forearm"/>
    <origin xyz="0 0 -0.06" rpy="0 0.3 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.2" effort="40" velocity="2.0"/>
    <safety_controller soft_lower_limit="-2.5" soft_upper_limit="0.1" k_position="20" k_velocity="5"/>
  </joint>

  <link name="left_forearm">
    <inertial>
      <origin xyz="0 0 -0.12"/>
      <mass value="1.3"/>
      <inertia ixx="0.008" iyy="0.008" izz="0.0012" ixy="0" ixz="0" iyz="0.0002"/>
    </inertial>
  </link>

  <joint name="left_wrist_roll" type="revolute">
    <parent link="left_forearm"/>
    <child link="left_wrist"/>
    <origin xyz="0 0 -0.25"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="15" velocity="3.0"/>
  </joint>

  <link name="left_wrist">
    <inertial>
      <mass value="0.6"/>
      <inertia ixx="0.0006" iyy="0.0006" izz="0.0004" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="left_wrist_pitch" type="revolute">
    <parent link="left_wrist"/>
    <child link="left_hand"/>
    <origin xyz="0 0 -0.04" rpy="0.2 -0.1 0.35"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7" upper="1.7" effort="15" velocity="3.0"/>
  </joint>

  <link name="left_hand">
    <inertial>
      <origin xyz="0 0 -0.05" rpy="0.1 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.0008" iyy="0.0007" izz="0.0003" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <visual>
      <geometry>
        <mesh filename="package://dual_arm/meshes/hand.dae"/>
      </geometry>
    </visual>
  </link>

  <joint name="left_tool_joint" type="fixed">
    <parent link="left_hand"/>
    <child link="left_tool"/>
    <origin xyz="0 0 -0.12" rpy="3.141592653589793 0 0"/>
  </joint>

  <link name="left_tool"/>

  <joint name="left_finger_joint" type="prismatic">
    <parent link="left_hand"/>
    <child link="left_finger"/>
    <origin xyz="0 0.02 -0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
  </joint>

  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.005 -0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00002" iyy="0.00002" izz="0.000005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="left_finger_mirror_joint" type="prismatic">
    <parent link="left_hand"/>
    <child link="left_finger_mirror"/>
    <origin xyz="0 -0.02 -0.1" rpy="0 0 3.141592653589793"/>
    <axis xyz="0 1 0"/>
    <limit lower="0" upper="0.04" effort="20" velocity="0.1"/>
    <mimic joint="left_finger_joint" multiplier="1" offset="0"/>
  </joint>

  <link name="left_finger_mirror">
    <inertial>
      <origin xyz="0 0.005 -0.02"/>
      <mass value="0.05"/>
      <inertia ixx="0.00002" iyy="0.00002" izz="0.000005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <!-- right arm: the left one mirrored, with its own wrist offset -->
  <joint name="right_shoulder_pitch" type="revolute">
    <parent link="chest"/>
    <child link="right_shoulder"/>
    <origin xyz="0 -0.22 0.15" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="60" velocity="1.5"/>
  </joint>

  <link name="right_shoulder">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="1.8"/>
      <inertia ixx="0.004" iyy="0.004" izz="0.003" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="right_shoulder_roll" type="revolute">
    <parent link="right_shoulder"/>
    <child link="right_upper_arm"/>
    <origin xyz="0 0 0.08" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="0.3" effort="60" velocity="1.5"/>
  </joint>

  <link name="right_upper_arm">
    <inertial>
      <origin xyz="0 0 -0.14"/>
      <mass value="2.4"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.003" ixy="-0.0005" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="right_shoulder_yaw" type="revolute">
    <parent link="right_upper_arm"/>
    <child link="right_arm_link"/>
    <origin xyz="0 0 -0.28"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.9" upper="2.9" effort="40" velocity="2.0"/>
  </joint>

  <link name="right_arm_link">
    <inertial>
      <origin xyz="0 0 -0.05"/>
      <mass value="1.1"/>
      <inertia ixx="0.003" iyy="0.003" izz="0.0015" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="right_elbow" type="revolute">
    <parent link="right_arm_link"/>
    <child link="right_forearm"/>
    <origin xyz="0 0 -0.06" rpy="0 0.3 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="0.2" effort="40" velocity="2.0"/>
  </joint>

  <link name="right_forearm">
    <inertial>
      <origin xyz="0 0 -0.12"/>
      <mass value="1.3"/>
      <inertia ixx="0.008" iyy="0.008" izz="0.0012" ixy="0" ixz="0" iyz="-0.0002"/>
    </inertial>
  </link>

  <joint name="right_wrist_roll" type="revolute">
    <parent link="right_forearm"/>
    <child link="right_wrist"/>
    <origin xyz="0 0 -0.25"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.0" upper="3.0" effort="15" velocity="3.0"/>
  </joint>

  <link name="right_wrist">
    <inertial>
      <mass value="0.6"/>
      <inertia ixx="0.0006" iyy="0.0006" izz="0.0004" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="right_wrist_pitch" type="revolute">
    <parent link="right_wrist"/>
    <child link="right_hand"/>
    <origin xyz="0 0 -0.04" rpy="-0.2 -0.1 -0.35"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.7" upper="1.7" effort="15" velocity="3.0"/>
  </joint>

  <link name="right_hand">
    <inertial>
      <origin xyz="0 0 -0.06"/>
      <mass value="0.7"/>
      <inertia ixx="0.0011" iyy="0.001" izz="0.0004" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="right_tool_joint" type="fixed">
    <parent link="right_hand"/>
    <child link="right_tool"/>
    <origin xyz="0 0 -0.15" rpy="3.141592653589793 0 0"/>
  </joint>

  <link name="right_tool"/>

  <!-- for simulators and controllers; trident ignores them -->
  <transmission name="left_elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="left_elbow">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="left_elbow_motor">
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>

  <transmission name="right_elbow_transmission">
    <type>transmission_interface/SimpleTransmission</type>
    <joint name="right_elbow">
      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>
    </joint>
    <actuator name="right_elbow_motor">
      <mechanicalReduction>100</mechanicalReduction>
    </actuator>
  </transmission>

  <gazebo reference="head">
    <sensor type="camera" name="head_camera">
      <update_rate>30.0</update_rate>
      <camera name="head">
        <horizontal_fov>1.3962634</horizontal_fov>
      </camera>
    </sensor>
  </gazebo>

  <gazebo>
    <plugin name="gazebo_ros_control" filename="libgazebo_ros_control.so"/>
  </gazebo>

  <ros2_control name="dual_arm_system" type="system">
    <hardware>
      <plugin>mock_components/GenericSystem</plugin>
    </hardware>
  </ros2_control>
</robot>
