<mujoco model="zebra_tailed_lizard">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.0005" integrator="implicitfast" gravity="0 0 -9.81">
    <flag energy="enable"/>
  </option>
  <size memory="4M"/>
  <visual>
    <global offwidth="640" offheight="480"/>
    <map znear="0.01" zfar="50"/>
    <scale framelength="0.01" framewidth="0.001" contactwidth="0.002" contactheight="0.001" forcewidth="0.001"/>
  </visual>
  <default>
    <joint solreflimit="0.001 1" solimplimit="0.99 0.999 0.001"/>
    <geom contype="1" conaffinity="0" condim="3" friction="1 0.005 0.0001" solref="0.002 1" rgba="0.70 0.63 0.50 1"/>
    <site rgba="1 0 0 1" group="4"/>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.45 0.40 0.35" rgb2="0.40 0.35 0.30" width="256" height="256"/>
    <texture name="sandtex" type="2d" builtin="flat" rgb1="0.86 0.78 0.60" rgb2="0.82 0.74 0.56" mark="random" random="0.2" markrgb="0.7 0.6 0.45" width="256" height="256"/>
    <material name="board" texture="grid" texrepeat="40 40" reflectance="0"/>
    <material name="sand" texture="sandtex" texrepeat="40 40" reflectance="0"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 1" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="box" pos="-24.75 0 -0.05" size="25.25 1 0.05" material="board" contype="0" conaffinity="1" friction="1 0.005 0.0001"/>
    <geom name="bed_surface" type="box" pos="25.25 0 -0.0005" size="24.75 1 0.0005" material="sand" contype="0" conaffinity="0"/>
    <geom name="bed_bottom" type="box" pos="25.25 0 -0.17" size="24.75 1 0.05" contype="0" conaffinity="1" friction="1 0.005 0.0001" rgba="0 0 0 0"/>
    <body name="trunk" pos="0 0 0.03">
      <freejoint name="root"/>
      <camera name="side" pos="0 -0.35 0.06" xyaxes="1 0 0 0 0.17 1" mode="trackcom"/>
      
      <geom name="trunk_geom" type="ellipsoid" size="0.025 0.0077 0.0049" mass="0.00616" rgba="0.76 0.70 0.55 1"/>
      <geom name="head_geom" type="capsule" fromto="0.025 0 0.00049 0.047 0 0.00049" size="0.0049" mass="0.0011" rgba="0.72 0.66 0.52 1"/>
      <geom name="tail_geom" type="capsule" fromto="-0.025 0 0 -0.108456 0 0.02236197" size="0.0035" mass="0.0011" rgba="0.80 0.74 0.60 1"/>
      <site name="N" pos="0.025 0 0.0049" size="0.001"/>
      <site name="CoM" pos="0 0 0.0049" size="0.001"/>
      <site name="P" pos="-0.022 0 0.0049" size="0.001"/>
      
      <body name="thigh_R" pos="-0.022 -0.007 0" euler="-0.8726646 0 0">
        <joint name="hip_add_R" type="hinge" axis="1 0 0" range="-0.6 0.6" armature="3e-08" damping="0"/>
        <joint name="hip_flex_R" type="hinge" axis="0 -0.7660444 0.6427876" range="-1.2 1.2" armature="3e-08" damping="0"/>
        <site name="H_R" pos="0 0 0" size="0.001"/>
        <geom name="thigh_R_geom" type="capsule" fromto="0 0 0 0.01131371 0 -0.01131371" size="0.0015" mass="0.000385" contype="0" conaffinity="0"/>
        <body name="shank_R" pos="0.01131371 0 -0.01131371">
          <joint name="knee_R" type="hinge" axis="0 -1 0" range="-1 1.2" armature="3e-08" damping="0"/>
          <site name="K_R" pos="0 0 0" size="0.001"/>
          <geom name="shank_R_geom" type="capsule" fromto="0 0 0 -0.01484924 0 -0.01484924" size="0.00125" mass="0.000242" contype="0" conaffinity="0"/>
          <body name="metatarsus_R" pos="-0.01484924 0 -0.01484924">
            <joint name="ankle_R" type="hinge" axis="0 -1 0" range="-1.2 0.9" armature="2e-09" damping="0"/>
            <site name="A_R" pos="0 0 0" size="0.001"/>
            <geom name="metatarsus_R_geom" type="capsule" fromto="0 0 0 0.009781476 0 -0.002079117" size="0.0011" mass="7.7e-05" rgba="0.55 0.45 0.35 1"/>
            <body name="phalanx_R" pos="0.009781476 0 -0.002079117">
              <joint name="mp_R" type="hinge" axis="0 -1 0" range="-0.05 1.2" armature="5e-08" damping="0"/>
              <site name="MP_R" pos="0 0 0" size="0.001"/>
              <geom name="phalanx_R_geom" type="capsule" fromto="0 0 0 0.005819978 0 -0.001237075" size="0.00075" mass="4.4e-05" rgba="0.55 0.45 0.35 1"/>
              <body name="toe_R" pos="0.005819978 0 -0.001237075">
                <joint name="pp_R" type="hinge" axis="0 -1 0" range="-0.05 1.2" armature="5e-08" damping="0"/>
                <site name="PP_R" pos="0 0 0" size="0.001"/>
                <geom name="toe_R_geom" type="capsule" fromto="0 0 0 0.01080853 0 -0.002297424" size="0.0005" mass="2.2e-05" rgba="0.55 0.45 0.35 1"/>
                <site name="T_R" pos="0.01080853 0 -0.002297424" size="0.001"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="thigh_L" pos="-0.022 0.007 0" euler="0.8726646 0 0">
        <joint name="hip_add_L" type="hinge" axis="-1 0 0" range="-0.6 0.6" armature="3e-08" damping="0"/>
        <joint name="hip_flex_L" type="hinge" axis="-0 -0.7660444 -0.6427876" range="-1.2 1.2" armature="3e-08" damping="0"/>
        <site name="H_L" pos="0 0 0" size="0.001"/>
        <geom name="thigh_L_geom" type="capsule" fromto="0 0 0 0.01131371 0 -0.01131371" size="0.0015" mass="0.000385" contype="0" conaffinity="0"/>
        <body name="shank_L" pos="0.01131371 0 -0.01131371">
          <joint name="knee_L" type="hinge" axis="0 -1 0" range="-1 1.2" armature="3e-08" damping="0"/>
          <site name="K_L" pos="0 0 0" size="0.001"/>
          <geom name="shank_L_geom" type="capsule" fromto="0 0 0 -0.01484924 0 -0.01484924" size="0.00125" mass="0.000242" contype="0" conaffinity="0"/>
          <body name="metatarsus_L" pos="-0.01484924 0 -0.01484924">
            <joint name="ankle_L" type="hinge" axis="0 -1 0" range="-1.2 0.9" armature="2e-09" damping="0"/>
            <site name="A_L" pos="0 0 0" size="0.001"/>
            <geom name="metatarsus_L_geom" type="capsule" fromto="0 0 0 0.009781476 0 -0.002079117" size="0.0011" mass="7.7e-05" rgba="0.55 0.45 0.35 1"/>
            <body name="phalanx_L" pos="0.009781476 0 -0.002079117">
              <joint name="mp_L" type="hinge" axis="0 -1 0" range="-0.05 1.2" armature="5e-08" damping="0"/>
              <site name="MP_L" pos="0 0 0" size="0.001"/>
              <geom name="phalanx_L_geom" type="capsule" fromto="0 0 0 0.005819978 0 -0.001237075" size="0.00075" mass="4.4e-05" rgba="0.55 0.45 0.35 1"/>
              <body name="toe_L" pos="0.005819978 0 -0.001237075">
                <joint name="pp_L" type="hinge" axis="0 -1 0" range="-0.05 1.2" armature="5e-08" damping="0"/>
                <site name="PP_L" pos="0 0 0" size="0.001"/>
                <geom name="toe_L_geom" type="capsule" fromto="0 0 0 0.01080853 0 -0.002297424" size="0.0005" mass="2.2e-05" rgba="0.55 0.45 0.35 1"/>
                <site name="T_L" pos="0.01080853 0 -0.002297424" size="0.001"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="upperarm_R" pos="0.022 -0.006545 0" euler="-0.5235988 0 0">
        <joint name="shoulder_add_R" type="hinge" axis="1 0 0" range="-0.6 0.6" armature="3e-08"/>
        <joint name="shoulder_flex_R" type="hinge" axis="0 -0.5 0.8660254" range="-1.2 1.2" armature="3e-08"/>
        <geom name="upperarm_R_geom" type="capsule" fromto="0 0 0 -0.003726994 0 -0.01390933" size="0.0012" mass="0.000275" contype="0" conaffinity="0"/>
        <body name="forearm_R" pos="-0.003726994 0 -0.01390933">
          <joint name="elbow_R" type="hinge" axis="0 -1 0" range="-1 1" armature="3e-08"/>
          <geom name="forearm_R_geom" type="capsule" fromto="0 0 0 0.003354295 0 -0.0125184" size="0.001" mass="0.00022" contype="0" conaffinity="0"/>
          <geom name="forefoot_R_geom" type="capsule" fromto="0.003354295 0 -0.0125184 0.009354295 0 -0.0125184" size="0.0008" mass="5.5e-05" rgba="0.55 0.45 0.35 1"/>
          <site name="forefoot_R" pos="0.006354295 0 -0.0125184" size="0.001"/>
        </body>
      </body>
      <body name="upperarm_L" pos="0.022 0.006545 0" euler="0.5235988 0 0">
        <joint name="shoulder_add_L" type="hinge" axis="-1 0 0" range="-0.6 0.6" armature="3e-08"/>
        <joint name="shoulder_flex_L" type="hinge" axis="-0 -0.5 -0.8660254" range="-1.2 1.2" armature="3e-08"/>
        <geom name="upperarm_L_geom" type="capsule" fromto="0 0 0 -0.003726994 0 -0.01390933" size="0.0012" mass="0.000275" contype="0" conaffinity="0"/>
        <body name="forearm_L" pos="-0.003726994 0 -0.01390933">
          <joint name="elbow_L" type="hinge" axis="0 -1 0" range="-1 1" armature="3e-08"/>
          <geom name="forearm_L_geom" type="capsule" fromto="0 0 0 0.003354295 0 -0.0125184" size="0.001" mass="0.00022" contype="0" conaffinity="0"/>
          <geom name="forefoot_L_geom" type="capsule" fromto="0.003354295 0 -0.0125184 0.009354295 0 -0.0125184" size="0.0008" mass="5.5e-05" rgba="0.55 0.45 0.35 1"/>
          <site name="forefoot_L" pos="0.006354295 0 -0.0125184" size="0.001"/>
        </body>
      </body>
    </body>
  </worldbody>
  <tendon>
    <fixed name="foot_tendon_R" stiffness="3018.47762017" springlength="-1 0">
      <joint joint="knee_R" coef="0.00125"/>
      <joint joint="ankle_R" coef="0.00125"/>
      <joint joint="mp_R" coef="0.00075"/>
      <joint joint="pp_R" coef="0.0005"/>
    </fixed>
    <fixed name="foot_flexion_ankle_R" stiffness="700" springlength="0 1">
      <joint joint="ankle_R" coef="0.00125"/>
    </fixed>
    <fixed name="foot_flexion_mp_R" stiffness="700" springlength="0 1">
      <joint joint="mp_R" coef="0.00075"/>
    </fixed>
    <fixed name="foot_flexion_pp_R" stiffness="700" springlength="0 1">
      <joint joint="pp_R" coef="0.0005"/>
    </fixed>
    <fixed name="foot_tendon_L" stiffness="3018.47762017" springlength="-1 0">
      <joint joint="knee_L" coef="0.00125"/>
      <joint joint="ankle_L" coef="0.00125"/>
      <joint joint="mp_L" coef="0.00075"/>
      <joint joint="pp_L" coef="0.0005"/>
    </fixed>
    <fixed name="foot_flexion_ankle_L" stiffness="700" springlength="0 1">
      <joint joint="ankle_L" coef="0.00125"/>
    </fixed>
    <fixed name="foot_flexion_mp_L" stiffness="700" springlength="0 1">
      <joint joint="mp_L" coef="0.00075"/>
    </fixed>
    <fixed name="foot_flexion_pp_L" stiffness="700" springlength="0 1">
      <joint joint="pp_L" coef="0.0005"/>
    </fixed>
  </tendon>
  <actuator>
        <position name="act_hip_add_R" joint="hip_add_R" kp="0.025" kv="0.0002" ctrlrange="-0.5 0.5" forcerange="-0.01 0.01" forcelimited="true"/>
    <position name="act_hip_flex_R" joint="hip_flex_R" kp="0.025" kv="0.0002" ctrlrange="-1.1 1.1" forcerange="-0.01 0.01" forcelimited="true"/>
    <position name="act_knee_R" joint="knee_R" kp="0.02" kv="0.00016" ctrlrange="-0.9 1.1" forcerange="-0.008 0.008" forcelimited="true"/>
    <position name="act_ankle_R" joint="ankle_R" kp="0.003" kv="2.4e-05" ctrlrange="-1.1 0.8" forcerange="-0.002 0.002" forcelimited="true"/>
    <position name="act_hip_add_L" joint="hip_add_L" kp="0.025" kv="0.0002" ctrlrange="-0.5 0.5" forcerange="-0.01 0.01" forcelimited="true"/>
    <position name="act_hip_flex_L" joint="hip_flex_L" kp="0.025" kv="0.0002" ctrlrange="-1.1 1.1" forcerange="-0.01 0.01" forcelimited="true"/>
    <position name="act_knee_L" joint="knee_L" kp="0.02" kv="0.00016" ctrlrange="-0.9 1.1" forcerange="-0.008 0.008" forcelimited="true"/>
    <position name="act_ankle_L" joint="ankle_L" kp="0.003" kv="2.4e-05" ctrlrange="-1.1 0.8" forcerange="-0.002 0.002" forcelimited="true"/>
    <position name="act_shoulder_add_R" joint="shoulder_add_R" kp="0.012" kv="9.6e-05" ctrlrange="-0.5 0.5" forcerange="-0.005 0.005" forcelimited="true"/>
    <position name="act_shoulder_flex_R" joint="shoulder_flex_R" kp="0.012" kv="9.6e-05" ctrlrange="-1.1 1.1" forcerange="-0.005 0.005" forcelimited="true"/>
    <position name="act_elbow_R" joint="elbow_R" kp="0.01" kv="8e-05" ctrlrange="-0.9 0.9" forcerange="-0.004 0.004" forcelimited="true"/>
    <position name="act_shoulder_add_L" joint="shoulder_add_L" kp="0.012" kv="9.6e-05" ctrlrange="-0.5 0.5" forcerange="-0.005 0.005" forcelimited="true"/>
    <position name="act_shoulder_flex_L" joint="shoulder_flex_L" kp="0.012" kv="9.6e-05" ctrlrange="-1.1 1.1" forcerange="-0.005 0.005" forcelimited="true"/>
    <position name="act_elbow_L" joint="elbow_L" kp="0.01" kv="8e-05" ctrlrange="-0.9 0.9" forcerange="-0.004 0.004" forcelimited="true"/>
    <position name="act_mp_R" joint="mp_R" kp="0.001" kv="8e-06" ctrlrange="0.05 1.1" forcerange="-0.001 0.001" forcelimited="true"/>
    <position name="act_pp_R" joint="pp_R" kp="0.001" kv="8e-06" ctrlrange="0.05 1.1" forcerange="-0.001 0.001" forcelimited="true"/>
    <position name="act_mp_L" joint="mp_L" kp="0.001" kv="8e-06" ctrlrange="0.05 1.1" forcerange="-0.001 0.001" forcelimited="true"/>
    <position name="act_pp_L" joint="pp_L" kp="0.001" kv="8e-06" ctrlrange="0.05 1.1" forcerange="-0.001 0.001" forcelimited="true"/>
  </actuator>
</mujoco>
