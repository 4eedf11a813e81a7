<launch>
  <!-- A user's own "SLAM" for the sweep test (system: launch): an identity
       map -> <robot>/odom, started beside score.launch as a user's launch file is. -->
  <arg name="robot" default="chinook"/>
  <node pkg="tf2_ros" type="static_transform_publisher" name="identity_slam"
        args="0 0 0 0 0 0 1 map $(arg robot)/odom"/>
</launch>
