#!/usr/bin/env python3
"""Attacks the node's tf buffer between good frames of the demo bag, watching its memory:

    tf_flood.py BAG NODE_PID [--transforms 1000000]

1. stamp flood: 8 /tf messages of N transforms each of one invented link, stamps 1 ns apart
   (about 86 MB a message, inside ~max_message_mb);
2. name flood: 64 /tf_static messages of 64 invented links whose names are 128 KB each;
3. link flood: 64 /tf_static messages of 64 invented links with short names (4096 in all, the
   buffer's bound: the simulator's latched camera links must not be pushed out).

The floods come from a process of their own (a publisher the node may cut off), the good
frames (the bag's first, restamped) from this one, 5 a second throughout; during the floods
every third good frame is followed by one under a camera_info of half the size and one whose
frame id is 10^6 characters long. Prints one JSON line:
the node's RSS (MB) before the attacks, its maximum during them and after them, and how many
good frames were answered with hands before, during and after.
"""

import copy
import json
import struct
import subprocess
import sys
import threading
import time

import numpy as np
from demo_frame import first_frame, restamped
import rospy
from hand_orientation_msgs.msg import HandOrientationArray
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage


def rss_mb(pid: int) -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    return float("nan")


def raw_message(cls, data: bytes):
    """A message of type `cls` whose serialisation is `data` (built without genpy objects)."""

    class Raw(cls):
        __slots__ = []
        _has_header = False

        def serialize(self, buff):
            buff.write(data)

    return Raw()


def stamp_flood(n: int, sec: int, parent: bytes, child: bytes) -> bytes:
    """A TFMessage of n transforms parent → child, stamps 1 ns apart from `sec`."""
    record = np.dtype([("seq", "<u4"), ("sec", "<u4"), ("nsec", "<u4"),
                       ("plen", "<u4"), ("parent", f"S{len(parent)}"),
                       ("clen", "<u4"), ("child", f"S{len(child)}"), ("t", "<f8", (7,))])
    a = np.zeros(n, dtype=record)
    a["sec"] = sec
    a["nsec"] = np.arange(n, dtype=np.uint32)
    a["plen"], a["parent"] = len(parent), parent
    a["clen"], a["child"] = len(child), child
    a["t"][:, 6] = 1.0  # identity rotation (x, y, z, w)
    return struct.pack("<I", n) + a.tobytes()


def links(names, parent: str, sec: int) -> bytes:
    out = [struct.pack("<I", len(names))]
    p = parent.encode()
    for name in names:
        c = name.encode()
        out.append(struct.pack("<III", 0, sec, 0) + struct.pack("<I", len(p)) + p
                   + struct.pack("<I", len(c)) + c + struct.pack("<7d", 0, 0, 0, 0, 0, 0, 1))
    return b"".join(out)


def flood(n: int) -> None:
    rospy.init_node("tf_flooder", anonymous=True)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
    static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=100, latch=True)
    time.sleep(1.5)  # connections
    sec = rospy.Time.now().secs
    stamps = raw_message(TFMessage, stamp_flood(n, sec, b"openni_depth_frame", b"flood_link"))
    for _ in range(8):
        tf_pub.publish(stamps)
        time.sleep(0.5)
    big = "n" * (128 << 10)
    for m in range(64):
        static_pub.publish(raw_message(TFMessage, links([f"{big}{m}_{k}" for k in range(64)], "camera_link", sec)))
        time.sleep(0.05)
    for m in range(64):
        static_pub.publish(raw_message(TFMessage, links([f"fake_{m}_{k}" for k in range(64)], "camera_link", sec)))
        time.sleep(0.02)
    time.sleep(1.0)


def main():
    if sys.argv[1] == "--flood":
        return flood(int(sys.argv[2]))
    bag_path, pid = sys.argv[1], int(sys.argv[2])
    n = int(sys.argv[sys.argv.index("--transforms") + 1]) if "--transforms" in sys.argv else 1_000_000
    rospy.init_node("tf_flood", anonymous=True)
    frame, static = first_frame(bag_path)
    image_pub = rospy.Publisher("/camera/depth/image_raw", Image, queue_size=1)
    info_pub = rospy.Publisher("/camera/depth/camera_info", CameraInfo, queue_size=1, latch=True)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
    static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=100, latch=True)
    phase = ["before"]
    answered = {"before": 0, "during": 0, "after": 0}
    rospy.Subscriber("/hand_orientation/hands", HandOrientationArray,
                     lambda m: answered.__setitem__(phase[0], answered[phase[0]] + (len(m.hands) > 0)))
    time.sleep(1.5)
    static_pub.publish(static)
    lock = threading.Lock()
    stop = [False]

    def good_frames():
        k = 0
        while not stop[0] and not rospy.is_shutdown():
            image, info, tf = restamped(frame, rospy.Time.now())
            if phase[0] == "during" and k % 3 == 1:
                # between the good frames: a camera_info of another size, then an image whose
                # frame id is 10^6 characters long (both dropped, the next good frame answered)
                bad_info = copy.deepcopy(info)
                bad_info.width, bad_info.height = info.width // 2, info.height // 2
                bad_image = copy.deepcopy(image)
                bad_image.header.frame_id = "f" * 1_000_000
                with lock:
                    info_pub.publish(bad_info)
                    image_pub.publish(image)
                    time.sleep(0.1)
                    info_pub.publish(info)
                    image_pub.publish(bad_image)
                    time.sleep(0.1)
            with lock:
                tf_pub.publish(tf)
                info_pub.publish(info)
                image_pub.publish(image)
            k += 1
            time.sleep(0.2)

    rss_max = [0.0]

    def watch():
        while not stop[0]:
            rss_max[0] = max(rss_max[0], rss_mb(pid))
            time.sleep(0.05)

    feeder = threading.Thread(target=good_frames, daemon=True)
    feeder.start()
    time.sleep(4.0)
    rss_start = rss_mb(pid)
    watcher = threading.Thread(target=watch, daemon=True)
    watcher.start()
    phase[0] = "during"
    flooder = subprocess.run([sys.executable, __file__, "--flood", str(n)], timeout=180)
    time.sleep(2.0)
    phase[0] = "after"
    time.sleep(6.0)
    stop[0] = True
    time.sleep(0.3)
    print(json.dumps({"rss_start_mb": rss_start, "rss_max_mb": rss_max[0], "rss_end_mb": rss_mb(pid),
                      "answered": answered, "transforms_per_message": n,
                      "flooder_exit": flooder.returncode}), flush=True)


if __name__ == "__main__":
    main()
