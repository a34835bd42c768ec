"""The examples, run as a user runs them: the rospy listener against a real roscore fed by
`rosbag play` of the demo bag, and the notebook-style script."""

import os
import signal
import subprocess
import sys
import time


def test_the_rospy_listener_prints_orientations_from_a_played_bag(root, demo_bag, roscore):
    listener = subprocess.Popen([sys.executable, str(root / "examples/rospy_listener.py"), "--frames", "5"], env=roscore,
                                stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    time.sleep(3)
    play = subprocess.Popen(["rosbag", "play", str(demo_bag)], env=roscore, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        out, _ = listener.communicate(timeout=60)
    finally:
        for p in (listener, play):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGINT)
                p.wait(10)
    lines = [l for l in out.splitlines() if "quaternion (x, y, z, w)" in l]
    assert listener.returncode == 0, out
    assert len(lines) >= 5, out
    assert any("left_hand_1" in l for l in lines) and any("right_hand_2" in l for l in lines), out


def test_the_notebook_script_saves_a_picture(root, tmp_path):
    out = tmp_path / "example.png"
    run = subprocess.run([sys.executable, str(root / "examples/render_and_estimate.py"), "--seed", "3", "--out", str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "error" in run.stdout and out.read_bytes()[:4] == b"\x89PNG"
