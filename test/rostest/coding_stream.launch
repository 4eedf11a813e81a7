<launch>
  <!-- One more coding node on one pair of camera streams, for coding_browser.test: it
       shares the test's player and clock (its page's Play/Pause would drive them too),
       serves its page on a free port (its URL is latched on /coding_<name>/url) and
       leaves /clicked_point to the main coding node. -->
  <arg name="name"/>
  <arg name="image_topic"/>
  <arg name="camera_info_topic"/>
  <arg name="depth_topic"/>
  <arg name="depth_info_topic"/>
  <arg name="output"/>
  <node pkg="subt_scoring" type="coding_node" name="coding_$(arg name)" output="screen">
    <param name="image_topic" value="$(arg image_topic)"/>
    <param name="camera_info_topic" value="$(arg camera_info_topic)"/>
    <param name="depth_topic" value="$(arg depth_topic)"/>
    <param name="depth_info_topic" value="$(arg depth_info_topic)"/>
    <param name="report_frame" value="chinook/base"/>
    <param name="object_classes" value="$(find subt_scoring)/config/object_classes.txt"/>
    <param name="output" value="$(arg output)"/>
    <param name="port" value="0"/>
    <remap from="/clicked_point" to="/coding_$(arg name)/clicked_point"/>
  </node>
</launch>
