#!/usr/bin/env python3
"""Soak: the node fed like a live Kinect + openni_tracker for a while, watched from outside.

Starts its own roscore on a free port and `hand_orientation_node` (its defaults, or --param
name=value), then publishes the demo bag's depth frames in a loop at --rate Hz (0: as fast as
this publisher can), each with a fresh stamp and, just before it, the tracker's tf for that
frame re-stamped (openni_depth_frame → left/right_hand_1/2, from the bag) — so the node sees a
live camera, not a replay. Measures:

  offered / accepted / answered frames (the node's queue of one drops frames it is too slow
  for; `accepted` is what the node took from its queue, from its final count on stdout),
  latency of each answer (image stamp → /hand_orientation/hands received, and the node's own
  latency_ms), the node's RSS every few seconds (first vs last minute: flat?).

    python3 scripts/soak.py --rate 30 --minutes 10 --json out/soak/30hz.json
    python3 scripts/soak.py --rate 0 --minutes 10 --json out/soak/max.json
    python3 scripts/soak.py --rate 30 --minutes 30 --faults --json out/soak/faults.json

With --clutter N, every frame of the bag gets N hand-sized domes (ellipses of 18 × 9 cm rising
3 cm, 0.8–3 m away, seeded) pasted in front of the scene before the loop starts: a camera-only
node's detector takes many of them for hands, so each frame has many more hands to localize and
estimate; the report has the node's count of frames in which the detector reached its cap of
32 and of its throttled warnings.

With --faults, one fault every --fault-every seconds, in turn: the tracker's tf stops for 10 s;
camera_info switches to half the resolution for 5 s (the images do not: those frames are bad);
a burst of 1000 bad depth frames (wrong encoding, truncated, empty) as fast as they go;
roscore killed and restarted on its port (the node and this publisher keep their
connections). A good frame is one sent with valid camera_info and the tracker's tf: the report
counts how many of them the node answered with hands, latency p50 / p99 and RSS at start and
end.
"""

import argparse
import json
import os
import pathlib
import signal
import socket
import struct
import subprocess
import sys
import threading
import time

ROOT = pathlib.Path(__file__).resolve().parents[1]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def rss_mb(pid):
    try:
        for line in open(f"/proc/{pid}/status"):
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def quantile(values, q):
    if not values:
        return None
    s = sorted(values)
    return s[round((len(s) - 1) * q)]


def cluttered(raw, width, height, fx, count, seed):
    """The 16UC1 Image message bytes `raw` with `count` hand-sized domes pasted over its depth,
    in front of whatever the frame shows: ellipses of 18 × 9 cm at any angle, 0.8–3 m away,
    rising 3 cm towards their middle in three steps (a flat disc the detector takes for a wall,
    a dome for a hand)."""
    import array
    import math
    import random
    rng = random.Random(seed)
    out = bytearray(raw)
    start = len(out) - width * height * 2
    depth = memoryview(out)[start:].cast("H")

    def ellipse(u, v, a, b, angle, value):
        c, s = math.cos(angle), math.sin(angle)
        half_h = math.sqrt((a * s) ** 2 + (b * c) ** 2)
        # (dx c + dy s)²/a² + (−dx s + dy c)²/b² ≤ 1: per row a quadratic in dx
        qa = c * c / (a * a) + s * s / (b * b)
        for y in range(max(0, int(v - half_h)), min(height, int(v + half_h) + 1)):
            dy = y - v
            qb = 2 * dy * (c * s / (a * a) - s * c / (b * b))
            qc = dy * dy * (s * s / (a * a) + c * c / (b * b)) - 1
            disc = qb * qb - 4 * qa * qc
            if disc < 0:
                continue
            r = math.sqrt(disc)
            x0 = max(0, int(u + (-qb - r) / (2 * qa)))
            x1 = min(width, int(u + (-qb + r) / (2 * qa)) + 1)
            if x1 > x0:
                depth[y * width + x0:y * width + x1] = array.array("H", [value]) * (x1 - x0)

    for _ in range(count):
        z = rng.uniform(0.8, 3.0)
        a, b = 0.5 * 0.18 * fx / z, 0.5 * 0.09 * fx / z
        u, v, angle = rng.uniform(0, width), rng.uniform(0, height), rng.uniform(0, math.pi)
        for scale, rise in ((1.0, 0.0), (0.75, 0.015), (0.45, 0.03)):
            ellipse(u, v, a * scale, b * scale, angle, int((z - rise) * 1000))
    depth.release()
    return out


