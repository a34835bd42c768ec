<!-- hand_orientation_node on a depth camera alone: the hand detector finds every hand, with no
     skeleton tracker. Frames: <side>_hand_<id>_orientation, an id per hand while it stays in view.
     roslaunch hand_orientation camera_only.launch camera:=camera [image:=TOPIC camera_info:=TOPIC detector:=PATH]
     The shipped detector is below its targets (docs/detector.md).
     sim:=true runs the simulated camera (sensor:=kinect, d435, azure_nfov, ...) without a tracker. -->
<launch>
  <arg name="detector" default="" doc="the hand detector's weights (empty: detector.ot in the model folder)"/>
  <arg name="camera" default="camera" doc="the driver's namespace"/>
  <arg name="image" default="$(arg camera)/depth/image_raw"/>
  <arg name="camera_info" default="$(arg camera)/depth/camera_info"/>
  <arg name="sim" default="false"/>
  <arg name="sensor" default="kinect"/>
  <arg name="people" default="2"/>
  <arg name="rate" default="15"/>
  <arg name="rviz" default="false"/>
  <include if="$(arg sim)" file="$(find hand_orientation)/launch/sim_demo.launch">
    <arg name="detector" value="$(arg detector)"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="people" value="$(arg people)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="image" value="$(arg image)"/>
    <arg name="camera_info" value="$(arg camera_info)"/>
    <arg name="tracker" value="false"/>
    <arg name="hands_from" value="detector"/>
  </include>
  <include unless="$(arg sim)" file="$(find hand_orientation)/launch/node.launch">
    <arg name="detector" value="$(arg detector)"/>
    <arg name="image" value="$(arg image)"/>
    <arg name="camera_info" value="$(arg camera_info)"/>
    <arg name="hands_from" value="detector"/>
  </include>
</launch>
