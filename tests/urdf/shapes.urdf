<?xml version="1.0"?>
<!-- Every <collision> primitive, with origins that are not the identity, on
     a chain with a fixed joint and a prismatic joint, and a second branch:
     the fixture of tests/urdf_collision.rs. The mesh is never loaded. -->
<robot name="shapes">
  <link name="base_link">
    <collision>
      <origin xyz="0.05 0 -0.05" rpy="0 0 0.3"/>
      <geometry>
        <box size="0.4 0.2 0.1"/>
      </geometry>
    </collision>
  </link>

  <joint name="j1" type="revolute">
    <parent link="base_link"/>
    <child link="link1"/>
    <origin xyz="0 0 0.1" rpy="0 0 0.5"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="10"/>
  </joint>
  <link name="link1">
    <collision>
      <origin xyz="0.1 0 0.15" rpy="0 0.2 0"/>
      <geometry>
        <cylinder radius="0.05" length="0.3"/>
      </geometry>
    </collision>
  </link>

  <joint name="cover_joint" type="fixed">
    <parent link="link1"/>
    <child link="cover"/>
    <origin xyz="0 0.1 0.2" rpy="0.3 0 0"/>
  </joint>
  <link name="cover">
    <collision>
      <origin xyz="0 0 0.05"/>
      <geometry>
        <sphere radius="0.04"/>
      </geometry>
    </collision>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.3" rpy="1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" velocity="1" effort="10"/>
  </joint>
  <link name="link2">
    <collision>
      <origin xyz="0.2 0 0" rpy="0 1.5707963267948966 0"/>
      <geometry>
        <capsule radius="0.03" length="0.3"/>
      </geometry>
    </collision>
    <collision>
      <origin xyz="0.4 0.02 0" rpy="0.1 0.2 0.3"/>
      <geometry>
        <box size="0.06 0.08 0.1"/>
      </geometry>
    </collision>
  </link>

  <joint name="j3" type="prismatic">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0.45 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="0" upper="0.2" velocity="0.5" effort="10"/>
  </joint>
  <link name="link3">
    <collision>
      <origin xyz="0.05 0 0"/>
      <geometry>
        <sphere radius="0.025"/>
      </geometry>
    </collision>
    <collision>
      <geometry>
        <mesh filename="package://shapes/meshes/gripper.stl"/>
      </geometry>
    </collision>
  </link>

  <joint name="k1" type="revolute">
    <parent link="base_link"/>
    <child link="arm_b"/>
    <origin xyz="0 -0.4 0.1"/>
    <axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" velocity="1" effort="10"/>
  </joint>
  <link name="arm_b">
    <collision>
      <origin xyz="0 0 0.25"/>
      <geometry>
        <cylinder radius="0.04" length="0.5"/>
      </geometry>
    </collision>
  </link>
</robot>