def _serialized(msg):
    import io

    buf = io.BytesIO()
    msg.serialize(buf)
    return buf.getvalue()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rate", type=float, default=30.0, help="frames per second offered (0: as fast as possible)")
    ap.add_argument("--minutes", type=float, default=10.0)
    ap.add_argument("--bag", type=pathlib.Path, default=ROOT / "bags" / "demo.bag")
    ap.add_argument("--param", action="append", default=[], help="node private parameter name=value (YAML value)")
    ap.add_argument("--json", type=pathlib.Path, required=True)
    ap.add_argument("--faults", action="store_true", help="inject faults on a schedule (see above)")
    ap.add_argument("--fault-every", type=float, default=30.0, help="seconds between faults")
    ap.add_argument("--clutter", type=int, default=0, help="hand-sized blobs pasted into every frame (see above)")
    args = ap.parse_args()

    port = free_port()
    env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_HOSTNAME="127.0.0.1", PYTHONUNBUFFERED="1")
    os.environ.update(env)
    def start_core():
        proc = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        deadline = time.time() + 40
        while subprocess.run(["rosparam", "get", "/run_id"], env=env, capture_output=True).returncode != 0:
            if time.time() > deadline:
                sys.exit("roscore does not answer")
            time.sleep(0.2)
        return proc

    def stop_core(proc):
        os.killpg(proc.pid, signal.SIGINT)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)

    cores = [start_core()]
    node = None
    try:
        for p in args.param:
            name, value = p.split("=", 1)
            subprocess.run(["rosparam", "set", f"/hand_orientation/{name}", value], env=env, check=True)

        import rospy
        import tf2_ros
        from sensor_msgs.msg import CameraInfo, Image
        from tf2_msgs.msg import TFMessage
        from hand_orientation_msgs.msg import HandOrientationArray
        from bag_frames import HANDS, read_bag

        # frames: raw Image bytes (stamp patched per send), the tracker's transforms at each
        buffer, info, statics, images = read_bag(args.bag)
        frames = []
        for raw in images:
            stamp = Image().deserialize(raw).header.stamp
            tracker = []
            for hand in HANDS:
                try:
                    tracker.append(buffer.lookup_transform_core("openni_depth_frame", hand, stamp))
                except tf2_ros.TransformException:
                    pass
            if args.clutter:
                msg = Image().deserialize(raw)
                if msg.encoding != "16UC1" or msg.step != 2 * msg.width:
                    sys.exit(f"--clutter needs 16UC1 frames without padding, not {msg.encoding}")
                raw = cluttered(raw, msg.width, msg.height, info.K[0], args.clutter, seed=len(frames))
            frames.append((bytearray(raw), tracker))

        rospy.init_node("soak", anonymous=True, disable_signals=True)
        image_pub = rospy.Publisher("/depth/image_raw", Image, queue_size=1)
        info_pub = rospy.Publisher("/depth/camera_info", CameraInfo, queue_size=1, latch=True)
        tf_pub = rospy.Publisher("/tf", TFMessage, queue_size=10)
        static_pub = rospy.Publisher("/tf_static", TFMessage, queue_size=1, latch=True)
        answers = []
        lock = threading.Lock()

        answered_stamps = set()

        def on_hands(msg):
            now = rospy.Time.now()
            with lock:
                answers.append(((now - msg.header.stamp).to_sec() * 1e3, msg.latency_ms, len(msg.hands)))
                if msg.hands:
                    answered_stamps.add(msg.header.stamp.to_nsec())

        rospy.Subscriber("/hand_orientation/hands", HandOrientationArray, on_hands, queue_size=100)
        static_pub.publish(TFMessage(transforms=statics))

        node = subprocess.Popen([str(ROOT / "target" / "release" / "hand_orientation_node"), "__name:=hand_orientation"],
                                env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
        log = []
        threading.Thread(target=lambda: log.extend(iter(node.stdout.readline, "")), daemon=True).start()
        deadline = time.time() + 60
        while image_pub.get_num_connections() == 0 or tf_pub.get_num_connections() == 0:
            if time.time() > deadline or node.poll() is not None:
                sys.exit("the node did not subscribe:\n" + "".join(log))
            time.sleep(0.1)
        time.sleep(1.0)

        class Raw(Image):
            """An Image whose serialisation is given (the bag's bytes with a new stamp): the
            publisher costs a socket write, not a Python serialisation of 600 kB."""
            __slots__ = ["buf"]
            _has_header = False

            def __init__(self, buf):
                super().__init__()
                self.buf = buf

            def serialize(self, buff):
                buff.write(self.buf)

        rss = []
        offered = 0
        start = time.time()
        end = start + args.minutes * 60
        next_rss = start
        period = 1.0 / args.rate if args.rate > 0 else 0.0
        info.header.stamp = rospy.Time.now()
        start_stamp = info.header.stamp.to_sec()
        info_pub.publish(info)
        time.sleep(0.5)  # camera_info reaches the node before the first image
        half = CameraInfo()
        half.deserialize(_serialized(info))
        half.width, half.height = info.width // 2, info.height // 2
        half.K = [v / 2 if i in (0, 2, 4, 5) else v for i, v in enumerate(info.K)]
        faults = ["tf_gone", "resolution", "burst", "roscore_restart"]
        fault_log = []
        good_stamps = []
        next_fault = start + args.fault_every
        next_send = start
        fault, fault_until = None, 0.0
        while time.time() < end:
            now = time.time()
            if args.faults and fault is None and now >= next_fault:
                fault = faults[len(fault_log) % len(faults)]
                fault_log.append({"fault": fault, "at_s": now - start})
                next_fault += args.fault_every
                if fault == "tf_gone":
                    fault_until = now + 10.0
                elif fault == "resolution":
                    info_pub.publish(half)
                    fault_until = now + 5.0
                elif fault == "burst":
                    header = Image().deserialize(bytes(frames[0][0])).header
                    for k in range(1000):
                        bad = Image(header=header, height=480, width=640)
                        bad.header.stamp = rospy.Time.now()
                        bad.encoding, bad.step, bad.data = [("rgb8", 1920, b"\0" * 64), ("16UC1", 1280, b"\0" * 1000), ("16UC1", 0, b"")][k % 3]
                        image_pub.publish(bad)
                    offered += 1000
                    time.sleep(0.5)  # the node's queue of one takes the last bad frame, not a good one
                    fault = None
                elif fault == "roscore_restart":
                    stop_core(cores[-1])
                    time.sleep(2.0)
                    cores.append(start_core())
                    fault = None
            if fault is not None and now >= fault_until:
                if fault == "resolution":
                    info_pub.publish(info)
                    time.sleep(0.2)  # the camera_info before the next image
                fault = None
            buf, tracker = frames[offered % len(frames)]
            stamp = rospy.Time.now()
            for t in tracker:
                t.header.stamp = stamp
            if fault != "tf_gone":
                tf_pub.publish(TFMessage(transforms=tracker))
            struct.pack_into("<II", buf, 4, stamp.secs, stamp.nsecs)
            image_pub.publish(Raw(bytes(buf)))
            if fault is None and tracker:
                good_stamps.append(stamp.to_nsec())
            offered += 1
            now = time.time()
            if now >= next_rss:
                rss.append((now - start, rss_mb(node.pid)))
                next_rss += 5.0
            if period:
                # a fault that paused the publisher is not made up for with a burst of frames
                next_send = max(next_send + period, time.time())
                time.sleep(max(0.0, next_send - time.time()))
        time.sleep(1.0)
        duration = time.time() - start - 1.0
        os.killpg(node.pid, signal.SIGINT)
        node.wait(20)
        time.sleep(0.2)
        final = [l for l in log if "frames accepted" in l]
        accepted = int(final[-1].split("frames accepted")[0].split()[-1]) if final else None
        node_answered = int(final[-1].split(" answered")[0].split()[-1]) if final else None
        node_bad = int(final[-1].split(" dropped as bad")[0].split()[-1]) if final and "dropped as bad" in final[-1] else 0
        cap = " with the detector at its cap"
        node_capped = int(final[-1].split(cap)[0].split()[-1]) if final and cap in final[-1] else 0
        with lock:
            e2e = [a[0] for a in answers]
            node_latency = [a[1] for a in answers]
            hands = [a[2] for a in answers]
        first = [r for t, r in rss if t <= 60 and r]
        last = [r for t, r in rss if t >= duration - 60 and r]
        report = {
            "command": " ".join(sys.argv),
            "rate_hz": args.rate, "minutes": args.minutes, "duration_s": duration, "params": args.param,
            "offered": offered, "offered_hz": offered / duration,
            "accepted": accepted, "answered_by_node": node_answered, "answers_received": len(answers),
            "dropped_by_queue": None if accepted is None else offered - accepted,
            # the node's own counts: every frame it took from its queue was answered or refused as
            # bad input (a fault's frame), none lost
            "refused_as_bad_by_node": node_bad,
            "every_accepted_frame_answered_or_refused": accepted is not None and node_answered + node_bad == accepted,
            "answered_hz": len(answers) / duration,
            "hands_per_answer": sum(hands) / max(len(hands), 1),
            "latency_ms": {"p50": quantile(e2e, 0.5), "p95": quantile(e2e, 0.95), "p99": quantile(e2e, 0.99), "max": quantile(e2e, 1.0)},
            "node_latency_ms": {"p50": quantile(node_latency, 0.5), "p99": quantile(node_latency, 0.99), "max": quantile(node_latency, 1.0)},
            "rss_mb": {"first_minute_mean": sum(first) / max(len(first), 1), "last_minute_mean": sum(last) / max(len(last), 1),
                       "max": max((r for _, r in rss if r), default=None), "samples": rss},
            "clutter": args.clutter,
            "capped_frames_by_node": node_capped,
            # the node's throttled warning of a frame in which its detector reached the cap
            "capped_warnings": sum("strongest" in l and "hands in a frame" in l for l in log),
            "node_log_tail": log[-5:],
        }
        if args.faults:
            with lock:
                missed = [s for s in good_stamps if s not in answered_stamps]
            report["faults"] = {
                "every_s": args.fault_every, "injected": fault_log,
                "good_frames": len(good_stamps), "good_frames_answered": len(good_stamps) - len(missed),
                "good_frames_missed": len(missed), "node_alive_at_end": node.returncode in (0, None) and bool(final),
                # frames the node took from its queue and neither answered nor counted as bad
                "accepted_frames_lost": None if accepted is None else accepted - node_answered - node_bad,
                "dropped_as_bad_by_node": node_bad,
                "missed_at_s": [round(s / 1e9 - start_stamp, 2) for s in missed],
            }
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1) + "\n")
        print(json.dumps({k: v for k, v in report.items() if k not in ("rss_mb", "node_log_tail")}, indent=1))
        print("rss", report["rss_mb"]["first_minute_mean"], "→", report["rss_mb"]["last_minute_mean"], "MB")
    finally:
        if node is not None and node.poll() is None:
            os.killpg(node.pid, signal.SIGKILL)
        stop_core(cores[-1])


if __name__ == "__main__":
    main()
