# The estimate for one tracked hand. Positions are in the image's optical frame (the array's
# header.frame_id), metres. Hand frame (both sides right-handed): y from the wrist towards the
# fingers, z out of the palm, x = y x z (towards the thumb on a right hand, the little finger on
# a left one).
string side                          # "left" or "right"
uint8 user_id                        # the tracker's user number (0 if unknown)
string tracker_frame                 # tf frame of the tracker's guess, e.g. "left_hand_1"
string frame                         # tf frame published for this hand: <tracker_frame>_orientation
geometry_msgs/Point tracker_position # the tracker's guess
geometry_msgs/Point center           # refined hand centre (between middle- and ring-finger roots)
float64 center_u                     # ... in image pixels
float64 center_v
geometry_msgs/Quaternion orientation # hand -> image frame rotation of the selected head
string head                          # which head "orientation" comes from
geometry_msgs/Point[] keypoints      # wrist, index root, pinkie root (empty unless the keypoint or dense head ran)
geometry_msgs/Point[] joints         # the 25 joints of the WebXR hand skeleton, in its order (wrist,
                                     # thumb metacarpal .. tip, index .. pinky metacarpal .. tip);
                                     # empty unless the dense head ran
float64[] joint_spread               # per joint: the spread of the dense head's votes (m)
HeadResult[] heads                   # every head that ran
float64 disagreement_deg             # largest angle between two heads (0 with one head)
float64 confidence                   # 0..1: valid depth in the crop times agreement of the heads
                                     # (times the tightness of the dense head's palm votes)
