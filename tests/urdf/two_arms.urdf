<?xml version="1.0"?>
<!-- Two planar arms side by side on a slab, their links capsules and
     cylinders in <collision>: the robot of two_arms.toml, where the left
     tool is sent through the right arm and only the URDF's collision
     shapes keep them apart. -->
<robot name="two_arms">
  <link name="base_link">
    <collision>
      <origin xyz="0 0 -0.05"/>
      <geometry>
        <box size="0.3 1.0 0.1"/>
      </geometry>
    </collision>
  </link>

  <joint name="left_shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="left_upper"/>
    <origin xyz="0 0.3 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="10"/>
  </joint>
  <link name="left_upper">
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <capsule radius="0.04" length="0.4"/>
      </geometry>
    </collision>
  </link>

  <joint name="left_elbow" type="revolute">
    <parent link="left_upper"/>
    <child link="left_fore"/>
    <origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="10"/>
  </joint>
  <link name="left_fore">
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.04" length="0.3"/>
      </geometry>
    </collision>
  </link>

  <joint name="left_tool_joint" type="fixed">
    <parent link="left_fore"/>
    <child link="left_tool"/>
    <origin xyz="0.3 0 0"/>
  </joint>
  <link name="left_tool"/>

  <joint name="right_shoulder" type="revolute">
    <parent link="base_link"/>
    <child link="right_upper"/>
    <origin xyz="0 -0.3 0.1"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="10"/>
  </joint>
  <link name="right_upper">
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <capsule radius="0.04" length="0.4"/>
      </geometry>
    </collision>
  </link>

  <joint name="right_elbow" type="revolute">
    <parent link="right_upper"/>
    <child link="right_fore"/>
    <origin xyz="0.4 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.5" upper="2.5" velocity="1.5" effort="10"/>
  </joint>
  <link name="right_fore">
    <collision>
      <origin xyz="0.15 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <cylinder radius="0.04" length="0.3"/>
      </geometry>
    </collision>
  </link>

  <joint name="right_tool_joint" type="fixed">
    <parent link="right_fore"/>
    <child link="right_tool"/>
    <origin xyz="0.3 0 0"/>
  </joint>
  <link name="right_tool"/>
</robot>
