#!/usr/bin/env python3
"""Opens many idle connections to the node while it answers frames, watching its threads and
memory:

    connection_flood.py BAG NODE_PID [--connections 2000]

Good frames (the bag's first, restamped) go to the node 10 a second throughout. After 4 s, this
process opens N TCP connections to the node's XML-RPC port (its slave API), sends nothing on
them and holds them for 6 s, as a monitoring script that leaks sockets would; then it opens N/10
more to the TCPROS port of the node's ``~hands`` publisher and holds all for 6 s more. Then it
closes them, waits for the node's idle timeout and calls the node's XML-RPC ``getPid`` again, and
subscribes to ``~hands`` as a new subscriber would. Prints one JSON line: the node's threads and
RSS (MB) before, at most while the XML-RPC connections were held, at most while both were, and
after; the frames answered with hands per second before and while held; how many connections the
kernel accepted (the node may close them at once); whether XML-RPC answered after the flood, and
how many messages the new subscriber got.
"""

import json
import resource
import socket
import sys
import threading
import time
import urllib.parse
import xmlrpc.client
import os

from demo_frame import first_frame, restamped
import rospy
from hand_orientation_msgs.msg import HandOrientationArray
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage

BEFORE_S = 4.0
HOLD_S = 6.0
# the node's ~idle_timeout (10 s) and a margin
AFTER_S = 12.0


def status(pid: int) -> dict:
    out = {}
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "Threads"):
                out[key] = int(value.split()[0])
    return {"threads": out.get("Threads", -1), "rss_mb": out.get("VmRSS", 0) / 1024.0}


def open_idle(host: str, port: int, n: int) -> list:
    conns = []
    for _ in range(n):
        try:
            conns.append(socket.create_connection((host, port), timeout=2.0))
        except OSError:
            break
    return conns


def main():
    bag_path, pid = sys.argv[1], int(sys.argv[2])
    n = int(sys.argv[sys.argv.index("--connections") + 1]) if "--connections" in sys.argv else 2000
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    resource.setrlimit(resource.RLIMIT_NOFILE, (min(hard, max(soft, n + n // 10 + 256)), hard))
    rospy.init_node("connection_flood", anonymous=True)
    frame, static = first_frame(bag_path)
    image_pub = rospy.Publisher("/camera/depth/image_raw", Image, queue_size=1)
    info_pub = rospy.Publisher("/camera/depth/camera_info", CameraInfo, queue_size=1, latch=True)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=100)
    static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=100, latch=True)
    phase = ["warmup"]
    answered = {"warmup": 0, "before": 0, "held": 0, "after": 0}
    rospy.Subscriber("/hand_orientation/hands", HandOrientationArray,
                     lambda m: answered.__setitem__(phase[0], answered[phase[0]] + (len(m.hands) > 0)))
    time.sleep(1.5)
    static_pub.publish(static)
    stop = [False]

    def good_frames():
        while not stop[0] and not rospy.is_shutdown():
            image, info, tf = restamped(frame, rospy.Time.now())
            tf_pub.publish(tf)
            info_pub.publish(info)
            image_pub.publish(image)
            time.sleep(0.1)

    feeder = threading.Thread(target=good_frames, daemon=True)
    feeder.start()
    time.sleep(2.0)
    master = xmlrpc.client.ServerProxy(os.environ["ROS_MASTER_URI"])
    caller = rospy.get_name()
    code, _, node_uri = master.lookupNode(caller, "/hand_orientation")
    assert code == 1, node_uri
    code, _, proto = xmlrpc.client.ServerProxy(node_uri).requestTopic(caller, "/hand_orientation/hands", [["TCPROS"]])
    assert code == 1, proto
    url = urllib.parse.urlparse(node_uri)

    phase[0] = "before"
    base = status(pid)
    time.sleep(BEFORE_S)
    phase[0] = "held"
    held_start = time.time()

    def hold(seconds):
        peak = dict(base)
        t0 = time.time()
        while time.time() - t0 < seconds:
            s = status(pid)
            peak = {k: max(peak[k], s[k]) for k in peak}
            time.sleep(0.1)
        return peak

    conns = open_idle(url.hostname, url.port, n)
    peak_xmlrpc = hold(HOLD_S)
    conns += open_idle(proto[1], proto[2], n // 10)
    peak_both = hold(HOLD_S)
    opened = len(conns)
    held_s = time.time() - held_start
    phase[0] = "after"
    for c in conns:
        c.close()
    time.sleep(AFTER_S)
    try:
        code, _, node_pid = xmlrpc.client.ServerProxy(node_uri).getPid(caller)
        alive = code == 1 and node_pid == pid
    except OSError:
        alive = False
    late = [0]
    rospy.Subscriber("/hand_orientation/hands", HandOrientationArray, lambda m: late.__setitem__(0, late[0] + 1))
    time.sleep(3.0)
    end = status(pid)
    stop[0] = True
    time.sleep(0.3)
    print(json.dumps({
        "threads_before": base["threads"], "threads_max_xmlrpc": peak_xmlrpc["threads"],
        "threads_max": peak_both["threads"], "threads_after": end["threads"],
        "rss_before_mb": base["rss_mb"], "rss_max_mb": max(peak_xmlrpc["rss_mb"], peak_both["rss_mb"]),
        "rss_after_mb": end["rss_mb"], "new_subscriber_messages": late[0],
        "answered_per_s_before": answered["before"] / BEFORE_S, "answered_per_s_held": answered["held"] / held_s,
        "answered_after": answered["after"], "connections_opened": opened, "xmlrpc_alive_after": alive,
    }), flush=True)


if __name__ == "__main__":
    main()
