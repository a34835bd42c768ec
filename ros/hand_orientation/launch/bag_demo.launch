<!-- A recorded bag (depth, camera_info, tracker tf) played into the estimator, with rviz.
     roslaunch hand_orientation bag_demo.launch [bag:=/path/to.bag] -->
<launch>
  <arg name="bag" default="$(find hand_orientation)/../../bags/demo.bag"/>
  <arg name="rviz" default="true"/>
  <arg name="loop" default="true"/>
  <param name="use_sim_time" value="true"/>
  <node if="$(arg loop)" pkg="rosbag" type="play" name="player" args="--clock --loop -d 2 $(arg bag)" output="screen"/>
  <node unless="$(arg loop)" pkg="rosbag" type="play" name="player" args="--clock -d 2 $(arg bag)" output="screen"/>
  <include file="$(find hand_orientation)/launch/node.launch"/>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find hand_orientation)/config/hand_orientation.rviz"/>
</launch>
