"""`hand_orientation replay` streams a bag: its memory does not grow with the bag's length."""

import subprocess
import sys

PEAK_RSS = """
import resource, subprocess, sys
subprocess.run(sys.argv[1:], check=True, stdout=subprocess.DEVNULL)
print(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)
"""


def write_bag(path, frames):
    """`frames` VGA depth frames (600 KiB each, uncompressed) with their camera_info."""
    import rosbag
    import rospy
    from sensor_msgs.msg import CameraInfo, Image

    info = CameraInfo(width=640, height=480, K=[570.3, 0, 319.5, 0, 570.3, 239.5, 0, 0, 1])
    info.P = [570.3, 0, 319.5, 0, 0, 570.3, 239.5, 0, 0, 0, 1, 0]
    info.header.frame_id = "camera_depth_optical_frame"
    pixels = bytes(range(256)) * (640 * 480 * 2 // 256)
    with rosbag.Bag(str(path), "w") as bag:
        for i in range(frames):
            t = rospy.Time(1000 + i // 30, (i % 30) * 33_000_000)
            info.header.stamp = t
            image = Image(height=480, width=640, encoding="16UC1", step=1280, data=pixels)
            image.header = info.header
            bag.write("/camera/depth/camera_info", info, t)
            bag.write("/camera/depth/image_raw", image, t)


def peak_rss_mb(root, bag):
    cmd = [str(root / "target/release/hand_orientation"), "replay", str(bag), "--quiet"]
    out = subprocess.run([sys.executable, "-c", PEAK_RSS, *cmd], check=True, capture_output=True, text=True, timeout=300)
    return int(out.stdout.split()[-1]) / 1024.0


def test_replay_memory_does_not_grow_with_the_bag(root, tmp_path):
    short, long = tmp_path / "short.bag", tmp_path / "long.bag"
    write_bag(short, 20)
    write_bag(long, 420)  # 240 MiB more depth images than the short one
    grown = peak_rss_mb(root, long) - peak_rss_mb(root, short)
    assert grown < 60, f"replay's peak memory grew by {grown:.0f} MiB for 240 MiB more bag"
