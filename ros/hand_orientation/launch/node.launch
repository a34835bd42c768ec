<!-- hand_orientation_node beside a depth camera driver and openni_tracker (hands_from:=detector:
     the camera alone; both: the tracker's hands and the detector's where it has none).
     roslaunch hand_orientation node.launch camera:=camera -->
<launch>
  <arg name="camera" default="camera" doc="namespace of the depth camera (its depth/image_raw and depth/camera_info)"/>
  <arg name="image" default="$(arg camera)/depth/image_raw" doc="the depth image topic (16UC1 mm or 32FC1 m)"/>
  <arg name="camera_info" default="$(arg camera)/depth/camera_info" doc="its camera_info topic"/>
  <arg name="head" default="dense"/>
  <arg name="extra_heads" default="none"/>
  <arg name="smoothing" default="0.0"/>
  <arg name="views" default="1" doc="test-time in-plane views per crop (1-16)"/>
  <arg name="second_view_above_deg" default="30.0" doc="with 1 view: heads' disagreement beyond which a hand also gets its crop turned by 180 deg (negative: never)"/>
  <arg name="tolerance" default="0.1"/>
  <arg name="hands_from" default="tracker" doc="tracker, detector (no tracker needed) or both"/>
  <arg name="swap_sides" default="false" doc="true, false, or auto: the detector checks the tracker's sides"/>
  <arg name="detector" default="" doc="the hand detector's weights (empty: detector.ot in the model folder)"/>
  <arg name="camera_kind" default="auto" doc="auto: by the image size, the RealSense D400 sizes through the stereo variant of the dense net, the Azure Kinect, Femto and Kinect v2 depth modes through its tof variant; stereo or tof: every frame through that family's; other: none"/>
  <node pkg="hand_orientation" type="hand_orientation_node" name="hand_orientation" output="screen" required="true">
    <rosparam command="load" file="$(find hand_orientation)/config/node.yaml"/>
    <param name="head" value="$(arg head)"/>
    <param name="extra_heads" value="$(arg extra_heads)"/>
    <param name="smoothing" value="$(arg smoothing)"/>
    <param name="views" value="$(arg views)"/>
    <param name="second_view_above_deg" value="$(arg second_view_above_deg)"/>
    <param name="tolerance" value="$(arg tolerance)"/>
    <param name="hands_from" value="$(arg hands_from)"/>
    <param name="swap_sides" value="$(arg swap_sides)"/>
    <param name="detector" value="$(arg detector)"/>
    <param name="camera_kind" value="$(arg camera_kind)"/>
    <remap from="depth/image_raw" to="$(arg image)"/>
    <remap from="depth/camera_info" to="$(arg camera_info)"/>
  </node>
</launch>
