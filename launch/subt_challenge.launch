<launch>
  <!-- Score SubT Challenge data as it plays: a bag whose artifact reports (DARPA's
       scoring message, with or without DARPA's verdicts) and map updates (PointCloud2)
       are already in the darpa frame. Nothing is aligned: no tf_filter, no
       frame_aligner, no SLAM; scoring_node scores the reports as they come (DARPA's rules
       by default) and map_scoring the map, and the launch ends with Table I.
       doc/subt-challenge.md. -->
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <!-- DARPA's artifact list: `type x y z` lines (map_analysis's artifacts.csv) -->
  <arg name="ground_truth"/>
  <arg name="reports_topic" default="/subt/artifact_reports"/>
  <arg name="mode" default="unique"/>
  <arg name="threshold" default="5.0"/>
  <arg name="report_limit" default="0"/>
  <arg name="algorithm" default="SLAM"/>
  <arg name="run" default="$(eval bag.rstrip('/').split('/')[-1].rsplit('.bag', 1)[0])"/>
  <arg name="results" default="$(eval env('PWD') + '/results/' + run + '.json')"/>
  <!-- the map: a PointCloud2 topic in darpa ('' for none), scored against the surveyed
       cloud (PCD or PLY in darpa) -->
  <arg name="map_topic" default="/cloud"/>
  <arg name="map_last" default="false"/>
  <arg name="ground_truth_cloud" default=""/>
  <arg name="map_tolerance" default="1.0"/>
  <arg name="map_voxel" default="0.05"/>
  <arg name="map_crop" default=""/>
  <arg name="map_export" default=""/>
  <arg name="rviz" default="false"/>
  <!-- false keeps scoring_node up after the Table I (rostests read its state) -->
  <arg name="exit_when_done" default="true"/>
  <arg name="map_scoring" value="$(eval bool(map_topic) and bool(ground_truth_cloud))"/>

  <param name="use_sim_time" value="true"/>

  <!-- starts paused; scoring_node unpauses it once scoring_node and map_scoring listen -->
  <node pkg="rosbag" type="play" name="player" required="false"
        args="--clock --pause -r $(arg rate) $(arg bag)"/>

  <node pkg="subt_scoring" type="scoring_node" name="scoring_node" output="screen"
        required="true">
    <param name="ground_truth" value="$(arg ground_truth)"/>
    <param name="reports_topic" value="$(arg reports_topic)"/>
    <param name="results" value="$(arg results)"/>
    <param name="run" type="str" value="$(arg run)"/>
    <param name="algorithm" value="$(arg algorithm)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="threshold" value="$(arg threshold)"/>
    <param name="report_limit" value="$(arg report_limit)"/>
    <param name="player_node" value="/player"/>
    <!-- the played bag's span is the run's duration -->
    <param name="bag" value="$(arg bag)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="unpause_player" value="true"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <rosparam param="wait_for_subscribers" subst_value="true">$(eval str([reports_topic + '@/scoring_node'] + ([map_topic + '@/map_scoring'] if map_scoring else [])))</rosparam>
    <param name="map_service" value="$(eval '/map_scoring/finish' if map_scoring else '')"/>
  </node>

  <node if="$(arg map_scoring)" pkg="subt_scoring" type="map_scoring" name="map_scoring"
        output="screen">
    <param name="ground_truth_cloud" value="$(arg ground_truth_cloud)"/>
    <param name="map_topic" value="$(arg map_topic)"/>
    <param name="last" value="$(arg map_last)"/>
    <param name="tolerance" value="$(arg map_tolerance)"/>
    <param name="voxel" value="$(arg map_voxel)"/>
    <param name="crop" value="$(arg map_crop)"/>
    <param name="export" value="$(arg map_export)"/>
    <!-- no aligner: the map is in darpa -->
    <param name="alignment_topic" value=""/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find subt_scoring)/config/subt.rviz"/>
</launch>
