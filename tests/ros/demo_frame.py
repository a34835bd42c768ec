"""The first frame of a bag (depth image, camera_info, the tracker's tf after it) and its
static tf, for the feeders of tests/ros/ that restamp and resend one frame."""

import copy

import rosbag


def first_frame(bag_path):
    """({topic: message} for /camera/depth/image_raw, /camera/depth/camera_info, /tf; the
    /tf_static message)."""
    frame, static = {}, None
    with rosbag.Bag(bag_path) as bag:
        for topic, msg, _ in bag.read_messages():
            if topic == "/tf_static":
                static = msg
            elif topic in ("/camera/depth/image_raw", "/camera/depth/camera_info"):
                frame[topic] = msg
            elif topic == "/tf" and "/camera/depth/image_raw" in frame:
                frame["/tf"] = msg
                break
    return frame, static


def restamped(frame, stamp):
    """Copies of `frame`'s depth image, camera_info and tracker tf (from `first_frame`), each
    stamped `stamp`: the frame as a live camera and tracker would send it now."""
    image = copy.deepcopy(frame["/camera/depth/image_raw"])
    info = copy.deepcopy(frame["/camera/depth/camera_info"])
    tf = copy.deepcopy(frame["/tf"])
    image.header.stamp = info.header.stamp = stamp
    for t in tf.transforms:
        t.header.stamp = stamp
    return image, info, tf
