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


# The README's Python block names messages a rospy callback gets; these lines give them from the
# demo bag (its first image after a tracker transform, the camera_info before it, and a
# tf2_ros.Buffer with every /tf and /tf_static message up to it), then the block runs as written,
# in a fresh interpreter.
README_PRELUDE = '''
import rosbag, rospy, tf2_ros
tf_buffer = tf2_ros.Buffer(rospy.Duration(60), debug=False)  # no master needed
image_msg = info_msg = None
tracked = False
with rosbag.Bag({bag!r}) as bag:
    for topic, msg, _ in bag.read_messages():
        if topic in ("/tf", "/tf_static"):
            tracked |= topic == "/tf"
            for t in msg.transforms:
                (tf_buffer.set_transform_static if topic == "/tf_static" else tf_buffer.set_transform)(t, "bag")
        elif topic.endswith("camera_info"):
            info_msg = msg
        elif topic.endswith("image_raw") and info_msg is not None and tracked:
            image_msg = msg
            break
'''

README_CHECKS = '''
assert len(hands) >= 1 and all(h.ok for h in hands), hands
assert len(est.estimate_ros(image_msg, info_msg, tf_buffer)) >= 2  # the tracker's hands of the frame
d, l = ho.render_scene(seed=3, sensor="azure_nfov")
assert azure.width == d.shape[1] and azure.height == d.shape[0] and raw.dtype == "uint16"
[one] = est.estimate(d, azure, [ho.Hand(l["side"], l["tracker_guess"])])
assert one.ok, one.error
print("readme ok")
'''


def test_the_readme_python_block_runs_as_written(root, demo_bag):
    """Every line of the README's Python section, in a fresh `.venv/bin/python` with only what
    set-up installed (command (a)), the rospy messages taken from the demo bag."""
    readme = (root / "README.md").read_text()
    section = readme.split("\n## Python\n", 1)[1]
    block = section.split("```python\n", 1)[1].split("\n```", 1)[0]
    script = README_PRELUDE.format(bag=str(demo_bag)) + block + "\n" + README_CHECKS
    run = subprocess.run([str(root / ".venv/bin/python"), "-c", script], cwd=root, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stderr[-3000:]
    assert "readme ok" in run.stdout
