<!-- A free-floating body (a free joint) carrying two arms, beside a door on a
     hinge fixed to the world: the floating base of an MJCF, checked against
     MuJoCo by tests/oracle/mujoco_check.py. The torso is written turned 30°
     about z, so the base's yaw, pitch and roll are a turn from it. -->
<mujoco model="floating">
  <compiler angle="radian"/>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1"/>
    <body name="torso" pos="0.1 -0.2 1.0" quat="0.9659258262890683 0 0 0.25881904510252074">
      <freejoint name="root"/>
      <inertial pos="0.02 0 0.05" mass="20" diaginertia="0.6 0.5 0.4"/>
      <geom type="box" size="0.15 0.1 0.2"/>
      <site name="chest" pos="0.15 0 0.1"/>
      <body name="l1" pos="0 0.15 0.1">
        <joint name="l1" axis="0 1 0" range="-2 2"/>
        <inertial pos="0.1 0 0" mass="2" diaginertia="0.01 0.02 0.02"/>
        <body name="l2" pos="0.2 0 0">
          <joint name="l2" axis="0 0 1" range="-2 2"/>
          <inertial pos="0.1 0 0.01" mass="1" diaginertia="0.005 0.01 0.01"/>
          <site name="tool_l" pos="0.2 0 0"/>
        </body>
      </body>
      <body name="r1" pos="0 -0.15 0.1">
        <joint name="r1" axis="0 1 0"/>
        <inertial pos="0.1 0 0" mass="2" diaginertia="0.01 0.02 0.02"/>
        <site name="tool_r" pos="0.2 0 0"/>
      </body>
    </body>
    <body name="door" pos="1 0 0.5">
      <joint name="hinge" axis="0 0 1"/>
      <inertial pos="0 0.2 0" mass="3" diaginertia="0.1 0.1 0.1"/>
    </body>
  </worldbody>
</mujoco>
