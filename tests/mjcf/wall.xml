<mujoco model="wall">
  <worldbody>
    <geom name="wall" type="box" pos="0 0.6 0.5" size="0.5 0.05 0.5"/>
    <body name="l1" pos="0 0 0.5">
      <joint name="j1" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.05"/>
      <body name="l2" pos="0.4 0 0">
        <joint name="j2" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.05"/>
      </body>
    </body>
  </worldbody>
</mujoco>
