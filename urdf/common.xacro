<?xml version="1.0"?>
<!-- Shared constants and link macros for the simplified PR2 model.
     M_PI and VELOCITY_LIMIT_SCALE as in pr2_description urdf/common.xacro.
     Every geometric link is one primitive used for visual, collision and inertia,
     so the inertia is always the solid primitive's inertia for the given mass. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="M_PI" value="3.1415926535897931" />
  <xacro:property name="VELOCITY_LIMIT_SCALE" value="0.6" />

  <material name="pr2_grey">
    <color rgba="0.7 0.7 0.7 1.0" />
  </material>

  <!-- Solid box of size (sx, sy, sz) centred at xyz in the link frame. -->
  <xacro:macro name="box_link" params="name mass sx sy sz xyz">
    <link name="${name}">
      <inertial>
        <mass value="${mass}" />
        <origin xyz="${xyz}" rpy="0 0 0" />
        <inertia ixx="${mass * (sy * sy + sz * sz) / 12.0}" ixy="0" ixz="0"
                 iyy="${mass * (sx * sx + sz * sz) / 12.0}" iyz="0"
                 izz="${mass * (sx * sx + sy * sy) / 12.0}" />
      </inertial>
      <visual>
        <origin xyz="${xyz}" rpy="0 0 0" />
        <geometry><box size="${sx} ${sy} ${sz}" /></geometry>
        <material name="pr2_grey" />
      </visual>
      <collision>
        <origin xyz="${xyz}" rpy="0 0 0" />
        <geometry><box size="${sx} ${sy} ${sz}" /></geometry>
      </collision>
    </link>
  </xacro:macro>

  <!-- Solid cylinder with its axis along link axis x, y or z, centred at xyz.
       The inertia is written in the (unrotated) link frame, so the inertial
       origin has no rotation; only visual/collision carry the rpy. -->
  <xacro:macro name="cylinder_link" params="name mass radius length xyz axis">
    <xacro:property name="i_ax" value="${mass * radius * radius / 2.0}" />
    <xacro:property name="i_rad" value="${mass * (3.0 * radius * radius + length * length) / 12.0}" />
    <xacro:property name="rpy" value="${'0 %r 0' % (M_PI / 2) if axis == 'x' else ('%r 0 0' % (M_PI / 2) if axis == 'y' else '0 0 0')}" />
    <link name="${name}">
      <inertial>
        <mass value="${mass}" />
        <origin xyz="${xyz}" rpy="0 0 0" />
        <inertia ixx="${i_ax if axis == 'x' else i_rad}" ixy="0" ixz="0"
                 iyy="${i_ax if axis == 'y' else i_rad}" iyz="0"
                 izz="${i_ax if axis == 'z' else i_rad}" />
      </inertial>
      <visual>
        <origin xyz="${xyz}" rpy="${rpy}" />
        <geometry><cylinder radius="${radius}" length="${length}" /></geometry>
        <material name="pr2_grey" />
      </visual>
      <collision>
        <origin xyz="${xyz}" rpy="${rpy}" />
        <geometry><cylinder radius="${radius}" length="${length}" /></geometry>
      </collision>
    </link>
  </xacro:macro>

  <!-- Solid sphere of the given radius centred at xyz. -->
  <xacro:macro name="sphere_link" params="name mass radius xyz">
    <link name="${name}">
      <inertial>
        <mass value="${mass}" />
        <origin xyz="${xyz}" rpy="0 0 0" />
        <inertia ixx="${0.4 * mass * radius * radius}" ixy="0" ixz="0"
                 iyy="${0.4 * mass * radius * radius}" iyz="0"
                 izz="${0.4 * mass * radius * radius}" />
      </inertial>
      <visual>
        <origin xyz="${xyz}" rpy="0 0 0" />
        <geometry><sphere radius="${radius}" /></geometry>
        <material name="pr2_grey" />
      </visual>
      <collision>
        <origin xyz="${xyz}" rpy="0 0 0" />
        <geometry><sphere radius="${radius}" /></geometry>
      </collision>
    </link>
  </xacro:macro>
</robot>
