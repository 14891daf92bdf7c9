<!-- A 7-joint arm in MuJoCo's format (MJCF), as MuJoCo Menagerie writes
     its arms: default classes (joint kinds by class, capsules by default,
     a visual class), bodies placed along z, inertias from the geoms
     (MuJoCo's inertiafromgeom) where no <inertial> is written, and the end
     effector a site. problems/arm7_reach.toml moves its tool.
         trident joints problems/arm7.xml -->
<mujoco model="arm7">
  <compiler angle="radian"/>
  <option gravity="0 0 -9.81"/>
  <default>
    <default class="arm">
      <joint axis="0 0 1" range="-2.8 2.8" damping="0.5"/>
      <geom type="capsule" size="0.045" density="1500"/>
      <default class="pitch">
        <joint axis="0 1 0" range="-1.9 1.9"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2"/>
      </default>
    </default>
  </default>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.05"/>
    <body name="base" childclass="arm">
      <geom type="cylinder" fromto="0 0 0 0 0 0.1" size="0.08"/>
      <body name="link1" pos="0 0 0.1">
        <joint name="j1"/>
        <inertial pos="0 0 0.1" mass="3" diaginertia="0.02 0.02 0.006"/>
        <geom fromto="0 0 0.05 0 0 0.2"/>
        <body name="link2" pos="0 0 0.25">
          <joint name="j2" class="pitch"/>
          <geom fromto="0 0 0.05 0 0 0.3"/>
          <body name="link3" pos="0 0 0.35">
            <joint name="j3"/>
            <geom fromto="0 0 0.05 0 0 0.25"/>
            <body name="link4" pos="0 0 0.3">
              <joint name="j4" class="pitch"/>
              <geom fromto="0 0 0.05 0 0 0.25" size="0.04"/>
              <body name="link5" pos="0 0 0.3">
                <joint name="j5"/>
                <geom fromto="0 0 0.05 0 0 0.15" size="0.035"/>
                <body name="link6" pos="0 0 0.2">
                  <joint name="j6" class="pitch"/>
                  <geom type="sphere" size="0.04" pos="0 0 0.03"/>
                  <body name="link7" pos="0 0 0.1">
                    <joint name="j7"/>
                    <geom type="box" size="0.03 0.05 0.015" pos="0 0 0.02" density="800"/>
                    <geom type="ellipsoid" size="0.04 0.06 0.01" pos="0 0 0.04" class="visual"/>
                    <site name="tool" pos="0 0 0.08"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
