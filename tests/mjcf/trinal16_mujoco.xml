<!-- problems/trinal16.urdf as MuJoCo 4.1 compiles and saves it (mujoco.mj_saveLastXML), for tests/mjcf.rs; MuJoCo writes six significant digits. -->
<mujoco model="trinal16">
  <compiler angle="radian"/>

  <worldbody>
    <body name="link0">
      <inertial pos="0 0 -0.05" quat="0.707107 0.707107 0 0" mass="10" diaginertia="0.08125 0.08125 0.0125"/>
      <joint name="j0" type="slide" range="-1 1" axis="0 1 0"/>
      <body name="link1">
        <inertial pos="0 0 0.1" mass="4" diaginertia="0.0158333 0.0158333 0.005"/>
        <joint name="j1" range="-2.8 2.8"/>
        <body name="link2" pos="0 0 0.2">
          <inertial pos="0 0 0.1" mass="4" diaginertia="0.0158333 0.0158333 0.005"/>
          <joint name="j2" range="-2.8 2.8" axis="1 0 0"/>
          <body name="link3" pos="0 0 0.2">
            <inertial pos="0 0 0.095" mass="3" diaginertia="0.0109 0.0109 0.00375"/>
            <joint name="j3" range="-2.8 2.8"/>
            <body name="link4" pos="0 0 0.19">
              <inertial pos="0 -0.05 0.12" quat="0.980581 0.196116 0 0" mass="5" diaginertia="0.0312917 0.0312917 0.00625001"/>
              <joint name="j4" range="-2.8 2.8" axis="0 1 0"/>
              <body name="link5" pos="0 -0.1 0.24">
                <inertial pos="0 -0.075 0.135" quat="0.968028 0.250841 0 0" mass="12" diaginertia="0.1029 0.1029 0.015"/>
                <joint name="j5" range="-2.8 2.8" axis="1 0 0"/>
                <body name="link6" pos="0 0 0.38">
                  <inertial pos="0 0 0.12" mass="4" diaginertia="0.0217 0.0217 0.005"/>
                  <joint name="j6" range="-2.8 2.8" axis="1 0 0"/>
                  <body name="link7" pos="0 0 0.24">
                    <inertial pos="0 -0.05 0.1" quat="0.973249 0.229753 0 0" mass="4" diaginertia="0.0191667 0.0191666 0.00499999"/>
                    <joint name="j7" range="-2.8 2.8" axis="0 1 0"/>
                    <body name="link8" pos="0 -0.1 0.2">
                      <inertial pos="0 0 0.095" mass="2" diaginertia="0.00726667 0.00726667 0.0025"/>
                      <joint name="j8" range="-3.05 3.05"/>
                      <body name="link9" pos="0 0 0.19">
                        <inertial pos="0 0 0.04" quat="0.5 0.5 -0.5 0.5" mass="1.5" diaginertia="0.001875 0.0017375 0.0017375"/>
                        <joint name="j9" range="-2.6 2.6" axis="1 0 0"/>
                        <body name="link10">
                          <inertial pos="0 0 0.15" mass="1.5" diaginertia="0.0121875 0.0121875 0.001875"/>
                          <joint name="j10" range="-3.05 3.05"/>
                          <frame pos="0 0 0.3"/>
                        </body>
                      </body>
                    </body>
                    <frame pos="0 -0.1 0.39"/>
                  </body>
                </body>
                <body name="link11" pos="0 -0.33 0.19">
                  <inertial pos="0 -0.12 0" quat="0.707107 0.707107 0 0" mass="4" diaginertia="0.0217 0.0217 0.005"/>
                  <joint name="j11" range="-2.8 2.8" axis="1 0 0"/>
                  <body name="link12" pos="0 -0.24 0">
                    <inertial pos="0 -0.125 0" quat="0.707107 0.707107 0 0" mass="3" diaginertia="0.0175 0.0175 0.00375"/>
                    <joint name="j12" range="-2.8 2.8"/>
                    <body name="link13" pos="0 -0.25 0">
                      <inertial pos="0 0 0.02" quat="0.5 0.5 -0.5 0.5" mass="2" diaginertia="0.0025 0.00151667 0.00151667"/>
                      <joint name="j13" range="-3.05 3.05" axis="0 0 -1"/>
                      <body name="link14" pos="0 0 0.04">
                        <inertial pos="0 0 0.04" quat="0.5 0.5 -0.5 0.5" mass="1.5" diaginertia="0.001875 0.0017375 0.0017375"/>
                        <joint name="j14" range="-2.6 2.6" axis="0 1 0"/>
                        <body name="link15">
                          <inertial pos="0 0 0.15" mass="1.5" diaginertia="0.0121875 0.0121875 0.001875"/>
                          <joint name="j15" range="-3.05 3.05" axis="0 0 -1"/>
                          <frame pos="0 0 0.3"/>
                        </body>
                      </body>
                    </body>
                    <frame pos="0 -0.25 0.04"/>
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
