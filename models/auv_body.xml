<!-- The vehicle's body content: inertia, visual hull, sites and the chase camera.

     Included inside <body name="auv"> by auv.xml (free joint) and auv_4dof.xml (three world
     slides and a yaw hinge), so both models carry the same vehicle. Body frame: x forward,
     y port, z up (FLU); the body origin is the centre of buoyancy and the hydrodynamic
     reference point (docs/model.md section 8).

     The inertial values are the defaults of armftc.model.params.AUVParams (the single source of
     truth): armftc writes params.mass, params.inertia and params.cg into the compiled model,
     and tests/test_models.py checks that the numbers here equal those defaults.
     All geoms are visual only (class "visual": group 2, no mass, no collisions).
-->
<mujoco>
  <inertial pos="0 0 -0.061" mass="10" diaginertia="10 30 30"/>

  <!-- Hull: a 1.6 m torpedo along body x (nose tip x = +0.78, tail tip x = -0.82). -->
  <geom name="hull" class="visual" type="cylinder" size="0.12 0.55" pos="0 0 0"
        zaxis="1 0 0"/>
  <geom name="nose" class="visual" type="ellipsoid" size="0.23 0.12 0.12" pos="0.55 0 0"/>
  <geom name="tail_cone" class="visual" type="mesh" mesh="tail_cone"/>
  <geom name="camera_window" class="window" size="0.05 0.04 0.03" pos="0.7 0 -0.04"/>
  <geom name="mast" class="visual" type="box" size="0.06 0.012 0.05" pos="0.15 0 0.16"/>

  <!-- Cruciform tail fins, x = -0.78 .. -0.62 on the tail cone. Each fin spans radius
       0.045 .. 0.21 m, so its root sits in the cone along its whole chord (the cone's radius
       is 0.048 m at the trailing edge x = -0.78 and 0.098 m at the leading edge x = -0.62). -->
  <geom name="fin_top" class="fin" size="0.08 0.006 0.0825" pos="-0.7 0 0.1275"/>
  <geom name="fin_bottom" class="fin" size="0.08 0.006 0.0825" pos="-0.7 0 -0.1275"/>
  <geom name="fin_port" class="fin" size="0.08 0.0825 0.006" pos="-0.7 0.1275 0"/>
  <geom name="fin_starboard" class="fin" size="0.08 0.0825 0.006" pos="-0.7 -0.1275 0"/>

  <!-- Thruster housings (visual only): main propeller shroud, two tunnel thrusters for sway
       and two for heave. -->
  <geom name="shroud" class="thruster" size="0.07 0.03" pos="-0.84 0 0" zaxis="1 0 0"/>
  <geom name="hub" class="thruster" type="sphere" size="0.03" pos="-0.87 0 0"/>
  <geom name="tunnel_sway_bow" class="thruster" size="0.045 0.123" pos="0.38 0 0"
        zaxis="0 1 0"/>
  <geom name="tunnel_sway_stern" class="thruster" size="0.045 0.123" pos="-0.38 0 0"
        zaxis="0 1 0"/>
  <geom name="tunnel_heave_bow" class="thruster" size="0.045 0.123" pos="0.22 0 0"/>
  <geom name="tunnel_heave_stern" class="thruster" size="0.045 0.123" pos="-0.22 0 0"/>

  <!-- Where the thrust acts: the body-frame command [X, Y, Z, 0, 0, N] is applied at the
       origin. The thruster sites mark the housings for visualisation. -->
  <site name="thrust_origin" class="auv" type="sphere" size="0.02" pos="0 0 0"/>
  <site name="thruster_surge" class="thruster_site" pos="-0.87 0 0" zaxis="1 0 0"/>
  <site name="thruster_sway_bow" class="thruster_site" pos="0.38 0 0" zaxis="0 1 0"/>
  <site name="thruster_sway_stern" class="thruster_site" pos="-0.38 0 0" zaxis="0 1 0"/>
  <site name="thruster_heave_bow" class="thruster_site" pos="0.22 0 0"/>
  <site name="thruster_heave_stern" class="thruster_site" pos="-0.22 0 0"/>
  <site name="cg" class="auv" type="sphere" size="0.015" pos="0 0 -0.061" rgba="0 0.6 1 1"/>

  <!-- Chase camera: behind and above, following the centre of mass with a world-fixed
       orientation (trackcom), so the vehicle's continuous spin does not spin the view. -->
  <camera name="chase" mode="trackcom" pos="-3.2 0 1.2" xyaxes="0 -1 0 0.351 0 0.936"
          fovy="50"/>
</mujoco>
