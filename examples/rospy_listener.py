#!/usr/bin/env python3
"""A rospy node that estimates hand orientations itself with the hand_orientation module:
subscribes a depth image and its camera_info, reads openni_tracker's hand frames from tf, and
prints one line per hand.

    source scripts/env.sh
    .venv/bin/python examples/rospy_listener.py [--image /camera/depth/image_raw] [--frames N]
"""

import argparse
import threading

import rospy
import tf2_ros
from sensor_msgs.msg import CameraInfo, Image

import hand_orientation as ho


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--image", default="/camera/depth/image_raw")
    p.add_argument("--info", default="/camera/depth/camera_info")
    p.add_argument("--frames", type=int, default=0, help="stop after this many frames with hands (0: run on)")
    args = p.parse_args(rospy.myargv()[1:])

    rospy.init_node("hand_orientation_listener")
    estimator = ho.Estimator()
    tf_buffer = tf2_ros.Buffer()
    tf2_ros.TransformListener(tf_buffer)
    latest_info = {}
    done = threading.Event()
    answered = [0]

    def on_info(msg):
        latest_info["msg"] = msg

    def on_image(msg):
        if "msg" not in latest_info:
            return
        try:
            hands = estimator.estimate_ros(msg, latest_info["msg"], tf_buffer, timeout=0.05)
        except ho.Error as e:
            rospy.logwarn_throttle(5.0, f"dropped a frame: {e}")
            return
        for h in hands:
            if h.ok:
                q = ", ".join(f"{v:+.3f}" for v in h.quaternion)
                print(f"{msg.header.stamp.to_sec():.3f} {h.tracker_frame}: centre {h.center.round(3).tolist()} m, "
                      f"quaternion (x, y, z, w) ({q}), confidence {h.confidence:.2f}", flush=True)
        if any(h.ok for h in hands):
            answered[0] += 1
            if args.frames and answered[0] >= args.frames:
                done.set()

    rospy.Subscriber(args.info, CameraInfo, on_info, queue_size=1)
    rospy.Subscriber(args.image, Image, on_image, queue_size=1, buff_size=2 ** 24)
    while not rospy.is_shutdown() and not done.is_set():
        done.wait(0.1)


if __name__ == "__main__":
    main()
