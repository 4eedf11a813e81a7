<launch>
  <!-- Score a SubT-Tunnel bag (or the sample run): play it, strip the recording
       team's map frame, align the SLAM map to the surveyed darpa frame on the
       fiducials, score every coded report, and end with the paper's Table I.
       Your SLAM supplies map -> <robot>/odom (or start it alongside this file);
       odom_only:=true stands an identity in for it (the paper's "Odometry" row). -->
  <arg name="bag"/>
  <arg name="rate" default="1.0"/>
  <!-- several robots in one run: their names, e.g. "chinook husky" (each NAME takes its
       coded artifacts from artifacts/<bag name>.NAME.artifacts, or give NAME:PATH); each
       robot has its own NAME/map, frame_aligner (/NAME/frame_aligner) and coded reports;
       one name is the same as robot:=NAME -->
  <arg name="robots" default=""/>
  <arg name="robot" default="$(eval robots.split()[0].split(':')[0] if robots.split() else 'chinook')"/>
  <!-- the team row's mode (several robots): unique counts an artifact found by two robots once -->
  <arg name="team_mode" default="unique"/>
  <!-- Tunnel Circuit: sr | ex with config A | B; Urban Circuit: alpha | beta with config 1 | 2 -->
  <arg name="course" default="sr"/>
  <arg name="config" default="B"/>
  <arg name="ground_truth" default="$(find subt_scoring)/ground_truth/gt_$(arg course)_$(arg config).txt"/>
  <arg name="fiducials" default="$(find subt_scoring)/ground_truth/fiducials_$(arg course).txt"/>
  <arg name="artifacts" default="$(eval robots.split()[0].split(':', 1)[1] if len(robots.split()) == 1 and ':' in robots else find('subt_scoring') + '/artifacts/' + bag.split('/')[-1] + '.artifacts')"/>
  <!-- several robots: the coded artifacts of a robot given without :PATH ({robot}: its name) -->
  <arg name="robot_artifacts" default="$(eval find('subt_scoring') + '/artifacts/' + bag.split('/')[-1].rsplit('.bag', 1)[0] + '.{robot}.artifacts')"/>
  <arg name="results" default="$(eval env('PWD') + '/results/' + bag.split('/')[-1].rsplit('.bag', 1)[0] + '.json')"/>
  <arg name="rmse_file" default=""/>
  <arg name="map_frame" default="map"/>
  <!-- the robot's own frames, e.g. odom and base_link for a ROS robot: its odometry frame
       (odom_only's identity map -> odom_frame; the run length is measured in it) and its
       body frame (whose travelled distance is the run length) -->
  <arg name="odom_frame" default="$(arg robot)/odom"/>
  <arg name="base_frame" default="$(arg robot)/base"/>
  <arg name="report_frame" default="$(arg base_frame)"/>
  <arg name="odom_only" default="false"/>
  <!-- true: the bag's own map -> odom_frame (the localization it recorded) is the system
       under test: nothing of it is stripped and no SLAM node is started (the online twin
       of subt_score score -\-slam-bag) -->
  <arg name="bag_map" default="false"/>
  <arg name="algorithm" default="$(eval 'Odometry' if str(odom_only).lower() == 'true' else 'SLAM')"/>
  <arg name="mode" default="paper"/>
  <arg name="threshold" default="5.0"/>
  <!-- extra thresholds counted beside it, comma-separated metres, e.g. 2.5 -->
  <arg name="thresholds" default=""/>
  <!-- report budget (40 in the Tunnel Circuit rules); 0: none -->
  <arg name="report_limit" default="0"/>
  <!-- s: a report whose TF samples either side are further apart is not placed (0: off) -->
  <arg name="max_tf_gap" default="2.0"/>
  <!-- live reports (scoring_node's ~report_artifact service and ~reports topic): their
       own rules, the Tunnel Circuit's by default (unique mode, a budget of 40; 0: none) -->
  <arg name="live_mode" default="unique"/>
  <arg name="live_report_limit" default="40"/>
  <arg name="initialize_flat" default="false"/>
  <!-- exact 4-DoF (x, y, z, yaw) fit instead of the full rigid one -->
  <arg name="yaw_only" default="false"/>
  <!-- drop a fiducial whose leave-one-out residual exceeds this many metres (0: never) -->
  <arg name="reject_outliers" default="0.0"/>
  <arg name="use_optical_frame_report" default="false"/>
  <arg name="rviz" default="false"/>
  <!-- false keeps scoring_node up after the Table I (rostests read its state) -->
  <arg name="exit_when_done" default="true"/>
  <!-- none: your SLAM supplies map -> <robot>/odom; replay: slam_replay puts the bag's
       /sim_slam/map_odom on /tf (the course-realistic sample runs' SLAM-like estimate);
       kiss_icp: kiss_icp_node runs KISS-ICP on /<robot>/ouster/points (make_lidar_run) -->
  <arg name="slam" default="none"/>
  <!-- the launch ends when scoring_node ends (false: a test may kill it and look) -->
  <arg name="scoring_required" default="true"/>
  <!-- extra rosbag play options, e.g. "-u 60" (play 60 s of bag) or "-l" (loop) -->
  <arg name="play_args" default=""/>
  <!-- playback in lockstep with scoring_node (rosbag play -\-rate-control-topic on its
       ~progress): the player holds its clock while it is more than lockstep_lead bag
       seconds (or 1000 TF messages) ahead of the TF scoring_node has taken, so a loaded
       machine makes the run slower, never different; false: the player never waits -->
  <arg name="lockstep" default="true"/>
  <arg name="lockstep_lead" default="10.0"/>
  <arg name="lockstep_args" value="$(eval '--queue 10000 --rate-control-topic /scoring_node/progress --rate-control-max-delay %s' % lockstep_lead if str(lockstep).lower() == 'true' else '')"/>
  <!-- record:=PATH.bag: scoring_node writes what the scoring depended on (no sensor
       data), from what it took: every TF sample its listener put into its buffer (/tf
       after tf_filter, the SLAM's corrections included, and /tf_static), the aligner's
       history, the markers and the robot's path it published, and the SLAM's Path if any
       (record_topics: more of yours, e.g. "/my_slam/path", which it subscribes to for
       the recording only); subt_score score with the run's bag and PATH.bag as its SLAM
       bag then rescores the run offline exactly, at any rate and load (README: "Run
       once, rescore"). PATH.bag.active while the run goes on, renamed when it ends. -->
  <arg name="record" default=""/>
  <arg name="record_topics" default=""/>
  <!-- The map (the paper's Fig. 6, DARPA's coverage and deviation): map_topic:=TOPIC, a
       sensor_msgs/PointCloud2 of the SLAM's map (every message adds points; map_last:=true:
       each message is the whole map) or of the LiDAR scans (placed by TF at their stamps:
       the map a TF-only SLAM implies, e.g. /chinook/ouster/points), scored by map_scoring
       against ground_truth_cloud (PCD or PLY in darpa); the final numbers are the results'
       "map" block and Table I's Coverage and Deviation columns. -->
  <arg name="map_topic" default=""/>
  <arg name="map_last" default="false"/>
  <arg name="ground_truth_cloud" default="$(find subt_scoring)/artifacts/$(arg course)_course_cloud.pcd"/>
  <arg name="map_tolerance" default="1.0"/>
  <arg name="map_voxel" default="0.05"/>
  <!-- compare only inside this darpa box: "xmin ymin zmin xmax ymax zmax" ('' for none) -->
  <arg name="map_crop" default=""/>
  <!-- write the final map in darpa here (PCD or PLY), e.g. for subt_score map -\-plot -->
  <arg name="map_export" default=""/>
  <arg name="map_scoring" value="$(eval bool(map_topic) and len(robots.split()) &lt; 2)"/>
  <!-- more topics playback waits for subscribers of (your SLAM's input), space-separated -->
  <arg name="wait_for" default=""/>
  <!-- the recording's absolute path (.bag added when missing, as rosbag record does) -->
  <arg name="record_bag" value="$(eval '' if not record else (record if record.startswith('/') else env('PWD') + '/' + record) + ('' if record.endswith('.bag') else '.bag'))"/>
  <!-- each LiDAR odometry adapter's node is <slam>_node, its Path <slam>_node/path -->
  <arg name="lidar_slams" value="kiss_icp genz_icp kiss_slam"/>
  <!-- the SLAM's input topic in the bag (a bundled adapter's by default): playback waits
       for its subscriber and, in lockstep, for the SLAM to process each of its scans; set
       it for your own SLAM, e.g. slam_input:=/velodyne_points (doc/slam.md) -->
  <arg name="slam_input" default="$(eval '' if len(robots.split()) > 1 else '/sim_slam/map_odom' if slam == 'replay' else '/' + robot + '/ouster/points' if slam in lidar_slams.split() else '')"/>
  <!-- what tells the scoring node the SLAM has processed a scan: slam_processed, a
       std_msgs/UInt32 count of the scans processed (the adapters' ~processed), or else
       slam_output, what it publishes for each scan stamped as the scan: tf (its TF, e.g.
       map -> odom; the default with slam_input and no count) or a topic of messages that
       start with a Header (nav_msgs/Odometry, a pose) -->
  <arg name="slam_processed" default="$(eval '/' + slam + '_node/processed' if slam in lidar_slams.split() and len(robots.split()) &lt; 2 else '')"/>
  <arg name="slam_output" default="$(eval 'tf' if slam == 'none' and slam_input and not slam_processed else '')"/>
  <arg name="slam_path" value="$(eval '' if len(robots.split()) > 1 else '/sim_slam/path' if slam == 'replay' else '/' + slam + '_node/path' if slam in lidar_slams.split() else '')"/>

  <param name="use_sim_time" value="true"/>

  <!-- The bag starts paused; scoring_node unpauses it once every listener is up,
       so nothing misses the start of the run at any rate. -->
  <node pkg="rosbag" type="play" name="player" required="false"
        args="--clock --pause -r $(arg rate) $(arg lockstep_args) $(arg play_args) $(arg bag) /tf:=/tf_bag /tf_static:=/tf_static_bag"/>

  <node unless="$(eval len(robots.split()) > 1)" pkg="subt_scoring" type="tf_filter" name="tf_filter">
    <param name="robot" value="$(arg robot)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="bag_map" value="$(arg bag_map)"/>
  </node>

  <!-- (with bag_map the bag supplies map -> odom_frame: scoring_node refuses odom_only) -->
  <node if="$(eval str(odom_only).lower() == 'true' and str(bag_map).lower() != 'true' and len(robots.split()) &lt; 2)"
        pkg="tf2_ros" type="static_transform_publisher" name="odom_only_map"
        args="0 0 0 0 0 0 1 $(arg map_frame) $(arg odom_frame)"/>

  <!-- several robots: every robot's map and the plain map are stripped; per robot its
       aligner (and with odom_only its identity map), launch/include/team_robot.launch -->
  <group if="$(eval len(robots.split()) > 1)">
    <node pkg="subt_scoring" type="tf_filter" name="tf_filter">
      <param name="robots" value="$(arg robots)"/>
      <param name="bag_map" value="$(arg bag_map)"/>
    </node>
    <include file="$(find subt_scoring)/launch/include/team_robot.launch">
      <arg name="robots" value="$(arg robots)"/>
      <arg name="artifacts_pattern" value="$(arg robot_artifacts)"/>
      <arg name="fiducials" value="$(arg fiducials)"/>
      <arg name="odom_only" value="$(arg odom_only)"/>
      <arg name="initialize_flat" value="$(arg initialize_flat)"/>
      <arg name="yaw_only" value="$(arg yaw_only)"/>
      <arg name="reject_outliers" value="$(arg reject_outliers)"/>
      <arg name="use_optical_frame_report" value="$(arg use_optical_frame_report)"/>
    </include>
  </group>

  <!-- (single-robot adapters: with several robots, start one SLAM per robot yourself) -->
  <!-- (and with bag_map, none: the bag's own map is the system under test) -->
  <node if="$(eval slam == 'replay' and len(robots.split()) &lt; 2 and str(bag_map).lower() != 'true')"
        pkg="subt_scoring" type="slam_replay" name="slam_replay"/>
  <!-- kiss_icp, genz_icp, kiss_slam: the LiDAR odometry adapters (scripts/lidar_odometry.py) -->
  <node if="$(eval slam in lidar_slams.split() and len(robots.split()) &lt; 2 and str(bag_map).lower() != 'true')"
        pkg="subt_scoring" type="$(arg slam)_node" name="$(arg slam)_node" output="screen">
    <param name="robot" value="$(arg robot)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="cloud_topic" value="$(arg slam_input)"/>
  </node>

  <node unless="$(eval len(robots.split()) > 1)" pkg="subt_scoring" type="frame_aligner"
        name="frame_aligner" output="screen">
    <param name="fiducials" value="$(arg fiducials)"/>
    <param name="artifacts" value="$(arg artifacts)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="darpa_frame" value="darpa"/>
    <param name="initialize_flat" value="$(arg initialize_flat)"/>
    <param name="yaw_only" value="$(arg yaw_only)"/>
    <param name="reject_outliers" value="$(arg reject_outliers)"/>
    <param name="use_optical_frame_report" value="$(arg use_optical_frame_report)"/>
  </node>

  <node pkg="subt_scoring" type="scoring_node" name="scoring_node" output="screen"
        required="$(arg scoring_required)">
    <param name="ground_truth" value="$(arg ground_truth)"/>
    <param name="fiducials" value="$(arg fiducials)"/>
    <param unless="$(eval len(robots.split()) > 1)" name="artifacts" value="$(arg artifacts)"/>
    <param if="$(eval len(robots.split()) > 1)" name="robots" value="$(arg robots)"/>
    <param name="artifacts_pattern" value="$(arg robot_artifacts)"/>
    <param name="team_mode" value="$(arg team_mode)"/>
    <param name="results" value="$(arg results)"/>
    <param name="rmse_file" value="$(arg rmse_file)"/>
    <param name="algorithm" value="$(arg algorithm)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="base_frame" value="$(arg base_frame)"/>
    <param name="report_frame" value="$(arg report_frame)"/>
    <param name="bag_map" value="$(arg bag_map)"/>
    <param name="odom_only" value="$(arg odom_only)"/>
    <param name="slam" value="$(arg slam)"/>
    <param name="mode" value="$(arg mode)"/>
    <param name="threshold" value="$(arg threshold)"/>
    <rosparam param="thresholds" subst_value="true">[$(arg thresholds)]</rosparam>
    <param name="report_limit" value="$(arg report_limit)"/>
    <param name="max_tf_gap" value="$(arg max_tf_gap)"/>
    <param name="use_optical_frame_report" value="$(arg use_optical_frame_report)"/>
    <param name="live_mode" value="$(arg live_mode)"/>
    <param name="live_report_limit" value="$(arg live_report_limit)"/>
    <param name="alignment_topic" value="/frame_aligner/alignment_history"/>
    <param name="player_node" value="/player"/>
    <!-- the bag's own TF tells what must reach the node (lost TF is reported) -->
    <param name="bag" value="$(arg bag)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="lockstep" value="$(arg lockstep)"/>
    <param name="lockstep_lead" value="$(arg lockstep_lead)"/>
    <param name="unpause_player" value="true"/>
    <param name="exit_when_done" value="$(arg exit_when_done)"/>
    <!-- draws the course's drifts (approximate, src/subt_scoring/core/course.py) in rviz -->
    <!-- (only sr and ex have one: the Urban courses alpha and beta are drawn without) -->
    <param name="course" value="$(eval course if course in ('sr', 'ex') else '')"/>
    <!-- playback waits until these topics have subscribers (TOPIC@NODE: that node's) -->
    <rosparam param="wait_for_subscribers" subst_value="true">$(eval str(['/tf_bag', '/tf_static_bag'] + ([slam_input] if slam_input else []) + wait_for.split() + ([map_topic + '@/map_scoring'] if map_scoring else [])))</rosparam>
    <!-- record:= (written by scoring_node) and the topics it takes only for it -->
    <param name="record" value="$(arg record_bag)"/>
    <param name="record_topics" value="$(eval ' '.join(([slam_path] if slam_path and record else []) + record_topics.split()))"/>
    <param name="map_service" value="$(eval '/map_scoring/finish' if map_scoring else '')"/>
    <!-- the SLAM's input and what says it processed a scan: the lockstep waits for it,
         and the results' "slam_input" counts it (the replay adapter relays TF: not in it) -->
    <param name="slam_scans_topic" value="$(eval slam_input if slam != 'replay' and (slam_processed or slam_output) else '')"/>
    <param name="slam_processed_topic" value="$(eval slam_processed if slam_input and slam != 'replay' else '')"/>
    <param name="slam_output" value="$(eval slam_output if slam_input and slam != 'replay' and not slam_processed else '')"/>
    <param name="play_args" value="$(arg play_args)"/>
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
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="alignment_topic" value="/frame_aligner/alignment_history"/>
  </node>

  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz"
        args="-d $(find subt_scoring)/config/subt.rviz"/>
</launch>
