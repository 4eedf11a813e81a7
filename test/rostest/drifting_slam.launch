<launch>
  <!-- "Their SLAM" after a bad change: the SLAM-like estimate with a drift added
       (drifting_slam.py), for the failing gate of test/unit/test_ci_path.py. -->
  <arg name="drift" default="0.65"/>
  <node pkg="subt_scoring" type="drifting_slam.py" name="drifting_slam">
    <param name="drift" value="$(arg drift)"/>
  </node>
</launch>
