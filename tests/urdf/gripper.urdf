<?xml version="1.0"?>
<!-- A parallel gripper on a lift and a wrist, for mimic joints: the right
     finger follows the left one (multiplier -1 on the same axis: q > 0
     closes both), the thumb follows the index (multiplier -1.5, offset
     0.2 rad) and carries a joint of its own, thumb_tip_joint, a variable
     below a follower. Coupled, q is (lift, wrist, left_finger_joint,
     index_joint, thumb_tip_joint); the followers' limits bound their
     leaders: index_joint's [-0.5, 1.0] becomes [-0.4667, 0.8] and its
     velocity limit 2 becomes 1.5 / 1.5 = 1. The finger boxes are 7 cm
     apart open (q = 0) and 1 cm apart closed (q = 0.03).
     pinocchio adds a link's child joints in name order and a leader must
     come before its followers: hence the index leads the thumb. -->
<robot name="gripper">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 -0.02"/>
      <geometry>
        <box size="0.2 0.2 0.04"/>
      </geometry>
    </collision>
  </link>
  <joint name="lift" type="prismatic">
    <parent link="base_link"/>
    <child link="column"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-0.1" upper="0.3" velocity="0.2" effort="20"/>
  </joint>
  <link name="column">
    <inertial>
      <origin xyz="0 0 0.1" rpy="0 0 0"/>
      <mass value="2.0"/>
      <inertia ixx="0.00708333" iyy="0.00708333" izz="0.000833333" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="wrist" type="revolute">
    <parent link="column"/>
    <child link="hand"/>
    <origin xyz="0.01 0 0.2" rpy="0 0 0.3"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" velocity="1.0" effort="20"/>
  </joint>
  <link name="hand">
    <inertial>
      <origin xyz="0.003 0 0.01" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000666667" iyy="0.000133333" izz="0.000666667" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="left_finger_joint" type="prismatic">
    <parent link="hand"/>
    <child link="left_finger"/>
    <origin xyz="0 0.035 0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="0.0" upper="0.03" velocity="0.1" effort="20"/>
  </joint>
  <link name="left_finger">
    <inertial>
      <origin xyz="0 0.005 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="7.08333e-06" iyy="8.33333e-06" izz="2.08333e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 0.005 0.02"/>
      <geometry>
        <box size="0.02 0.01 0.04"/>
      </geometry>
    </collision>
  </link>
  <joint name="right_finger_joint" type="prismatic">
    <parent link="hand"/>
    <child link="right_finger"/>
    <origin xyz="0 -0.035 0.05" rpy="0 0 0"/>
    <axis xyz="0 -1 0"/>
    <limit lower="-0.03" upper="0.0" velocity="0.08" effort="20"/>
    <mimic joint="left_finger_joint" multiplier="-1" offset="0"/>
  </joint>
  <link name="right_finger">
    <inertial>
      <origin xyz="0 -0.005 0.02" rpy="0 0 0"/>
      <mass value="0.05"/>
      <inertia ixx="7.08333e-06" iyy="8.33333e-06" izz="2.08333e-06" ixy="0" ixz="0" iyz="0"/>
    </inertial>
    <collision>
      <origin xyz="0 -0.005 0.02"/>
      <geometry>
        <box size="0.02 0.01 0.04"/>
      </geometry>
    </collision>
  </link>
  <joint name="index_joint" type="revolute">
    <parent link="hand"/>
    <child link="index"/>
    <origin xyz="0 0.05 0.02" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-0.5" upper="1.0" velocity="2.0" effort="20"/>
  </joint>
  <link name="index">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="4.25e-06" iyy="4.25e-06" izz="5e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="thumb_joint" type="revolute">
    <parent link="hand"/>
    <child link="thumb"/>
    <origin xyz="0 -0.05 0.02" rpy="0 0 0"/>
    <axis xyz="0.6 0 0.8"/>
    <limit lower="-1.0" upper="0.9" velocity="1.5" effort="20"/>
    <mimic joint="index_joint" multiplier="-1.5" offset="0.2"/>
  </joint>
  <link name="thumb">
    <inertial>
      <origin xyz="0 0 0.02" rpy="0 0 0"/>
      <mass value="0.03"/>
      <inertia ixx="4.25e-06" iyy="4.25e-06" izz="5e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="thumb_tip_joint" type="revolute">
    <parent link="thumb"/>
    <child link="thumb_tip"/>
    <origin xyz="0 0 0.04" rpy="0 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.0" upper="1.0" velocity="1.0" effort="20"/>
  </joint>
  <link name="thumb_tip">
    <inertial>
      <origin xyz="0 0 0.01" rpy="0 0 0"/>
      <mass value="0.01"/>
      <inertia ixx="4.16667e-07" iyy="4.16667e-07" izz="1.66667e-07" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>
  <joint name="grasp_joint" type="fixed">
    <parent link="hand"/>
    <child link="grasp"/>
    <origin xyz="0 0 0.08"/>
  </joint>
  <link name="grasp"/>
</robot>
