<?xml version="1.0"?>
<!-- The seed robot of problems/trinal16.toml as URDF, equal to it in kinematics and
     dynamics (tests/urdf.rs checks both and that this file is what it generates).
     One link per joint, its frame aligned with space at the zero configuration and
     on the joint's axis; the tool and wrist frames are links on fixed joints.
     Effort is not used by trident and not stated: 0. -->
<robot name="trinal16" version="1.2">
  <link name="base"/>

  <joint name="j0" type="prismatic">
    <parent link="base"/>
    <child link="link0"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" velocity="0.2" acceleration="0.5" effort="0"/>
  </joint>
  <link name="link0">
    <inertial>
      <origin xyz="0 0 -0.05"/>
      <mass value="10"/>
      <inertia ixx="0.08125" iyy="0.0125" izz="0.08125" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j1" type="revolute">
    <parent link="link0"/>
    <child link="link1"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link1">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="4"/>
      <inertia ixx="0.0158333" iyy="0.0158333" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j2" type="revolute">
    <parent link="link1"/>
    <child link="link2"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link2">
    <inertial>
      <origin xyz="0 0 0.1"/>
      <mass value="4"/>
      <inertia ixx="0.0158333" iyy="0.0158333" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j3" type="revolute">
    <parent link="link2"/>
    <child link="link3"/>
    <origin xyz="0 0 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link3">
    <inertial>
      <origin xyz="0 0 0.095"/>
      <mass value="3"/>
      <inertia ixx="0.0109" iyy="0.0109" izz="0.00375" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j4" type="revolute">
    <parent link="link3"/>
    <child link="link4"/>
    <origin xyz="0 0 0.19"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link4">
    <inertial>
      <origin xyz="0 -0.05 0.12"/>
      <mass value="5"/>
      <inertia ixx="0.0312917" iyy="0.0275873" izz="0.00995439" ixy="0" ixz="0" iyz="0.00889053"/>
    </inertial>
  </link>

  <joint name="j5" type="revolute">
    <parent link="link4"/>
    <child link="link5"/>
    <origin xyz="0 -0.1 0.24"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link5">
    <inertial>
      <origin xyz="0 -0.075 0.135"/>
      <mass value="12"/>
      <inertia ixx="0.1029" iyy="0.0821689" izz="0.0357311" ixy="0" ixz="0" iyz="0.037316"/>
    </inertial>
  </link>

  <joint name="j6" type="revolute">
    <parent link="link5"/>
    <child link="link6"/>
    <origin xyz="0 0 0.38"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link6">
    <inertial>
      <origin xyz="0 0 0.12"/>
      <mass value="4"/>
      <inertia ixx="0.0217" iyy="0.0217" izz="0.005" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j7" type="revolute">
    <parent link="link6"/>
    <child link="link7"/>
    <origin xyz="0 0 0.24"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link7">
    <inertial>
      <origin xyz="0 -0.05 0.1"/>
      <mass value="4"/>
      <inertia ixx="0.0191667" iyy="0.0163333" izz="0.00783333" ixy="0" ixz="0" iyz="0.00566667"/>
    </inertial>
  </link>

  <joint name="j8" type="revolute">
    <parent link="link7"/>
    <child link="link8"/>
    <origin xyz="0 -0.1 0.2"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05" upper="3.05" velocity="1" acceleration="2" effort="0"/>
  </joint>
  <link name="link8">
    <inertial>
      <origin xyz="0 0 0.095"/>
      <mass value="2"/>
      <inertia ixx="0.00726667" iyy="0.00726667" izz="0.0025" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j9" type="revolute">
    <parent link="link8"/>
    <child link="link9"/>
    <origin xyz="0 0 0.19"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.6" upper="2.6" velocity="1" acceleration="2" effort="0"/>
  </joint>
  <link name="link9">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="1.5"/>
      <inertia ixx="0.0017375" iyy="0.0017375" izz="0.001875" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j10" type="revolute">
    <parent link="link9"/>
    <child link="link10"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-3.05" upper="3.05" velocity="1" acceleration="2" effort="0"/>
  </joint>
  <link name="link10">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="1.5"/>
      <inertia ixx="0.0121875" iyy="0.0121875" izz="0.001875" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j11" type="revolute">
    <parent link="link5"/>
    <child link="link11"/>
    <origin xyz="0 -0.33 0.19"/>
    <axis xyz="1 0 0"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link11">
    <inertial>
      <origin xyz="0 -0.12 0"/>
      <mass value="4"/>
      <inertia ixx="0.0217" iyy="0.005" izz="0.0217" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j12" type="revolute">
    <parent link="link11"/>
    <child link="link12"/>
    <origin xyz="0 -0.24 0"/>
    <axis xyz="0 0 1"/>
    <limit lower="-2.8" upper="2.8" velocity="0.6" acceleration="1.5" effort="0"/>
  </joint>
  <link name="link12">
    <inertial>
      <origin xyz="0 -0.125 0"/>
      <mass value="3"/>
      <inertia ixx="0.0175" iyy="0.00375" izz="0.0175" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j13" type="revolute">
    <parent link="link12"/>
    <child link="link13"/>
    <origin xyz="0 -0.25 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.05" upper="3.05" velocity="1" acceleration="2" effort="0"/>
  </joint>
  <link name="link13">
    <inertial>
      <origin xyz="0 0 0.02"/>
      <mass value="2"/>
      <inertia ixx="0.00151667" iyy="0.00151667" izz="0.0025" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j14" type="revolute">
    <parent link="link13"/>
    <child link="link14"/>
    <origin xyz="0 0 0.04"/>
    <axis xyz="0 1 0"/>
    <limit lower="-2.6" upper="2.6" velocity="1" acceleration="2" effort="0"/>
  </joint>
  <link name="link14">
    <inertial>
      <origin xyz="0 0 0.04"/>
      <mass value="1.5"/>
      <inertia ixx="0.0017375" iyy="0.0017375" izz="0.001875" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="j15" type="revolute">
    <parent link="link14"/>
    <child link="link15"/>
    <origin xyz="0 0 0"/>
    <axis xyz="0 0 -1"/>
    <limit lower="-3.05" upper="3.05" velocity="1" acceleration="2" effort="0"/>
  </joint>
  <link name="link15">
    <inertial>
      <origin xyz="0 0 0.15"/>
      <mass value="1.5"/>
      <inertia ixx="0.0121875" iyy="0.0121875" izz="0.001875" ixy="0" ixz="0" iyz="0"/>
    </inertial>
  </link>

  <joint name="W2_mount" type="fixed">
    <parent link="link7"/>
    <child link="W2"/>
    <origin xyz="0 -0.1 0.39"/>
  </joint>
  <link name="W2"/>

  <joint name="E2_mount" type="fixed">
    <parent link="link10"/>
    <child link="E2"/>
    <origin xyz="0 0 0.3"/>
  </joint>
  <link name="E2"/>

  <joint name="W3_mount" type="fixed">
    <parent link="link12"/>
    <child link="W3"/>
    <origin xyz="0 -0.25 0.04"/>
  </joint>
  <link name="W3"/>

  <joint name="E3_mount" type="fixed">
    <parent link="link15"/>
    <child link="E3"/>
    <origin xyz="0 0 0.3"/>
  </joint>
  <link name="E3"/>
</robot>
