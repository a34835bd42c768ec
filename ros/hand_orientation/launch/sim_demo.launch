<!-- Simulated Kinect + openni_tracker, the estimator, and rviz.
     roslaunch hand_orientation sim_demo.launch [people:=2] [rviz:=true]
     Another camera: the driver's launch file with sim:=true (realsense.launch, azure_kinect.launch,
     kinect2.launch), or sensor:=NAME image:=TOPIC camera_info:=TOPIC here. -->
<launch>
  <arg name="detector" default="" doc="the hand detector's weights (empty: detector.ot in the model folder)"/>
  <arg name="sensor" default="kinect" doc="the simulated camera: kinect, astra, sr305, d415, d435, d455, azure_nfov, azure_wfov, kinect_v2"/>
  <arg name="image" default="camera/depth/image_raw" doc="the topic the simulated camera publishes depth on and the node listens to"/>
  <arg name="camera_info" default="camera/depth/camera_info"/>
  <arg name="people" default="2"/>
  <arg name="rate" default="15"/>
  <arg name="seed" default="7"/>
  <arg name="rviz" default="true"/>
  <arg name="smoothing" default="0.0"/>
  <arg name="views" default="1"/>
  <arg name="tracker" default="true" doc="false: the simulated camera alone, no tracker frames"/>
  <arg name="tracker_swaps_sides" default="false" doc="the simulated tracker names left and right mirrored"/>
  <arg name="hands_from" default="tracker" doc="tracker, detector or both"/>
  <arg name="swap_sides" default="false" doc="true, false or auto"/>
  <node pkg="hand_orientation" type="hand_orientation_sim" name="hand_orientation_sim" output="screen">
    <param name="people" value="$(arg people)"/>
    <param name="rate" value="$(arg rate)"/>
    <param name="seed" value="$(arg seed)"/>
    <param name="sensor" value="$(arg sensor)"/>
    <param name="tracker" value="$(arg tracker)"/>
    <param name="tracker_swaps_sides" value="$(arg tracker_swaps_sides)"/>
    <!-- the simulated camera publishes where the node listens, whichever sensor it is -->
    <param name="image_topic" value="$(arg image)"/>
    <param name="camera_info_topic" value="$(arg camera_info)"/>
  </node>
  <include file="$(find hand_orientation)/launch/node.launch">
    <arg name="detector" value="$(arg detector)"/>
    <arg name="image" value="$(arg image)"/>
    <arg name="camera_info" value="$(arg camera_info)"/>
    <arg name="smoothing" value="$(arg smoothing)"/>
    <arg name="views" value="$(arg views)"/>
    <arg name="hands_from" value="$(arg hands_from)"/>
    <arg name="swap_sides" value="$(arg swap_sides)"/>
  </include>
  <node if="$(arg rviz)" pkg="rviz" type="rviz" name="rviz" args="-d $(find hand_orientation)/config/hand_orientation.rviz"/>
</launch>
