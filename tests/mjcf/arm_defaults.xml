<!-- The default classes of arm.xml, which includes this file. -->
<mujoco>
  <default>
    <joint damping="0" armature="0.01"/>
    <geom density="800"/>
    <default class="arm">
      <joint range="-170 170"/>
      <geom rgba=".5 .5 .5 1"/>
      <default class="roll">
        <joint axis="1 0 0" range="-45 45"/>
      </default>
      <default class="link">
        <geom type="capsule" size="0.03 0.08" pos="0 0 0.08"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="1"/>
      </default>
    </default>
  </default>
</mujoco>
