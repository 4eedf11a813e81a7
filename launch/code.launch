<launch>
  <!-- Code artifact reports for a bag in a browser page: the bag (and its camera bag)
       play paused at start; open the printed URL, press Play, pause on an artifact,
       pick its class and click it. Fiducial lines (best AprilTag sighting of each tag)
       are written by themselves. The TF wiring is score.launch's: the recording team's
       map frame is stripped (tf_filter); the odometry chain comes from the bag. -->
  <arg name="bag"/>
  <!-- images, depth and camera_infos recorded apart (e.g. make_camera_bag's), played with it;
       several bags: space-separated -->
  <arg name="camera_bag" default=""/>
  <arg name="rate" default="1.0"/>
  <arg name="robot" default="chinook"/>
  <arg name="output" default="$(eval env('PWD') + '/' + bag.split('/')[-1] + '.artifacts')"/>
  <arg name="object_classes" default="$(find subt_scoring)/config/object_classes.txt"/>
  <arg name="port" default="8088"/>
  <!-- 127.0.0.1: this machine only; 0.0.0.0 serves the page to the network. Either way only
       the printed URL (it carries a random token) opens a page that can code; 0: a free port -->
  <arg name="bind" default="127.0.0.1"/>
  <arg name="report_frame" default="$(arg robot)/base"/>
  <arg name="map_frame" default="map"/>
  <arg name="image_topic" default="/$(arg robot)/multisense/left/image_rect_color/compressed"/>
  <arg name="camera_info_topic" default="/$(arg robot)/multisense/left/image_rect_color/camera_info"/>
  <arg name="depth_topic" default="/$(arg robot)/multisense/depth/image"/>
  <arg name="depth_info_topic" default="/$(arg robot)/multisense/depth/camera_info"/>
  <!-- an identity map -> <robot>/odom, so rviz (fixed frame map) can Publish Point -->
  <arg name="odom_only" default="true"/>
  <arg name="rviz" default="false"/>

  <param name="use_sim_time" value="true"/>

  <node pkg="rosbag" type="play" name="player" required="false" output="log"
        args="--clock --pause -r $(arg rate) $(arg bag) $(arg camera_bag) /tf:=/tf_bag /tf_static:=/tf_static_bag"/>

  <node pkg="subt_scoring" type="tf_filter" name="tf_filter">
    <param name="robot" value="$(arg robot)"/>
    <rosparam param="frames" subst_value="true">[$(arg map_frame), $(arg robot)/map]</rosparam>
  </node>

  <node if="$(arg odom_only)" pkg="tf2_ros" type="static_transform_publisher" name="odom_only_map"
        args="0 0 0 0 0 0 1 $(arg map_frame) $(arg robot)/odom"/>

  <node pkg="subt_scoring" type="coding_node" name="coding_node" output="screen" required="true">
    <param name="image_topic" value="$(arg image_topic)"/>
    <param name="camera_info_topic" value="$(arg camera_info_topic)"/>
    <param name="depth_topic" value="$(arg depth_topic)"/>
    <param name="depth_info_topic" value="$(arg depth_info_topic)"/>
    <param name="report_frame" value="$(arg report_frame)"/>
    <param name="object_classes" value="$(arg object_classes)"/>
    <param name="output" value="$(arg output)"/>
    <param name="port" value="$(arg port)"/>
    <param name="bind" value="$(arg bind)"/>
    <param name="player_service" value="/player/pause_playback"/>
    <param name="start_paused" value="true"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find subt_scoring)/config/subt.rviz"/>
</launch>
