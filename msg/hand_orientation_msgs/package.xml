<?xml version="1.0"?>
<package format="2">
  <name>hand_orientation_msgs</name>
  <version>0.1.0</version>
  <description>Messages of hand_orientation: per-hand orientation estimates from depth images.</description>
  <maintainer email="hand_orientation@example.org">hand_orientation developers</maintainer>
  <license>MIT</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <depend>std_msgs</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>message_runtime</exec_depend>
</package>
