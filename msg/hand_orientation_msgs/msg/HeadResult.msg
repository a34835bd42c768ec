# One pose head's answer for a hand.
string head                          # "quaternion", "rot6d" or "keypoint"
geometry_msgs/Quaternion orientation # hand -> image frame rotation (hand axes: x thumb side, y fingers, z out of the palm)
