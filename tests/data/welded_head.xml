<!-- A hinge at the ankle and a 5 kg head welded 0.6 m above it, the offset
     in the weld itself (MJCF nested bodies): the ground-check bound test. -->
<mujoco model="welded_head">
  <worldbody>
    <body name="foot" pos="0 0 0">
      <inertial pos="0.07 0 0.0125" mass="1" diaginertia="1e-9 1e-9 1e-9"/>
      <body name="shank" pos="0 0 0.025">
        <joint name="q1" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1e-9" diaginertia="1e-12 1e-12 1e-12"/>
        <body name="head" pos="0 0 0.6">
          <inertial pos="0 0 0" mass="5" diaginertia="1e-9 1e-9 1e-9"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator><motor joint="q1"/></actuator>
</mujoco>
