<?xml version="1.0"?>
<!-- PR2 torso lift, simplified. Joint origin from pr2_description
     robots/pr2.urdf.xacro; limits and safety controller from
     urdf/torso_v0/torso.urdf.xacro; mass 36.248046 kg (the inertia is the
     collision box's, centred on the box, not the real CG (-0.1, 0, -0.0885)).
     The column box stays behind the shoulders (x <= -0.05) and clear of the
     base box with the torso fully down. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:macro name="pr2_torso" params="parent">
    <xacro:box_link name="torso_lift_link" mass="36.248046"
                    sx="0.30" sy="0.30" sz="0.60" xyz="-0.20 0 -0.20" />
    <joint name="torso_lift_joint" type="prismatic">
      <parent link="${parent}" />
      <child link="torso_lift_link" />
      <origin xyz="-0.05 0 0.739675" rpy="0 0 0" />
      <axis xyz="0 0 1" />
      <limit lower="0.0" upper="0.33" effort="10000" velocity="0.013" />
      <safety_controller k_position="100" k_velocity="2000000"
                         soft_lower_limit="${0.0 + 0.0115}" soft_upper_limit="${0.33 - 0.005}" />
    </joint>
  </xacro:macro>
</robot>
