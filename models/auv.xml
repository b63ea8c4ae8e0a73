<!-- 6-DOF AUV: a free body in the underwater scene (docs/model.md section 8).

     The body "auv" (inertia, visual hull, sites, chase camera) is shared with auv_4dof.xml
     through auv_body.xml. qpos = [x, y, z, qw, qx, qy, qz] of the body origin (the centre
     of buoyancy), qvel = [world linear velocity of the origin, body angular velocity].
-->
<mujoco model="auv">
  <include file="auv_common.xml"/>
  <include file="scene.xml"/>

  <worldbody>
    <body name="auv" childclass="auv">
      <freejoint name="root"/>
      <include file="auv_body.xml"/>
    </body>
  </worldbody>

  <keyframe>
    <!-- Neutral trim: at the origin, level, at rest (B = W, CG below the origin). -->
    <key name="neutral" qpos="0 0 0 1 0 0 0" qvel="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
