#!/usr/bin/env python3
"""Announces messages far larger than the node accepts, on both ends of its connections:

    oversized.py BAG

1. As a subscriber of the node's ``~hands``: a TCPROS connection header announcing 2 GiB.
2. As a publisher of the depth image topic (registered with the master, served by this script's
   own XML-RPC and TCP servers): a valid header, then a message announcing 2 GiB, trickled.
3. To the node's XML-RPC server (its slave API): a call announcing 2 GiB, of which 64 MiB are
   sent; and a call of 43 kB whose values nest a thousand arrays deep.
4. As a publisher of the depth image topic whose XML-RPC server takes the node's connection
   and never answers (a stopped or hung process), registered before the good publisher.

A node that trusts the announced length waits for the 2 GiB (and a sender that sends them makes
it hold them); one that bounds it closes the connection at once, or answers the XML-RPC call
with an error. A parser that recurses per nesting level overflows its thread's stack and aborts
the process. A node that waits for an answer for ever never connects to the publishers after
the hung one. Then one good frame of the bag goes to the node by an ordinary publisher, again
every half second until three are answered or GOOD_WAIT_S pass. Prints one JSON line: how long
the node kept each oversized connection open (seconds, ``null``: still open after the wait), the
status lines of the XML-RPC answers (``null``: none), whether the node still answers XML-RPC,
and how many good frames it answered with hands, the first after how many seconds.
"""

import json
import os
import socket
import struct
import sys
import threading
import time
import urllib.parse
import xmlrpc.client
from xmlrpc.server import SimpleXMLRPCServer

import rosbag
import rospy
from hand_orientation_msgs.msg import HandOrientationArray
from sensor_msgs.msg import CameraInfo, Image
from tf2_msgs.msg import TFMessage

WAIT_S = 5.0
GOOD_WAIT_S = 45.0
HUGE = 2**31


def header(fields):
    rows = b"".join(struct.pack("<I", len(r)) + r for r in (f"{k}={v}".encode() for k, v in fields.items()))
    return struct.pack("<I", len(rows)) + rows


def read_header(conn):
    (n,) = struct.unpack("<I", recv_exact(conn, 4))
    return recv_exact(conn, n)


def recv_exact(conn, n):
    data = b""
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            raise ConnectionError("closed")
        data += chunk
    return data


def open_for(conn, wait_s=WAIT_S):
    """Seconds until the peer closes `conn`, trickling a byte every 0.1 s; None if it stays open."""
    start = time.time()
    conn.settimeout(0.1)
    while time.time() - start < wait_s:
        try:
            if conn.recv(4096) == b"":
                return round(time.time() - start, 3)
        except socket.timeout:
            pass
        except OSError:
            return round(time.time() - start, 3)
        try:
            conn.sendall(b"a")
        except OSError:
            return round(time.time() - start, 3)
    return None


def huge_header_to_node_publisher(master, caller):
    code, _, node_uri = master.lookupNode(caller, "/hand_orientation")
    assert code == 1, node_uri
    code, msg, proto = xmlrpc.client.ServerProxy(node_uri).requestTopic(caller, "/hand_orientation/hands", [["TCPROS"]])
    assert code == 1, msg
    conn = socket.create_connection((proto[1], proto[2]))
    # the header's size, then its first row's: a row of 2 GiB of "a"s
    conn.sendall(struct.pack("<II", HUGE, HUGE - 4))
    try:
        return open_for(conn)
    finally:
        conn.close()


def huge_message_from_a_publisher(master, caller):
    tcp = socket.socket()
    tcp.bind(("127.0.0.1", 0))
    tcp.listen(1)
    rpc = SimpleXMLRPCServer(("127.0.0.1", 0), logRequests=False, allow_none=True)
    rpc.register_function(lambda caller_id, topic, protocols: [1, "", ["TCPROS", "127.0.0.1", tcp.getsockname()[1]]], "requestTopic")
    rpc.register_function(lambda caller_id: [1, "", os.getpid()], "getPid")
    threading.Thread(target=rpc.serve_forever, daemon=True).start()
    uri = f"http://127.0.0.1:{rpc.server_address[1]}/"
    topic = "/camera/depth/image_raw"
    master.registerPublisher(caller, topic, "sensor_msgs/Image", uri)
    tcp.settimeout(15.0)
    conn, _ = tcp.accept()
    try:
        read_header(conn)
        conn.sendall(header({"callerid": caller, "md5sum": Image._md5sum, "type": Image._type, "topic": topic}))
        conn.sendall(struct.pack("<I", HUGE))
        return open_for(conn)
    finally:
        conn.close()
        master.unregisterPublisher(caller, topic, uri)
        rpc.shutdown()


