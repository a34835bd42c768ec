#!/usr/bin/env python3
"""Checks the node's tf frames against ground truth, as a rospy user would: a real tf2_ros
listener looks up every `<tracker frame>_orientation` frame at each ground-truth stamp.

    tf_checker.py --seconds 20 [--truth /hand_orientation_sim/ground_truth] [--idle 3]

Prints one JSON line: truth hands seen, frames found, mean orientation error (thesis metric:
mean of the three axis angles, degrees) and mean centre error (m).
"""

import argparse
import json
import math
import threading
import time

import rospy
import tf2_ros
from hand_orientation_msgs.msg import HandOrientationArray


def rotation(q):
    x, y, z, w = q.x, q.y, q.z, q.w
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ]


def axis_error_deg(a, b):
    ra, rb = rotation(a), rotation(b)
    angles = []
    for k in range(3):
        dot = sum(ra[i][k] * rb[i][k] for i in range(3))
        angles.append(math.degrees(math.acos(max(-1.0, min(1.0, dot)))))
    return sum(angles) / 3.0


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--truth", default="/hand_orientation_sim/ground_truth")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--idle", type=float, default=3.0, help="stop this long after the last truth message")
    args = p.parse_args()
    rospy.init_node("tf_checker", anonymous=True)
    buffer = tf2_ros.Buffer(cache_time=rospy.Duration(60))
    tf2_ros.TransformListener(buffer)
    truths = []
    last = [time.time()]
    lock = threading.Lock()

    def on_truth(msg):
        with lock:
            truths.append(msg)
            last[0] = time.time()

    rospy.Subscriber(args.truth, HandOrientationArray, on_truth, queue_size=100)
    start = time.time()
    while not rospy.is_shutdown() and time.time() - start < args.seconds:
        with lock:
            if truths and time.time() - last[0] > args.idle:
                break
        time.sleep(0.1)
    time.sleep(0.5)  # the node's answer to the last frame
    seen = found = 0
    errors, centres = [], []
    with lock:
        batch = list(truths)
    for msg in batch:
        for hand in msg.hands:
            seen += 1
            child = hand.tracker_frame + "_orientation"
            try:
                t = buffer.lookup_transform(msg.header.frame_id, child, msg.header.stamp, rospy.Duration(0.0))
            except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
                continue
            found += 1
            errors.append(axis_error_deg(t.transform.rotation, hand.orientation))
            d = t.transform.translation
            c = hand.center
            centres.append(math.sqrt((d.x - c.x) ** 2 + (d.y - c.y) ** 2 + (d.z - c.z) ** 2))
    result = {
        "truth_messages": len(batch),
        "truth_hands": seen,
        "found": found,
        "orientation_mean_deg": sum(errors) / len(errors) if errors else None,
        "center_mean_m": sum(centres) / len(centres) if centres else None,
    }
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
