<!-- hand_orientation_node beside an Intel RealSense (realsense2_camera: D415, D435, D455, SR305), with its driver's default depth topics.
     roslaunch hand_orientation realsense.launch [camera:=camera]
     sim:=true runs the simulator as this camera instead (sensor:= picks the model). -->
<launch>
  <arg name="detector" default="" doc="the hand detector's weights (empty: detector.ot in the model folder)"/>
  <arg name="camera" default="camera" doc="the driver's namespace"/>
  <arg name="sim" default="false"/>
  <arg name="sensor" default="d435"/>
  <arg name="people" default="2"/>
  <arg name="rate" default="15"/>
  <arg name="rviz" default="false"/>
  <arg name="camera_kind" default="stereo" doc="stereo: the dense net for the active-stereo cameras at every image size (640x480 too); auto: by the image size; other: the one model"/>
  <arg name="hands_from" default="tracker" doc="tracker: beside a skeleton tracker; detector: the camera alone (needs a detector: detector:=PATH); both"/>
  <include if="$(arg sim)" file="$(find hand_orientation)/launch/sim_demo.launch">
    <arg name="detector" value="$(arg detector)"/>
    <arg name="hands_from" value="$(arg hands_from)"/>
    <arg name="tracker" value="$(eval arg('hands_from') != 'detector')"/>
    <arg name="sensor" value="$(arg sensor)"/>
    <arg name="people" value="$(arg people)"/>
    <arg name="rate" value="$(arg rate)"/>
    <arg name="rviz" value="$(arg rviz)"/>
    <arg name="image" value="$(arg camera)/depth/image_rect_raw"/>
    <arg name="camera_info" value="$(arg camera)/depth/camera_info"/>
  </include>
  <include unless="$(arg sim)" file="$(find hand_orientation)/launch/node.launch">
    <arg name="camera_kind" value="$(arg camera_kind)"/>
    <arg name="detector" value="$(arg detector)"/>
    <arg name="hands_from" value="$(arg hands_from)"/>
    <arg name="image" value="$(arg camera)/depth/image_rect_raw"/>
    <arg name="camera_info" value="$(arg camera)/depth/camera_info"/>
  </include>
</launch>
