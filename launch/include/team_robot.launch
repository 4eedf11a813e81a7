<launch>
  <!-- One robot of a team run (score.launch robots:="a b ..."), then the next ones: this
       file includes itself with the rest of the list (roslaunch has no loop). For the
       first robot NAME of `robots`, in namespace NAME: its frame_aligner aligning
       NAME/map to darpa on the fiducial lines of its own coded-artifacts file (topic
       /NAME/frame_aligner/alignment_history), and with odom_only an identity
       NAME/map -> NAME/odom. -->
  <arg name="robots"/>
  <arg name="artifacts_pattern"/>
  <arg name="fiducials"/>
  <arg name="odom_only"/>
  <arg name="initialize_flat"/>
  <arg name="yaw_only"/>
  <arg name="reject_outliers"/>
  <arg name="use_optical_frame_report"/>

  <arg name="spec" value="$(eval robots.split()[0])"/>
  <arg name="name" value="$(eval spec.split(':')[0])"/>
  <arg name="artifacts" value="$(eval spec.split(':', 1)[1] if ':' in spec else artifacts_pattern.replace('{robot}', name))"/>

  <group ns="$(arg name)">
    <node if="$(arg odom_only)" pkg="tf2_ros" type="static_transform_publisher" name="odom_only_map"
          args="0 0 0 0 0 0 1 $(arg name)/map $(arg name)/odom"/>
    <node pkg="subt_scoring" type="frame_aligner" name="frame_aligner" output="screen">
      <param name="fiducials" value="$(arg fiducials)"/>
      <param name="artifacts" value="$(arg artifacts)"/>
      <param name="map_frame" value="$(arg name)/map"/>
      <param name="darpa_frame" value="darpa"/>
      <param name="initialize_flat" value="$(arg initialize_flat)"/>
      <param name="yaw_only" value="$(arg yaw_only)"/>
      <param name="reject_outliers" value="$(arg reject_outliers)"/>
      <param name="use_optical_frame_report" value="$(arg use_optical_frame_report)"/>
    </node>
  </group>

  <include if="$(eval len(robots.split()) > 1)" file="$(dirname)/team_robot.launch">
    <arg name="robots" value="$(eval ' '.join(robots.split()[1:]))"/>
    <arg name="artifacts_pattern" value="$(arg artifacts_pattern)"/>
    <arg name="fiducials" value="$(arg fiducials)"/>
    <arg name="odom_only" value="$(arg odom_only)"/>
    <arg name="initialize_flat" value="$(arg initialize_flat)"/>
    <arg name="yaw_only" value="$(arg yaw_only)"/>
    <arg name="reject_outliers" value="$(arg reject_outliers)"/>
    <arg name="use_optical_frame_report" value="$(arg use_optical_frame_report)"/>
  </include>
</launch>
