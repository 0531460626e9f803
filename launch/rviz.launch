<launch>
  <!-- rviz with the assembly view. For off-screen image dumps run it under Xvfb
       (tools/demo.sh does: Xvfb :N, LIBGL_ALWAYS_SOFTWARE=1, import -window root). -->
  <arg name="config" default="$(find pr2_assembly)/rviz/assembly.rviz"/>
  <arg name="fullscreen" default="true"/>  <!-- only the 3D view: what the image dumps show -->
  <arg name="fullscreen_flag" value="--fullscreen" if="$(arg fullscreen)"/>
  <arg name="fullscreen_flag" value="" unless="$(arg fullscreen)"/>
  <node pkg="rviz" type="rviz" name="rviz" output="log" args="-d $(arg config) $(arg fullscreen_flag)"/>
</launch>
