<launch>
  <!-- Stands in for your SLAM in examples/ci/slam_gate.test: slam_replay puts the course
       run's recorded SLAM-like estimate (/sim_slam/map_odom) on /tf as map -> chinook/odom,
       where your SLAM would publish it. Replace it with your SLAM's launch file. -->
  <node pkg="subt_scoring" type="slam_replay" name="slam_replay"/>
</launch>
