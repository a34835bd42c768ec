<?xml version="1.0"?>
<package format="2">
  <name>hand_orientation</name>
  <version>0.1.0</version>
  <description>
    3D orientation of every tracked human hand from single depth images, next to
    openni_tracker: one tf frame per hand. The nodes are Rust binaries of this repository
    (built by scripts/setup.sh); scripts/ holds the entry points rosrun and roslaunch find.
  </description>
  <maintainer email="hand_orientation@example.org">hand_orientation developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>
  <exec_depend>hand_orientation_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>rviz</exec_depend>
</package>
