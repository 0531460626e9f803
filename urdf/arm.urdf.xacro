<?xml version="1.0"?>
<!-- One PR2 arm, simplified (no meshes). side = "r" or "l", reflect = -1 (r) or +1 (l).
     Joint origins, axes, limits, effort, velocity and safety controllers are the
     pr2_description values (urdf/shoulder_v0, upper_arm_v0, forearm_v0); masses of
     shoulder_pan, shoulder_lift, upper_arm, elbow_flex, forearm and wrist_flex links
     are the pr2_description masses. The three roll links get a 0.1 kg placeholder
     mass (not in the reference). Primitives are sized after the MoveIt link spheres
     (pr2_moveit_config link_spheres.yaml) and shoulder_lift_radius 0.12, shortened
     where needed so that the tucked arm (SRDF tuck_*_arm) is free of self-contact. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:include filename="gripper.urdf.xacro" />

  <xacro:property name="shoulder_lift_length" value="0.10" />
  <xacro:property name="shoulder_lift_radius" value="0.12" />
  <xacro:property name="upper_arm_length" value="0.4" />
  <xacro:property name="forearm_length" value="0.321" />
  <xacro:property name="wrist_to_tool" value="0.18" />

  <!-- Revolute joint with hard limits and a safety controller whose soft limits
       are given as inward margins from the hard limits (as the xacros write them). -->
  <xacro:macro name="arm_revolute" params="name parent child xyz axis lower upper
                                            effort velocity soft_lo soft_hi kp kv">
    <joint name="${name}" type="revolute">
      <parent link="${parent}" />
      <child link="${child}" />
      <origin xyz="${xyz}" rpy="0 0 0" />
      <axis xyz="${axis}" />
      <limit lower="${lower}" upper="${upper}" effort="${effort}" velocity="${velocity}" />
      <safety_controller k_position="${kp}" k_velocity="${kv}"
                         soft_lower_limit="${lower + soft_lo}" soft_upper_limit="${upper - soft_hi}" />
    </joint>
  </xacro:macro>

  <xacro:macro name="arm_continuous" params="name parent child effort velocity kv">
    <joint name="${name}" type="continuous">
      <parent link="${parent}" />
      <child link="${child}" />
      <origin xyz="0 0 0" rpy="0 0 0" />
      <axis xyz="1 0 0" />
      <limit effort="${effort}" velocity="${velocity}" />
      <safety_controller k_velocity="${kv}" />
    </joint>
  </xacro:macro>

  <xacro:macro name="arm_fixed" params="name parent child xyz">
    <joint name="${name}" type="fixed">
      <parent link="${parent}" />
      <child link="${child}" />
      <origin xyz="${xyz}" rpy="0 0 0" />
    </joint>
  </xacro:macro>

  <xacro:macro name="pr2_arm" params="side reflect parent *origin">
    <!-- Shoulder: the pan housing sits above the lift clevis (z 0.08 .. 0.28), so the
         lifted or lowered upper arm does not touch it -->
    <xacro:cylinder_link name="${side}_shoulder_pan_link" mass="25.799322"
                         radius="0.10" length="0.20" xyz="0 0 0.18" axis="z" />
    <joint name="${side}_shoulder_pan_joint" type="revolute">
      <parent link="${parent}" />
      <child link="${side}_shoulder_pan_link" />
      <xacro:insert_block name="origin" />
      <axis xyz="0 0 1" />
      <limit lower="${reflect * M_PI / 4 - 1.5}" upper="${reflect * M_PI / 4 + 1.5}"
             effort="30" velocity="${VELOCITY_LIMIT_SCALE * 3.48}" />
      <safety_controller k_position="100" k_velocity="10"
                         soft_lower_limit="${reflect * M_PI / 4 - 1.5 + 0.15}"
                         soft_upper_limit="${reflect * M_PI / 4 + 1.5 - 0.15}" />
    </joint>

    <xacro:cylinder_link name="${side}_shoulder_lift_link" mass="2.74988"
                         radius="${shoulder_lift_radius}" length="${shoulder_lift_length}"
                         xyz="0 0 0" axis="y" />
    <xacro:arm_revolute name="${side}_shoulder_lift_joint" parent="${side}_shoulder_pan_link"
                        child="${side}_shoulder_lift_link" xyz="0.1 0 0" axis="0 1 0"
                        lower="-0.5236" upper="1.3963" effort="30"
                        velocity="${VELOCITY_LIMIT_SCALE * 3.47}"
                        soft_lo="0.17" soft_hi="0.10" kp="100" kv="10" />

    <!-- Upper arm: roll collar, then the upper-arm tube (x 0.12 .. 0.27) -->
    <xacro:cylinder_link name="${side}_upper_arm_roll_link" mass="0.1"
                         radius="0.07" length="0.06" xyz="0.09 0 0" axis="x" />
    <joint name="${side}_upper_arm_roll_joint" type="revolute">
      <parent link="${side}_shoulder_lift_link" />
      <child link="${side}_upper_arm_roll_link" />
      <origin xyz="0 0 0" rpy="0 0 0" />
      <axis xyz="1 0 0" />
      <limit lower="${reflect * 1.55 - 2.35}" upper="${reflect * 1.55 + 2.35}"
             effort="30" velocity="${VELOCITY_LIMIT_SCALE * 5.45}" />
      <safety_controller k_position="100" k_velocity="2"
                         soft_lower_limit="${reflect * 1.55 - 2.35 + 0.15}"
                         soft_upper_limit="${reflect * 1.55 + 2.35 - 0.15}" />
    </joint>
    <xacro:cylinder_link name="${side}_upper_arm_link" mass="6.01769"
                         radius="0.075" length="0.15" xyz="0.195 0 0" axis="x" />
    <xacro:arm_fixed name="${side}_upper_arm_joint" parent="${side}_upper_arm_roll_link"
                     child="${side}_upper_arm_link" xyz="0 0 0" />

    <!-- Elbow clevis (axis y) -->
    <xacro:cylinder_link name="${side}_elbow_flex_link" mass="1.90327"
                         radius="0.07" length="0.12" xyz="0 0 0" axis="y" />
    <xacro:arm_revolute name="${side}_elbow_flex_joint" parent="${side}_upper_arm_link"
                        child="${side}_elbow_flex_link" xyz="${upper_arm_length} 0 0"
                        axis="0 1 0" lower="-2.3213" upper="0.00" effort="30"
                        velocity="${VELOCITY_LIMIT_SCALE * 5.5}"
                        soft_lo="0.2" soft_hi="0.15" kp="100" kv="3" />

    <!-- Forearm: roll collar, then the forearm tube (x 0.13 .. 0.23) -->
    <xacro:cylinder_link name="${side}_forearm_roll_link" mass="0.1"
                         radius="0.055" length="0.05" xyz="0.10 0 0" axis="x" />
    <xacro:arm_continuous name="${side}_forearm_roll_joint" parent="${side}_elbow_flex_link"
                          child="${side}_forearm_roll_link" effort="30"
                          velocity="${VELOCITY_LIMIT_SCALE * 6}" kv="1" />
    <xacro:cylinder_link name="${side}_forearm_link" mass="2.57968"
                         radius="0.05" length="0.10" xyz="0.18 0 0" axis="x" />
    <xacro:arm_fixed name="${side}_forearm_joint" parent="${side}_forearm_roll_link"
                     child="${side}_forearm_link" xyz="0 0 0" />

    <!-- Wrist: flex clevis (axis y), roll collar -->
    <xacro:cylinder_link name="${side}_wrist_flex_link" mass="0.61402"
                         radius="0.035" length="0.07" xyz="0 0 0" axis="y" />
    <xacro:arm_revolute name="${side}_wrist_flex_joint" parent="${side}_forearm_link"
                        child="${side}_wrist_flex_link" xyz="${forearm_length} 0 0"
                        axis="0 1 0" lower="-2.18" upper="0.0" effort="10"
                        velocity="${VELOCITY_LIMIT_SCALE * 5.13}"
                        soft_lo="0.18" soft_hi="0.10" kp="20" kv="4" />
    <xacro:cylinder_link name="${side}_wrist_roll_link" mass="0.1"
                         radius="0.035" length="0.03" xyz="0.035 0 0" axis="x" />
    <xacro:arm_continuous name="${side}_wrist_roll_joint" parent="${side}_wrist_flex_link"
                          child="${side}_wrist_roll_link" effort="10"
                          velocity="${VELOCITY_LIMIT_SCALE * 6}" kv="2" />

    <!-- Gripper: palm (fixed at the wrist-roll origin) and the tool frame 0.18 m out -->
    <xacro:pr2_gripper side="${side}" />
    <xacro:arm_fixed name="${side}_gripper_palm_joint" parent="${side}_wrist_roll_link"
                     child="${side}_gripper_palm_link" xyz="0 0 0" />
    <xacro:arm_fixed name="${side}_gripper_tool_joint" parent="${side}_gripper_palm_link"
                     child="${side}_gripper_tool_frame" xyz="${wrist_to_tool} 0 0" />
  </xacro:macro>
</robot>
