<!-- Shared settings of the AUV models: compiler, physics options, default classes, assets.

     Included at the top level of auv.xml and auv_4dof.xml (an <include> inserts the children
     of this file's <mujoco> element). Physics: gravity on, no contacts (the vehicle never
     touches anything), no fluid model (density and viscosity 0: armftc applies the
     hydrodynamics of docs/model.md section 8 itself, added mass included), and the
     semi-implicit Euler integrator, the one that the mj_step1 / mj_step2 split used by
     armftc.plants.mujoco.MujocoPlant supports exactly (RK4 silently falls back to Euler there).
-->
<mujoco>
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <option timestep="0.001" integrator="Euler" gravity="0 0 -9.81" density="0" viscosity="0">
    <flag contact="disable"/>
  </option>
  <!-- Each MjData's arena (stack and constraints) is 64 KB instead of MuJoCo's default of
       about 13 MB: with contacts off a step uses at most 0.5 KB of it, and the default's
       page-aligned allocations made many vehicles stepped in turn (the lockstep engine)
       evict each other from the caches (10.5 against 6.3 us a step for 256 vehicles). The
       arena's size changes no number a step computes. -->
  <size memory="64K"/>

  <default>
    <default class="auv">
      <joint damping="0" armature="0" frictionloss="0"/>
      <site group="3" rgba="1 0.5 0 1"/>
      <default class="visual">
        <geom group="2" contype="0" conaffinity="0" mass="0" density="0" material="hull"/>
        <default class="fin">
          <geom type="box" material="fin"/>
        </default>
        <default class="thruster">
          <geom type="cylinder" material="thruster"/>
        </default>
        <default class="window">
          <geom type="ellipsoid" material="window"/>
        </default>
      </default>
      <default class="thruster_site">
        <site type="cylinder" size="0.045 0.005" group="4" rgba="1 0.3 0 0.5"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hull" rgba="0.95 0.6 0.1 1" specular="0.6" shininess="0.6"/>
    <material name="fin" rgba="0.15 0.15 0.17 1" specular="0.3"/>
    <material name="thruster" rgba="0.25 0.25 0.28 1" specular="0.5" shininess="0.4"/>
    <material name="window" rgba="0.1 0.2 0.3 0.8" specular="1" shininess="1"/>
    <!-- Tail cone: the convex hull of two 32-vertex rings (hull radius 0.12 m at x = -0.55 m,
         where the hull cylinder ends, and 0.035 m at x = -0.82 m, inside the shroud); MuJoCo
         has no cone primitive. 32 segments so the cone meets the round cylinder without a
         faceted step. -->
    <mesh name="tail_cone" vertex="
      -0.55 0.1200 0   -0.55 0.1177 0.0234   -0.55 0.1109 0.0459   -0.55 0.0998 0.0667
      -0.55 0.0849 0.0849   -0.55 0.0667 0.0998   -0.55 0.0459 0.1109   -0.55 0.0234 0.1177
      -0.55 0 0.1200   -0.55 -0.0234 0.1177   -0.55 -0.0459 0.1109   -0.55 -0.0667 0.0998
      -0.55 -0.0849 0.0849   -0.55 -0.0998 0.0667   -0.55 -0.1109 0.0459   -0.55 -0.1177 0.0234
      -0.55 -0.1200 0   -0.55 -0.1177 -0.0234   -0.55 -0.1109 -0.0459   -0.55 -0.0998 -0.0667
      -0.55 -0.0849 -0.0849   -0.55 -0.0667 -0.0998   -0.55 -0.0459 -0.1109   -0.55 -0.0234 -0.1177
      -0.55 0 -0.1200   -0.55 0.0234 -0.1177   -0.55 0.0459 -0.1109   -0.55 0.0667 -0.0998
      -0.55 0.0849 -0.0849   -0.55 0.0998 -0.0667   -0.55 0.1109 -0.0459   -0.55 0.1177 -0.0234
      -0.82 0.0350 0   -0.82 0.0343 0.0068   -0.82 0.0323 0.0134   -0.82 0.0291 0.0194
      -0.82 0.0247 0.0247   -0.82 0.0194 0.0291   -0.82 0.0134 0.0323   -0.82 0.0068 0.0343
      -0.82 0 0.0350   -0.82 -0.0068 0.0343   -0.82 -0.0134 0.0323   -0.82 -0.0194 0.0291
      -0.82 -0.0247 0.0247   -0.82 -0.0291 0.0194   -0.82 -0.0323 0.0134   -0.82 -0.0343 0.0068
      -0.82 -0.0350 0   -0.82 -0.0343 -0.0068   -0.82 -0.0323 -0.0134   -0.82 -0.0291 -0.0194
      -0.82 -0.0247 -0.0247   -0.82 -0.0194 -0.0291   -0.82 -0.0134 -0.0323   -0.82 -0.0068 -0.0343
      -0.82 0 -0.0350   -0.82 0.0068 -0.0343   -0.82 0.0134 -0.0323   -0.82 0.0194 -0.0291
      -0.82 0.0247 -0.0247   -0.82 0.0291 -0.0194   -0.82 0.0323 -0.0134   -0.82 0.0343 -0.0068"/>
  </asset>
</mujoco>
