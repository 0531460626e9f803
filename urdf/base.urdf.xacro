<?xml version="1.0"?>
<!-- PR2 base, simplified. base_footprint_joint origin from pr2_description
     urdf/base_v0/base.urdf.xacro; base box size (0.65, 0.65, 0.23) from the
     base_size_* properties there; mass 116.0 kg. The box bottom is placed on
     the floor (base_link z = -0.051) so it also stands in for the casters. -->
<robot xmlns:xacro="http://www.ros.org/wiki/xacro">
  <xacro:property name="base_size_x" value="0.65" />
  <xacro:property name="base_size_y" value="0.65" />
  <xacro:property name="base_size_z" value="0.23" />
  <xacro:property name="base_footprint_z" value="0.051" />

  <xacro:macro name="pr2_base">
    <!-- Small footprint box kept from pr2_description (1 kg there too). -->
    <xacro:box_link name="base_footprint" mass="1.0" sx="0.01" sy="0.01" sz="0.01"
                    xyz="0 0 0.005" />
    <xacro:box_link name="base_link" mass="116.0"
                    sx="${base_size_x}" sy="${base_size_y}" sz="${base_size_z}"
                    xyz="0 0 ${base_size_z / 2.0 - base_footprint_z}" />
    <joint name="base_footprint_joint" type="fixed">
      <parent link="base_footprint" />
      <child link="base_link" />
      <origin xyz="0 0 ${base_footprint_z}" rpy="0 0 0" />
    </joint>
  </xacro:macro>
</robot>
