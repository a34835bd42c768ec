"""Hand orientation from depth images — the Rust core of hand_orientation, for rospy and notebooks.

Camera frame: ROS optical frame (x right, y down, z forward), metres.
"""

from ._native import __version__, project, unproject

__all__ = ["__version__", "project", "unproject"]
