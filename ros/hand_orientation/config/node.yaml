# hand_orientation_node's private parameters with their defaults (load with rosparam).
head: dense                 # whose rotation is published: a head (dense, rot6d, quaternion, keypoint)
                            # or heads joined by + for the mean of their rotations, each with an
                            # optional :weight (dense:16+rot6d: a little more accurate, twice the work)
extra_heads: none           # heads run beside the published ones (comma-separated; "all": the three
                            # holistic ones)
# models: <checkout>/models   (default: the shipped models, found beside the binary or by the ROS package path)
tolerance: 0.1              # s: newest tracker tf may be this far from the image stamp
queue_size: 1               # depth images queued; 1 drops old frames when processing is slow
# threads: 2                (default: the cores available, at most 2) libtorch threads
views: 1                    # test-time in-plane views per crop (1-16; the shipped pose networks' crops have 2): more accurate, views x the network work
second_view_above_deg: 30.0  # with 1 view and two published heads: a hand whose heads disagree by more also gets its crop turned by 180 deg (<0: never)
min_confidence: 0.0         # a detected hand whose confidence (the probability that it is within 30 deg)
                            # is lower is not published; a tracker's hand always is, with its confidence
smoothing: 0.0              # temporal filter on SO(3): fraction of the previous estimate kept (0 = off)
hands_from: tracker          # tracker: a skeleton tracker's hand frames on /tf; detector: the hand
                            # detector on the depth alone (no tracker needed); both: the tracker's
                            # hands and the detector's where it has none
camera_kind: auto           # auto: frames of the RealSense D400 image sizes (848x480, 1280x720 and
                            # smaller D400 modes) go through the model folder's stereo variant
                            # (pose_dense.stereo.ot) where it has one, those of the Azure Kinect,
                            # Femto and Kinect v2 depth modes (640x576, 320x288, 512x512,
                            # 1024x1024, 512x424) through its tof variant (pose_dense.tof.ot; none ships);
                            # stereo or tof: every frame through that family's (a D400 at
                            # 640x480; depth registered to a colour camera); other: none
detector: ""                # the hand detector's weights ("": detector.ot in the model folder)
detector_frame_pattern: "{side}_hand_{id}"  # the detector's hands ({id}: the track, 1-255);
                            # with hands_from both the default is "{side}_hand_detected_{id}"
tracker_parent: openni_depth_frame
hand_frame_pattern: "{side}_hand_{user}"
max_users: 15
hand_frames: []             # explicit tracker frames instead of the pattern
swap_sides: false           # exchange left and right (trackers that mirror the user); auto: the
                            # detector compares the sides over the first 30 hands and decides once
frame_suffix: _orientation
joint_frames: false         # a tf frame per joint of the dense head (<hand frame>_<joint>)
cameras: [""]               # namespaces of depth cameras served by this one process
max_message_mb: 128         # a connection announcing a larger message is closed (whole process)
max_connections: 16         # XML-RPC connections served at once, and subscribers per topic; more are closed
idle_timeout: 10.0          # s: a connection whose peer sends (a subscriber: reads) nothing this long is closed
