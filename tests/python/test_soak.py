"""scripts/soak.py, briefly: a real roscore and node fed like a live camera + tracker; the node
answers every frame it takes from its queue, with all four hands, and reports its counts."""

import json
import subprocess
import sys


def test_a_short_soak_answers_every_accepted_frame(root, tmp_path):
    out = tmp_path / "soak.json"
    run = subprocess.run([sys.executable, str(root / "scripts/soak.py"), "--rate", "30", "--minutes", "0.25", "--json", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stdout + run.stderr
    r = json.loads(out.read_text())
    assert r["offered"] > 100, r
    assert r["accepted"] and r["accepted"] <= r["offered"], r
    assert r["every_accepted_frame_answered"] and r["answers_received"] == r["accepted"], r
    # at 30 Hz the node keeps up (its median is about half a frame period): the queue drops
    # almost nothing
    assert r["dropped_by_queue"] <= 0.1 * r["offered"], r
    assert r["hands_per_answer"] > 3.5, r
    assert r["latency_ms"]["p50"] > 0 and r["rss_mb"]["max"] > 50, r
