<!--
  HuREx knee exoskeleton: thigh on a prescribed sagittal hip hinge, shank on the knee
  hinge, a 0.02 m pulley fixed to the shank, and two Bowden cables pulled by Festo
  DMSP-40-300N pneumatic muscles (PMAs) mounted on the thigh.

  Units: SI and radians throughout. Values written here are the nominal ones; the
  Python model builder (hurex_mj/plant/model.py) overwrites the parametrised ones (masses,
  lengths, friction, limits, pulley radius, timestep) from hurex_mj.physics.params.TwinParams.
  Sources and derivations: README.md beside this file.

  Angle convention (paper eq 1, G sin(theta_k + theta_h)): both hinges turn about +y, so
  theta_h + theta_k is the shank's angle from hanging vertically. Positive theta_k is
  knee flexion (the foot swings backward, -x); positive theta_h is hip extension.
-->
<mujoco model="hurex_knee">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81">
    <!-- No contacts: the leg hangs in the gait trainer's frame; the knee limit is a joint limit. -->
    <flag contact="disable"/>
  </option>

  <default>
    <default class="hurex">
      <geom contype="0" conaffinity="0" group="1"/>
      <default class="pma_visual">
        <geom type="cylinder" size="0.02 0.15" rgba="0.15 0.35 0.75 1" group="2"/>
      </default>
      <default class="pma">
        <!-- One Festo DMSP-40-300N: state act = (air from supply kg, air to exhaust kg,
             absolute pressure Pa); the last element makes the force. The pneumatic
             callbacks (hurex_mj/plant/callbacks.py) give act_dot (eq 7-8), gain and bias (eq 10).
             A cable only pulls: forcerange keeps the tendon force <= 0. -->
        <general dyntype="user" gaintype="user" biastype="user" actdim="3"
                 ctrlrange="-1 1" forcerange="-100000 0" actearly="false"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="thigh" pos="0 0 0.95" childclass="hurex">
      <!-- Thigh: uniform rod 7 kg, 0.42 m (assumed; affects only the hip drive torque). -->
      <inertial pos="0 0 -0.21" mass="7" diaginertia="0.1029 0.1029 0.0100"/>
      <joint name="hip" type="hinge" axis="0 1 0" range="-1.6 1.6" limited="false"/>
      <geom name="thigh_cuff" type="capsule" fromto="0 0 -0.02 0 0 -0.40" size="0.055" rgba="0.85 0.70 0.60 0.6"/>
      <geom name="thigh_frame" type="box" pos="0 0.07 -0.21" size="0.012 0.006 0.20" rgba="0.75 0.75 0.78 1"/>
      <!-- PMA visuals: flexor (index 0) behind the thigh, extensor (index 1) in front. -->
      <geom name="flexor_pma_visual" class="pma_visual" pos="-0.085 0 -0.19"/>
      <geom name="extensor_pma_visual" class="pma_visual" pos="0.085 0 -0.19"/>
      <site name="flexor_pma_end" pos="-0.085 0 -0.34" size="0.006"/>
      <site name="extensor_pma_end" pos="0.085 0 -0.34" size="0.006"/>
      <body name="shank" pos="0 0 -0.42">
        <!-- Shank + foot + device as a uniform rod (paper eq 2): mass m at L/2,
             I_yy = m L^2/12 about the centre, so J = m L^2/3 about the knee. -->
        <inertial pos="0 0 -0.225" mass="4" diaginertia="0.0675 0.0675 0.0050"/>
        <joint name="knee" type="hinge" axis="0 1 0" range="-1.5 1.5" damping="10"/>
        <geom name="shank_cuff" type="capsule" fromto="0 0 -0.03 0 0 -0.40" size="0.045" rgba="0.85 0.70 0.60 0.6"/>
        <geom name="shank_frame" type="box" pos="0 0.07 -0.20" size="0.012 0.006 0.19" rgba="0.75 0.75 0.78 1"/>
        <geom name="foot" type="box" pos="0.05 0 -0.43" size="0.10 0.04 0.025" rgba="0.30 0.30 0.32 1"/>
        <body name="pulley">
          <!-- Pulley r = 0.02 m (paper eq 6) fixed to the shank; its mass is part of
               the shank's m (eq 2), so it carries no inertia of its own. -->
          <geom name="pulley_disc" type="cylinder" size="0.02 0.012" pos="0 0.07 0" euler="1.5707963 0 0" rgba="0.9 0.6 0.1 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- Ideal Bowden cables on the pulley: length = coef * theta_k, so the moment arm is r.
         A pulling (negative) force on the flexor cable (coef -r) gives +r F to theta_k. -->
    <fixed name="flexor_cable">
      <joint joint="knee" coef="-0.02"/>
    </fixed>
    <fixed name="extensor_cable">
      <joint joint="knee" coef="0.02"/>
    </fixed>
  </tendon>

  <actuator>
    <general name="flexor_pma" class="pma" tendon="flexor_cable"/>
    <general name="extensor_pma" class="pma" tendon="extensor_cable"/>
    <!-- Hip drive: the twin's control callback writes the computed torque (N m) that makes
         the hip follow the prescribed theta_h(t). -->
    <motor name="hip_drive" joint="hip" gear="1" ctrlrange="-10000 10000"/>
  </actuator>
</mujoco>
