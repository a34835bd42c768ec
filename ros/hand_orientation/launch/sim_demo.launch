<!-- Simulated Kinect + openni_tracker, the estimator, and rviz.
     roslaunch hand_orientation sim_demo.launch [people:=2] [rviz:=true] -->
<launch>
  <arg name="people" default="2"/>
  <arg name="rate" default="15"/>
  <arg name="seed" default="7"/>
  <arg name="rviz" default="true"/>
  <arg name="smoothing" default="0.0"/>
  <arg name="views" default="1"/>
  <node pkg="hand_orientation" type="hand_orientation_sim" name="hand_orientation_sim" output="screen">
    <param name="people" value="$(arg people)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="seed" value="$(arg seed)"/>
  </node>
  <include file="$(find hand_orientation)/launch/node.launch">
    <arg name="smoothing" value="$(arg smoothing)"/>
    <arg name="views" value="$(arg views)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find hand_orientation)/config/hand_orientation.rviz"/>
</launch>
