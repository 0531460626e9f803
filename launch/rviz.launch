<launch>
  <!-- rviz with the assembly view. For off-screen image dumps run it under Xvfb
       (tools/demo.sh does: Xvfb :N, LIBGL_ALWAYS_SOFTWARE=1, import -window root). -->
  <arg name="config" default="$(find pr2_assembly)/rviz/assembly.rviz"/>
  <node pkg="rviz" type="rviz" name="rviz" args="-d $(arg config)" output="log"/>
</launch>