def xmlrpc_post(uri, body, announced):
    """POSTs `body` to `uri` announcing `announced` bytes; the answer's status line, or None when
    none comes within WAIT_S of the last byte (or the node closed the connection unanswered)."""
    u = urllib.parse.urlparse(uri)
    conn = socket.create_connection((u.hostname, u.port))
    try:
        conn.sendall(f"POST / HTTP/1.1\r\nHost: {u.hostname}\r\nContent-Type: text/xml\r\nContent-Length: {announced}\r\n\r\n".encode())
        for start in range(0, len(body), 1 << 20):
            conn.sendall(body[start:start + (1 << 20)])
        conn.settimeout(WAIT_S)
        answer = conn.recv(200)
        return answer.split(b"\r\n")[0].decode() if answer else None
    except (OSError, socket.timeout):
        return None
    finally:
        conn.close()


def abusive_xmlrpc_calls(master, caller):
    code, _, node_uri = master.lookupNode(caller, "/hand_orientation")
    assert code == 1, node_uri
    levels = 1000
    deep = (b"<?xml version='1.0'?><methodCall><methodName>getPid</methodName><params><param>"
            + b"<value><array><data>" * levels + b"</data></array></value>" * levels + b"</param></params></methodCall>")
    result = {"xmlrpc_long": xmlrpc_post(node_uri, b" " * (64 << 20), HUGE), "xmlrpc_deep": xmlrpc_post(node_uri, deep, len(deep))}
    try:
        code, _, pid = xmlrpc.client.ServerProxy(node_uri).getPid(caller)
        result["xmlrpc_alive"] = code == 1 and pid > 0
    except OSError:
        result["xmlrpc_alive"] = False
    return result


def register_hung_publisher(master, caller, topic):
    """A publisher of `topic` whose XML-RPC server accepts connections and never answers; the
    listening socket (keep it open)."""
    hung = socket.socket()
    hung.bind(("127.0.0.1", 0))
    hung.listen(16)
    held = []

    def accept_and_hold():
        try:
            while True:
                held.append(hung.accept())
        except OSError:  # closed at the end
            pass

    threading.Thread(target=accept_and_hold, daemon=True).start()
    uri = f"http://127.0.0.1:{hung.getsockname()[1]}/"
    master.registerPublisher(caller + "_hung", topic, "sensor_msgs/Image", uri)
    return hung


def main():
    rospy.init_node("oversized", anonymous=True)
    master = xmlrpc.client.ServerProxy(os.environ["ROS_MASTER_URI"])
    caller = rospy.get_name() + "_raw"
    frame = {}
    with rosbag.Bag(sys.argv[1]) as bag:
        for topic, msg, _ in bag.read_messages():
            if topic in ("/tf_static", "/camera/depth/image_raw", "/camera/depth/camera_info"):
                frame.setdefault(topic, msg)
            elif topic == "/tf" and "/camera/depth/image_raw" in frame:
                frame["/tf"] = msg
                break
    result = {"header_open_s": huge_header_to_node_publisher(master, caller), "message_open_s": huge_message_from_a_publisher(master, caller)}
    result.update(abusive_xmlrpc_calls(master, caller))
    hung = register_hung_publisher(master, caller, "/camera/depth/image_raw")
    time.sleep(0.5)
    # a good frame afterwards, by an ordinary publisher
    image_pub = rospy.Publisher("/camera/depth/image_raw", Image, queue_size=1)
    info_pub = rospy.Publisher("/camera/depth/camera_info", CameraInfo, queue_size=1, latch=True)
    tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=10)
    static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
    answers = []
    # (hands in the answer, when it came)
    rospy.Subscriber("/hand_orientation/hands", HandOrientationArray, lambda m: answers.append((len(m.hands), time.time())))
    time.sleep(1.5)
    static_pub.publish(frame["/tf_static"])
    start = time.time()
    with_hands = lambda: [t for n, t in answers if n > 0]
    while len(with_hands()) < 3 and time.time() - start < GOOD_WAIT_S:
        now = rospy.Time.now()
        image, info, tf = frame["/camera/depth/image_raw"], frame["/camera/depth/camera_info"], frame["/tf"]
        image.header.stamp = info.header.stamp = now
        for t in tf.transforms:
            t.header.stamp = now
        info_pub.publish(info)
        tf_pub.publish(tf)
        time.sleep(0.05)
        image_pub.publish(image)
        time.sleep(0.5)
    good = with_hands()
    result["good_frames_with_hands"] = len(good)
    result["first_good_answer_s"] = round(good[0] - start, 1) if good else None
    hung.close()
    print(json.dumps(result), flush=True)


if __name__ == "__main__":
    main()
