<!--
  Quarter-car of paper Fig. 1 / eq. (1): topology, names and looks only.
  Every number marked PLACEHOLDER is overwritten by mjcf/quarter_car.py (beside this file) from
  designer.parameters.QuarterCar (Table 1) for each run; see mjcf/README.md.
-->
<mujoco model="quarter_car">
  <compiler angle="radian"/>

  <!-- PLACEHOLDER timestep and gravity; RK4 because it is exact to ~1e-9 m here and
       because the control delay line lives in Python (see README). -->
  <option timestep="0.0001" integrator="RK4" gravity="0 0 -9.8"/>

  <visual>
    <global offwidth="960" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35"
             width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="4 4"/>
    <material name="chassis" rgba="0.2 0.45 0.8 1"/>
    <material name="wheel" rgba="0.12 0.12 0.12 1"/>
    <material name="road" rgba="0.55 0.5 0.4 1"/>
  </asset>

  <worldbody>
    <light pos="0 -2 3" dir="0 1 -1"/>
    <geom name="floor" type="plane" size="3 3 0.1" pos="0 0 -0.3" material="grid"
          contype="0" conaffinity="0"/>

    <!-- The road: a kinematic slide joint whose position and velocity the rollout writes
         each step (a mocap body would hide its velocity from the tyre damper). The huge
         armature makes the tyre force unable to move it within a step. -->
    <body name="road" pos="0 0 0">
      <joint name="road_z" type="slide" axis="0 0 1" armature="1"/>  <!-- PLACEHOLDER armature -->
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>
      <geom name="road_patch" type="box" size="0.4 0.3 0.02" pos="0 0 -0.02" material="road"
            contype="0" conaffinity="0"/>
    </body>

    <!-- Unsprung mass m_u: wheel assembly. -->
    <body name="wheel" pos="0 0 0.3">
      <joint name="unsprung_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- PLACEHOLDER mass -->
      <geom name="tyre" type="cylinder" size="0.3 0.1" euler="1.5708 0 0" material="wheel"
            contype="0" conaffinity="0"/>
    </body>

    <!-- Sprung mass m_s: the car body. -->
    <body name="chassis" pos="0 0 0.9">
      <joint name="sprung_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- PLACEHOLDER mass -->
      <site name="chassis_centre"/>
      <geom name="body_shell" type="box" size="0.5 0.35 0.15" material="chassis"
            contype="0" conaffinity="0"/>
    </body>
  </worldbody>

  <tendon>
    <!-- Length z_s - z_u: the passive suspension k_s, c_s (eq. (1)). -->
    <fixed name="suspension" stiffness="1" damping="1" springlength="0">  <!-- PLACEHOLDER k_s, c_s -->
      <joint joint="sprung_z" coef="1"/>
      <joint joint="unsprung_z" coef="-1"/>
    </fixed>
    <!-- Length z_u - z_r: the tyre k_t, c_t; its velocity includes the road's. -->
    <fixed name="tyre" stiffness="1" damping="1" springlength="0">  <!-- PLACEHOLDER k_t, c_t -->
      <joint joint="unsprung_z" coef="1"/>
      <joint joint="road_z" coef="-1"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- The active force u between the masses: +u on the body, -u on the wheel. Its command
         arrives through the rollout's control history buffer, tau late. -->
    <motor name="active_force" tendon="suspension" gear="1" ctrllimited="false"/>
  </actuator>

  <sensor>
    <!-- Read after each mj_step: the step's first forward pass evaluates them at t_k and
         RK4's later stages skip sensors, so they hold the sprung acceleration and the force at
         t_k without a forward pass of their own (qacc after the step is a later stage's).
         framelinacc reads like an accelerometer: z'' - g_z. -->
    <framelinacc name="sprung_accel" objtype="site" objname="chassis_centre"/>
    <actuatorfrc name="active_force" actuator="active_force"/>
  </sensor>
</mujoco>
