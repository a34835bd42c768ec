#!/usr/bin/env python3
"""Checks the node's tf frames against ground truth, as a rospy user would: a real tf2_ros
listener looks up every `<tracker frame>_orientation` frame at each ground-truth stamp.

    tf_checker.py --seconds 20 [--truth /hand_orientation_sim/ground_truth] [--idle 3] [--joints]
                  [--by-position]

Prints one JSON line: truth hands seen, frames found, mean orientation error (thesis metric:
mean of the three axis angles, degrees) and mean centre error (m). With --joints, also the
joints of the node's messages against the truth's (mean distance, m), the skeleton markers
seen, and the per-joint tf frames (`<hand frame>_<joint>`) against the message's joints. With
--by-position, each truth hand is the node's hand nearest to it at that stamp (within 10 cm),
looked up by the frame the node names (the detector's hands carry ids, not the tracker's names),
and the share of those hands whose side is the truth's is reported.
"""

import argparse
import json
import math
import threading
import time

import rospy
import tf2_ros
from hand_orientation_msgs.msg import HandOrientationArray
from visualization_msgs.msg import MarkerArray

# the per-joint frames the check looks up (of the 25: the wrist and a fingertip)
JOINT_FRAMES = {"wrist": 0, "index_finger_tip": 9}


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


def distance(a, b):
    return math.sqrt((a.x - b.x) ** 2 + (a.y - b.y) ** 2 + (a.z - b.z) ** 2)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--truth", default="/hand_orientation_sim/ground_truth")
    p.add_argument("--seconds", type=float, default=20.0)
    p.add_argument("--idle", type=float, default=3.0, help="stop this long after the last truth message")
    p.add_argument("--joints", action="store_true", help="check the joints, skeleton markers and joint frames")
    p.add_argument("--hands", default="/hand_orientation/hands")
    p.add_argument("--markers", default="/hand_orientation/markers")
    p.add_argument("--by-position", action="store_true", help="match the node's hands to the truth by position")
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
    estimates = {}  # image stamp → the node's message
    skeletons = []  # points per skeleton marker

    def on_hands(msg):
        with lock:
            estimates[msg.header.stamp.to_nsec()] = msg

    def on_markers(msg):
        with lock:
            skeletons.extend(len(m.points) for m in msg.markers if m.ns == "hand_skeleton")

    if args.joints or args.by_position:
        rospy.Subscriber(args.hands, HandOrientationArray, on_hands, queue_size=100)
        rospy.Subscriber(args.markers, MarkerArray, on_markers, queue_size=100)
    start = time.time()
    while not rospy.is_shutdown() and time.time() - start < args.seconds:
        with lock:
            if truths and time.time() - last[0] > args.idle:
                break
        time.sleep(0.1)
    time.sleep(0.5)  # the node's answer to the last frame
    seen = found = same_side = 0
    errors, centres = [], []
    joint_errors, joint_frames, joint_frame_errors, joint_counts = [], 0, [], set()
    with lock:
        batch = list(truths)
        by_stamp = dict(estimates)
        skeleton_points = sorted(set(skeletons))
    for msg in batch:
        for hand in msg.hands:
            seen += 1
            child = hand.tracker_frame + "_orientation"
            if args.by_position:
                estimate = by_stamp.get(msg.header.stamp.to_nsec())
                near = sorted(estimate.hands if estimate else [], key=lambda h: distance(h.center, hand.center))
                near = [h for h in near if distance(h.center, hand.center) < 0.1]
                if not near:
                    continue
                child = near[0].frame
                same_side += near[0].side == hand.side
            try:
                t = buffer.lookup_transform(msg.header.frame_id, child, msg.header.stamp, rospy.Duration(0.0))
            except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
                continue
            found += 1
            errors.append(axis_error_deg(t.transform.rotation, hand.orientation))
            d = t.transform.translation
            c = hand.center
            centres.append(math.sqrt((d.x - c.x) ** 2 + (d.y - c.y) ** 2 + (d.z - c.z) ** 2))
            if not args.joints:
                continue
            estimate = by_stamp.get(msg.header.stamp.to_nsec())
            mine = [h for h in (estimate.hands if estimate else []) if h.tracker_frame == hand.tracker_frame]
            if not mine:
                continue
            joints = mine[0].joints
            joint_counts.add(len(joints))
            if len(joints) != len(hand.joints) or not joints:
                continue
            joint_errors.append(sum(distance(a, b) for a, b in zip(joints, hand.joints)) / len(joints))
            for name, j in JOINT_FRAMES.items():
                try:
                    f = buffer.lookup_transform(msg.header.frame_id, f"{child}_{name}", msg.header.stamp, rospy.Duration(0.0))
                except (tf2_ros.LookupException, tf2_ros.ExtrapolationException, tf2_ros.ConnectivityException):
                    continue
                joint_frames += 1
                joint_frame_errors.append(distance(f.transform.translation, joints[j]))
    result = {
        "truth_messages": len(batch),
        "truth_hands": seen,
        "found": found,
        "orientation_mean_deg": sum(errors) / len(errors) if errors else None,
        "center_mean_m": sum(centres) / len(centres) if centres else None,
    }
    if args.by_position:
        result["same_side_share"] = same_side / found if found else None
    if args.joints:
        result.update({
            "joint_counts": sorted(joint_counts),
            "joint_hands": len(joint_errors),
            "joint_error_mean_m": sum(joint_errors) / len(joint_errors) if joint_errors else None,
            "skeleton_points": skeleton_points,
            "joint_frames_found": joint_frames,
            "joint_frame_error_max_m": max(joint_frame_errors) if joint_frame_errors else None,
        })
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
