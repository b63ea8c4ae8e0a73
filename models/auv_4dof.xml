<!-- 4-DOF AUV: the same vehicle on three world slides (x, y, z) and a yaw hinge about the
     vertical through the body origin. Roll and pitch do not exist here; the model isolates
     the effect of freeing them (docs/model.md section 8). The body is shared with auv.xml
     through auv_body.xml. qpos = [x, y, z, psi] with psi continuous (a hinge angle never wraps).
-->
<mujoco model="auv_4dof">
  <include file="auv_common.xml"/>
  <include file="scene.xml"/>

  <worldbody>
    <body name="auv" childclass="auv">
      <!-- Slides first, then the hinge: the slide axes stay world-fixed. -->
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="yaw" type="hinge" axis="0 0 1" pos="0 0 0"/>
      <include file="auv_body.xml"/>
    </body>
  </worldbody>

  <keyframe>
    <key name="neutral" qpos="0 0 0 0" qvel="0 0 0 0"/>
  </keyframe>
</mujoco>
