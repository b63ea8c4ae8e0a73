<!-- The BlueROV2 Heavy's body content: inertia, visual hull, thruster sites and the chase
     camera.

     Included inside <body name="auv" childclass="auv"> by bluerov2_heavy.xml (free joint) and
     bluerov2_heavy_4dof.xml (three world slides and a yaw hinge), exactly like auv_body.xml
     for the paper vehicle. Body frame: x forward, y port, z up (FLU); the body origin is the
     centre of buoyancy and the hydrodynamic reference point, and the CG is 0.01 m below it.

     Inertia: 13.5 kg, principal moments about the CG 0.26 / 0.23 / 0.37 kg m^2 (body axes).
     armftc.vehicles.vehicle.Vehicle.load writes its AUVParams (mass, inertia, CG, gravity) over these
     numbers in the compiled model, as for every model.

     Visual hull (all geoms visual only: class "visual" or its children "fin", "thruster",
     "window" of auv_common.xml: group 2, no mass, no collisions; materials of
     bluerov2_common.xml). Geom types are box, cylinder, sphere and ellipsoid only, all of
     which armftc.viz.shapes.hull_shapes maps to Rerun. Overall 0.458 m long (side panels,
     x = -0.229 .. 0.229), 0.56 m wide (vertical-thruster clamps, y = -0.28 .. 0.28) and
     0.265 m high (frame, z = -0.15 .. 0.115; the vertical thrusters' hubs stay inside).
       - two black side panels (y = +-0.163, 12 mm thick), an open frame with rounded corners:
         top, middle and bottom bars, front and rear posts, corner discs;
       - a black horizontal centre panel (z = -0.046) between them: the electronics tube sits
         on it, the battery tube and the four horizontal thrusters hang below it;
       - a clear acrylic 4" electronics tube (r = 0.057 m, 0.30 m over its flanges) with the
         electronics tray inside, aluminium flanges, a front acrylic dome with the camera
         (class "window") behind it on a mount at the tray's front, and a black rear end cap
         with cable penetrators and the tether penetrator;
       - a 3" aluminium battery tube (r = 0.044 m) below the centre panel, with clamps;
       - the blue top buoyancy foam block between the side panels, top edges rounded;
       - two front lights on the centre panel;
       - eight thruster housings (r = 0.05 m, half-length 0.045 m) centred on the sites
         t1..t8, each with an orange ring and hub on the face it thrusts towards (the site's
         +z): the horizontal ones bolted under the centre panel, the vertical ones clamped in
         brackets on the side panels' middle bars.
-->
<mujoco>
  <inertial pos="0 0 -0.01" mass="13.5" diaginertia="0.26 0.23 0.37"/>

  <!-- Side panels: an open frame (outer x = -0.229 .. 0.229, z = -0.15 .. 0.115) of 30 mm
       bars, rounded at the corners by discs of radius 0.03 (axis y). -->
  <geom name="panel_r_top" class="fin" size="0.199 0.006 0.015" pos="0 -0.163 0.1"/>
  <geom name="panel_r_mid" class="fin" size="0.199 0.006 0.015" pos="0 -0.163 -0.01"/>
  <geom name="panel_r_bottom" class="fin" size="0.199 0.006 0.015" pos="0 -0.163 -0.135"/>
  <geom name="panel_r_front" class="fin" size="0.015 0.006 0.1025" pos="0.214 -0.163 -0.0175"/>
  <geom name="panel_r_rear" class="fin" size="0.015 0.006 0.1025" pos="-0.214 -0.163 -0.0175"/>
  <geom name="panel_r_corner_ft" class="fin" type="cylinder" size="0.03 0.006"
        pos="0.199 -0.163 0.085" zaxis="0 1 0"/>
  <geom name="panel_r_corner_fb" class="fin" type="cylinder" size="0.03 0.006"
        pos="0.199 -0.163 -0.12" zaxis="0 1 0"/>
  <geom name="panel_r_corner_rt" class="fin" type="cylinder" size="0.03 0.006"
        pos="-0.199 -0.163 0.085" zaxis="0 1 0"/>
  <geom name="panel_r_corner_rb" class="fin" type="cylinder" size="0.03 0.006"
        pos="-0.199 -0.163 -0.12" zaxis="0 1 0"/>
  <geom name="panel_l_top" class="fin" size="0.199 0.006 0.015" pos="0 0.163 0.1"/>
  <geom name="panel_l_mid" class="fin" size="0.199 0.006 0.015" pos="0 0.163 -0.01"/>
  <geom name="panel_l_bottom" class="fin" size="0.199 0.006 0.015" pos="0 0.163 -0.135"/>
  <geom name="panel_l_front" class="fin" size="0.015 0.006 0.1025" pos="0.214 0.163 -0.0175"/>
  <geom name="panel_l_rear" class="fin" size="0.015 0.006 0.1025" pos="-0.214 0.163 -0.0175"/>
  <geom name="panel_l_corner_ft" class="fin" type="cylinder" size="0.03 0.006"
        pos="0.199 0.163 0.085" zaxis="0 1 0"/>
  <geom name="panel_l_corner_fb" class="fin" type="cylinder" size="0.03 0.006"
        pos="0.199 0.163 -0.12" zaxis="0 1 0"/>
  <geom name="panel_l_corner_rt" class="fin" type="cylinder" size="0.03 0.006"
        pos="-0.199 0.163 0.085" zaxis="0 1 0"/>
  <geom name="panel_l_corner_rb" class="fin" type="cylinder" size="0.03 0.006"
        pos="-0.199 0.163 -0.12" zaxis="0 1 0"/>

  <!-- Centre panel, z = -0.05 .. -0.042, between the side panels' inner faces. -->
  <geom name="center_panel" class="fin" size="0.2 0.157 0.004" pos="0 0 -0.046"/>

  <!-- Electronics tube along x, axis at z = 0.015 (resting on the centre panel). -->
  <geom name="main_tube" class="visual" type="cylinder" material="acrylic" size="0.057 0.135"
        pos="0 0 0.015" zaxis="1 0 0"/>
  <geom name="electronics_tray" class="visual" type="box" material="pcb"
        size="0.12 0.035 0.022" pos="-0.01 0 0.015"/>
  <geom name="main_flange_front" class="visual" type="cylinder" material="aluminium"
        size="0.061 0.0075" pos="0.1425 0 0.015" zaxis="1 0 0"/>
  <geom name="main_flange_rear" class="visual" type="cylinder" material="aluminium"
        size="0.061 0.0075" pos="-0.1425 0 0.015" zaxis="1 0 0"/>
  <geom name="front_dome" class="visual" type="ellipsoid" material="acrylic"
        size="0.05 0.054 0.054" pos="0.15 0 0.015"/>
  <geom name="camera_window" class="window" size="0.014 0.02 0.02" pos="0.16 0 0.015"/>
  <geom name="camera_mount" class="visual" type="box" material="pcb" size="0.0225 0.015 0.012"
        pos="0.1325 0 0.015"/>
  <geom name="end_cap" class="fin" type="cylinder" size="0.057 0.005" pos="-0.155 0 0.015"
        zaxis="1 0 0"/>
  <geom name="penetrator_1" class="visual" type="cylinder" material="aluminium"
        size="0.006 0.01" pos="-0.17 0 0.047" zaxis="1 0 0"/>
  <geom name="penetrator_2" class="visual" type="cylinder" material="aluminium"
        size="0.006 0.01" pos="-0.17 0.028 0.031" zaxis="1 0 0"/>
  <geom name="penetrator_3" class="visual" type="cylinder" material="aluminium"
        size="0.006 0.01" pos="-0.17 -0.028 0.031" zaxis="1 0 0"/>
  <geom name="penetrator_4" class="visual" type="cylinder" material="aluminium"
        size="0.006 0.01" pos="-0.17 0.028 -0.001" zaxis="1 0 0"/>
  <geom name="penetrator_5" class="visual" type="cylinder" material="aluminium"
        size="0.006 0.01" pos="-0.17 -0.028 -0.001" zaxis="1 0 0"/>
  <geom name="tether_penetrator" class="fin" type="cylinder" size="0.009 0.014"
        pos="-0.174 0 0.015" zaxis="1 0 0"/>
  <geom name="main_tube_cradle_front" class="fin" size="0.012 0.045 0.008"
        pos="0.08 0 -0.036"/>
  <geom name="main_tube_cradle_rear" class="fin" size="0.012 0.045 0.008"
        pos="-0.08 0 -0.036"/>

  <!-- Battery tube along x under the centre panel, axis at z = -0.092. -->
  <geom name="battery_tube" class="visual" type="cylinder" material="aluminium"
        size="0.044 0.1" pos="0 0 -0.092" zaxis="1 0 0"/>
  <geom name="battery_cap_front" class="fin" type="cylinder" size="0.046 0.008"
        pos="0.108 0 -0.092" zaxis="1 0 0"/>
  <geom name="battery_cap_rear" class="fin" type="cylinder" size="0.046 0.008"
        pos="-0.108 0 -0.092" zaxis="1 0 0"/>
  <geom name="battery_clamp_front" class="fin" type="cylinder" size="0.048 0.007"
        pos="0.06 0 -0.092" zaxis="1 0 0"/>
  <geom name="battery_clamp_rear" class="fin" type="cylinder" size="0.048 0.007"
        pos="-0.06 0 -0.092" zaxis="1 0 0"/>

  <!-- Top buoyancy foam, z = 0.06 .. 0.115 between the side panels, top edges rounded. -->
  <geom name="foam" class="visual" type="box" material="foam" size="0.2 0.157 0.02"
        pos="0 0 0.08"/>
  <geom name="foam_top" class="visual" type="box" material="foam" size="0.2 0.142 0.0075"
        pos="0 0 0.1075"/>
  <geom name="foam_edge_r" class="visual" type="cylinder" material="foam" size="0.015 0.2"
        pos="0 -0.142 0.1" zaxis="1 0 0"/>
  <geom name="foam_edge_l" class="visual" type="cylinder" material="foam" size="0.015 0.2"
        pos="0 0.142 0.1" zaxis="1 0 0"/>

  <!-- Front lights on the centre panel, pointing forward. -->
  <geom name="light_r" class="visual" type="cylinder" material="aluminium" size="0.013 0.02"
        pos="0.185 -0.095 -0.029" zaxis="1 0 0"/>
  <geom name="light_r_lens" class="visual" type="cylinder" material="lamp" size="0.011 0.002"
        pos="0.2055 -0.095 -0.029" zaxis="1 0 0"/>
  <geom name="light_l" class="visual" type="cylinder" material="aluminium" size="0.013 0.02"
        pos="0.185 0.095 -0.029" zaxis="1 0 0"/>
  <geom name="light_l_lens" class="visual" type="cylinder" material="lamp" size="0.011 0.002"
        pos="0.2055 0.095 -0.029" zaxis="1 0 0"/>

  <!-- Thrusters: housing (class "thruster") centred on its site, propeller ring, nozzle
       and hub on the face towards the forward thrust (site +z). -->
  <!-- t1 front-right: forward thrust along 1 1 0 -->
  <geom name="t1_housing" class="thruster" size="0.05 0.045" pos="0.156 -0.111 -0.095" zaxis="1 1 0"/>
  <geom name="t1_ring" class="thruster" material="prop" size="0.052 0.005" pos="0.185 -0.082 -0.095" zaxis="1 1 0"/>
  <geom name="t1_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="0.1882 -0.0788 -0.095" zaxis="1 1 0"/>
  <geom name="t1_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="0.1878 -0.0792 -0.095" zaxis="1 1 0"/>
  <geom name="t1_mount" class="fin" size="0.02 0.02 0.008" pos="0.156 -0.111 -0.052"/>
  <!-- t2 front-left: forward thrust along 1 -1 0 -->
  <geom name="t2_housing" class="thruster" size="0.05 0.045" pos="0.156 0.111 -0.095" zaxis="1 -1 0"/>
  <geom name="t2_ring" class="thruster" material="prop" size="0.052 0.005" pos="0.185 0.082 -0.095" zaxis="1 -1 0"/>
  <geom name="t2_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="0.1882 0.0788 -0.095" zaxis="1 -1 0"/>
  <geom name="t2_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="0.1878 0.0792 -0.095" zaxis="1 -1 0"/>
  <geom name="t2_mount" class="fin" size="0.02 0.02 0.008" pos="0.156 0.111 -0.052"/>
  <!-- t3 rear-right: forward thrust along -1 1 0 -->
  <geom name="t3_housing" class="thruster" size="0.05 0.045" pos="-0.156 -0.111 -0.095" zaxis="-1 1 0"/>
  <geom name="t3_ring" class="thruster" material="prop" size="0.052 0.005" pos="-0.185 -0.082 -0.095" zaxis="-1 1 0"/>
  <geom name="t3_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="-0.1882 -0.0788 -0.095" zaxis="-1 1 0"/>
  <geom name="t3_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="-0.1878 -0.0792 -0.095" zaxis="-1 1 0"/>
  <geom name="t3_mount" class="fin" size="0.02 0.02 0.008" pos="-0.156 -0.111 -0.052"/>
  <!-- t4 rear-left: forward thrust along -1 -1 0 -->
  <geom name="t4_housing" class="thruster" size="0.05 0.045" pos="-0.156 0.111 -0.095" zaxis="-1 -1 0"/>
  <geom name="t4_ring" class="thruster" material="prop" size="0.052 0.005" pos="-0.185 0.082 -0.095" zaxis="-1 -1 0"/>
  <geom name="t4_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="-0.1882 0.0788 -0.095" zaxis="-1 -1 0"/>
  <geom name="t4_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="-0.1878 0.0792 -0.095" zaxis="-1 -1 0"/>
  <geom name="t4_mount" class="fin" size="0.02 0.02 0.008" pos="-0.156 0.111 -0.052"/>
  <!-- t5 vertical front-right: forward thrust along 0 0 1 -->
  <geom name="t5_housing" class="thruster" size="0.05 0.045" pos="0.12 -0.218 -0.01" zaxis="0 0 1"/>
  <geom name="t5_ring" class="thruster" material="prop" size="0.052 0.005" pos="0.12 -0.218 0.031" zaxis="0 0 1"/>
  <geom name="t5_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="0.12 -0.218 0.0355" zaxis="0 0 1"/>
  <geom name="t5_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="0.12 -0.218 0.035" zaxis="0 0 1"/>
  <geom name="t5_clamp" class="fin" type="cylinder" size="0.062 0.007" pos="0.12 -0.218 -0.01"/>
  <geom name="t5_bracket" class="fin" size="0.035 0.03 0.007" pos="0.12 -0.193 -0.01"/>
  <!-- t6 vertical front-left: forward thrust along 0 0 -1 -->
  <geom name="t6_housing" class="thruster" size="0.05 0.045" pos="0.12 0.218 -0.01" zaxis="0 0 -1"/>
  <geom name="t6_ring" class="thruster" material="prop" size="0.052 0.005" pos="0.12 0.218 -0.051" zaxis="0 0 -1"/>
  <geom name="t6_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="0.12 0.218 -0.0555" zaxis="0 0 -1"/>
  <geom name="t6_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="0.12 0.218 -0.055" zaxis="0 0 -1"/>
  <geom name="t6_clamp" class="fin" type="cylinder" size="0.062 0.007" pos="0.12 0.218 -0.01"/>
  <geom name="t6_bracket" class="fin" size="0.035 0.03 0.007" pos="0.12 0.193 -0.01"/>
  <!-- t7 vertical rear-right: forward thrust along 0 0 -1 -->
  <geom name="t7_housing" class="thruster" size="0.05 0.045" pos="-0.12 -0.218 -0.01" zaxis="0 0 -1"/>
  <geom name="t7_ring" class="thruster" material="prop" size="0.052 0.005" pos="-0.12 -0.218 -0.051" zaxis="0 0 -1"/>
  <geom name="t7_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="-0.12 -0.218 -0.0555" zaxis="0 0 -1"/>
  <geom name="t7_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="-0.12 -0.218 -0.055" zaxis="0 0 -1"/>
  <geom name="t7_clamp" class="fin" type="cylinder" size="0.062 0.007" pos="-0.12 -0.218 -0.01"/>
  <geom name="t7_bracket" class="fin" size="0.035 0.03 0.007" pos="-0.12 -0.193 -0.01"/>
  <!-- t8 vertical rear-left: forward thrust along 0 0 1 -->
  <geom name="t8_housing" class="thruster" size="0.05 0.045" pos="-0.12 0.218 -0.01" zaxis="0 0 1"/>
  <geom name="t8_ring" class="thruster" material="prop" size="0.052 0.005" pos="-0.12 0.218 0.031" zaxis="0 0 1"/>
  <geom name="t8_nozzle" class="thruster" material="nozzle" size="0.041 0.002" pos="-0.12 0.218 0.0355" zaxis="0 0 1"/>
  <geom name="t8_hub" class="thruster" type="ellipsoid" material="prop" size="0.016 0.016 0.028" pos="-0.12 0.218 0.035" zaxis="0 0 1"/>
  <geom name="t8_clamp" class="fin" type="cylinder" size="0.062 0.007" pos="-0.12 0.218 -0.01"/>
  <geom name="t8_bracket" class="fin" size="0.035 0.03 0.007" pos="-0.12 0.193 -0.01"/>

  <!-- Thruster sites t1..t8: the T200 thrusters, each site's +z the direction of forward
       (positive) thrust; the actuators of bluerov2_actuators.xml apply their force there.
       Horizontal positions from the thrust allocation of von Benzon et al., "An Open-Source
       Benchmark Simulator: Control of a BlueROV2 Underwater Robot", J. Mar. Sci. Eng.
       10(12):1898, 2022, public simulator code: l = (156, 111, 85) mm, NED, origin at the
       CG, 45 degree vectored; vertical (120, 218, 0) mm. Here in FLU, shifted by 0.01 m
       because our origin is the CB, 0.01 m above the CG: every z is 0.01 m lower
       (NED +0.085 below the CG -> -0.085 - 0.01 = -0.095; 0 -> -0.01). The up/down choice of the vertical
       thrusters' forward direction (diagonal pairs t5/t8 up, t6/t7 down) is armftc's, so
       that heave capacity is symmetric. -->
  <site name="t1" class="thruster_site" pos="0.156 -0.111 -0.095" zaxis="1 1 0"/>
  <site name="t2" class="thruster_site" pos="0.156 0.111 -0.095" zaxis="1 -1 0"/>
  <site name="t3" class="thruster_site" pos="-0.156 -0.111 -0.095" zaxis="-1 1 0"/>
  <site name="t4" class="thruster_site" pos="-0.156 0.111 -0.095" zaxis="-1 -1 0"/>
  <site name="t5" class="thruster_site" pos="0.12 -0.218 -0.01" zaxis="0 0 1"/>
  <site name="t6" class="thruster_site" pos="0.12 0.218 -0.01" zaxis="0 0 -1"/>
  <site name="t7" class="thruster_site" pos="-0.12 -0.218 -0.01" zaxis="0 0 -1"/>
  <site name="t8" class="thruster_site" pos="-0.12 0.218 -0.01" zaxis="0 0 1"/>

  <!-- Where armftc's body-frame command acts (the origin), and the centre of gravity. -->
  <site name="thrust_origin" class="auv" type="sphere" size="0.02" pos="0 0 0"/>
  <site name="cg" class="auv" type="sphere" size="0.015" pos="0 0 -0.01" rgba="0 0.6 1 1"/>

  <!-- Chase camera for a 0.5 m vehicle: 1.6 m behind and 0.6 m above, looking at it, with a
       world-fixed orientation that follows the centre of mass (trackcom). -->
  <camera name="chase" mode="trackcom" pos="-1.6 0 0.6" xyaxes="0 -1 0 0.351 0 0.936"
          fovy="50"/>
</mujoco>
