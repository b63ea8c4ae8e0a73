<!-- 6-DOF BlueROV2 Heavy (Blue Robotics): a free body in the underwater scene, with eight
     T200 thrusters as actuators.

     The body "auv" (inertia, visual hull, thruster sites, chase camera) is shared with
     bluerov2_heavy_4dof.xml through bluerov2_body.xml, and the actuators t1..t8 through
     bluerov2_actuators.xml. Compiler, options, default classes and the paper vehicle's
     materials come from auv_common.xml, the BlueROV2's materials from bluerov2_common.xml.
     qpos = [x, y, z, qw, qx, qy, qz] of the body origin (the centre of buoyancy),
     qvel = [world linear velocity of the origin, body angular velocity].
-->
<mujoco model="bluerov2_heavy">
  <include file="auv_common.xml"/>
  <include file="bluerov2_common.xml"/>
  <include file="scene.xml"/>

  <worldbody>
    <body name="auv" childclass="auv">
      <freejoint name="root"/>
      <include file="bluerov2_body.xml"/>
    </body>
  </worldbody>

  <include file="bluerov2_actuators.xml"/>

  <keyframe>
    <!-- At the origin, level, at rest. The preset vehicle is 0.98 N heavy in water
         (W = 132.4 N, B = 131.5 N), so from here it sinks slowly unless held. -->
    <key name="neutral" qpos="0 0 0 1 0 0 0" qvel="0 0 0 0 0 0" act="0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
