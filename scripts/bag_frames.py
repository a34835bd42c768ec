"""A bag's depth frames for the Python tools (scripts/reference_pipeline.py, scripts/soak.py):
every tf into one tf2 buffer, the first CameraInfo, the static transforms, and each depth
image's serialised bytes, in bag order."""

import warnings

import rosbag
import rospy
import tf2_ros

# the tracker frames of the demo bag's two people (openni_tracker's names)
HANDS = ["left_hand_1", "right_hand_1", "left_hand_2", "right_hand_2"]


def read_bag(path):
    """(tf2_ros.BufferCore with every /tf and /tf_static, the first CameraInfo, the static
    TransformStamped list, [raw sensor_msgs/Image bytes of the depth topic])."""
    # rosbag's own message classes work in tf2 but make it warn about their type names
    warnings.filterwarnings("ignore", message="(translation|rotation) should be of type")
    buffer = tf2_ros.BufferCore(rospy.Duration(3600))
    info, statics, images = None, [], []
    with rosbag.Bag(str(path)) as bag:
        for topic, msg, _ in bag.read_messages(topics=["/tf", "/tf_static"]):
            for t in msg.transforms:
                if topic == "/tf_static":
                    buffer.set_transform_static(t, "bag")
                    statics.append(t)
                else:
                    buffer.set_transform(t, "bag")
        for _, msg, _ in bag.read_messages():
            if msg._type == "sensor_msgs/CameraInfo":
                info = msg
                break
        for topic, raw, _ in bag.read_messages(raw=True):
            # the drivers' depth topics: openni and Azure Kinect, Kinect v2, RealSense
            if raw[0] == "sensor_msgs/Image" and topic.endswith(("depth/image_raw", "depth/image", "depth/image_rect_raw")):
                images.append(bytes(raw[1]))
    return buffer, info, statics, images
