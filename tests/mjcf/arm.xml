<!-- A hand-written arm for the MJCF import: default classes (nested, by
     childclass and class) from an included file, angles in degrees (MuJoCo's
     default), every orientation, two joints in one body, a slide joint inside
     a <frame>, a body welded to its parent, inertias written and from geoms,
     armature (by class and by joint), sites, and a contact exclusion. -->
<mujoco model="arm">
  <option gravity="0 0 -9.81"/>
  <include file="arm_defaults.xml"/>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <site name="origin" pos="0.1 0 0"/>
    <body name="base" pos="0 0 0.1" euler="0 0 30" childclass="arm">
      <joint name="yaw" axis="0 0 1"/>
      <geom type="cylinder" size="0.05 0.05"/>
      <body name="upper" pos="0 0 0.1" xyaxes="0 1 0 -1 0.2 0">
        <joint name="shoulder" axis="0 1 0" range="-90 90"/>
        <joint name="shoulder_roll" class="roll" pos="0 0 0.02"/>
        <inertial pos="0 0 0.15" quat="1 0.2 0 0" mass="1.5" diaginertia="0.02 0.021 0.003"/>
        <geom type="capsule" fromto="0 0 0 0 0 0.3" size="0.04"/>
        <body name="fore" pos="0 0 0.3" axisangle="1 0 0 20">
          <joint name="elbow" axis="0 1 1" pos="0 0 0.01" armature="0.25"/>
          <geom class="link"/>
          <geom type="box" size="0.02 0.03 0.04" pos="0 0 0.1" euler="10 20 30" mass="0.3"/>
          <frame pos="0 0 0.25" euler="0 90 0">
            <body name="slider">
              <joint name="extend" type="slide" axis="1 0 0" range="-0.05 0.1" armature="0.5"/>
              <inertial pos="0.01 0 0" mass="0.2" fullinertia="0.001 0.002 0.0015 0.0001 0 0.00005"/>
              <site name="tool" pos="0.05 0 0" zaxis="1 1 0"/>
              <geom type="sphere" size="0.03"/>
            </body>
          </frame>
          <body name="wrist" pos="0 0.05 0.2">
            <geom type="ellipsoid" size="0.02 0.03 0.01" class="visual"/>
            <site name="camera_mount" quat="0 1 0 0"/>
          </body>
        </body>
      </body>
    </body>
    <body name="side" pos="0.5 0 0">
      <joint name="side_hinge" axis="1 0 0" limited="false"/>
      <geom type="box" size="0.1 0.02 0.02" density="500"/>
      <geom type="cylinder" fromto="0 0 0 0.1 0.05 0" size="0.01"/>
      <site name="side_tip" pos="0.1 0 0"/>
    </body>
  </worldbody>
  <contact>
    <exclude body1="base" body2="fore"/>
  </contact>
</mujoco>
