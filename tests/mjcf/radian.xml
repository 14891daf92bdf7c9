<!-- Radians, an Euler sequence mixing rotating and fixed axes, limits only
     where `limited` says so (autolimits off), inertias from geoms throughout,
     and reference positions (`ref`) on a hinge, a slide and the hinge after it. -->
<mujoco model="radian">
  <compiler angle="radian" eulerseq="ZyX" autolimits="false" inertiafromgeom="true"/>
  <option gravity="0 -1 -9"/>
  <worldbody>
    <body name="a" euler="0.3 -0.2 0.5">
      <joint name="a1" axis="1 1 0" limited="true" range="-1 2" ref="0.4"/>
      <inertial pos="0 0 0" mass="100" diaginertia="1 1 1"/>
      <geom type="capsule" size="0.05 0.2" pos="0 0 0.2"/>
      <body name="b" pos="0 0 0.4" quat="0.9 0.1 -0.3 0.2">
        <joint name="b1" type="slide" axis="0 0 1" limited="true" range="-0.2 0.3" ref="0.1"/>
        <joint name="b2" axis="0 1 0" pos="0.1 0 0" limited="false" ref="-0.7"/>
        <geom type="box" size="0.05 0.1 0.15" euler="1 0.5 -0.3"/>
        <geom type="box" fromto="0 0 0 0.1 0.2 0.05" size="0.02"/>
        <site name="b_tip" pos="0 0 0.3" euler="0.1 0.2 0.3"/>
        <site name="b_axis" type="capsule" fromto="0.1 0 0 0.1 0.2 0.3" size="0.01"/>
      </body>
    </body>
  </worldbody>
</mujoco>
