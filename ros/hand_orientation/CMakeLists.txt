cmake_minimum_required(VERSION 3.0.2)
project(hand_orientation)
# The nodes are built by cargo (scripts/setup.sh), not by catkin; this file lets the package sit
# in a catkin workspace beside hand_orientation_msgs.
find_package(catkin REQUIRED)
catkin_package()
