"""A short pass of scripts/fuzz_python.py: every kind of argument the Python API can be given."""

import json
import subprocess
import sys


def test_a_short_fuzz_pass_raises_only_the_modules_errors(root, tmp_path):
    out = tmp_path / "fuzz.json"
    run = subprocess.run([sys.executable, str(root / "scripts/fuzz_python.py"), "--cases", "400", "--json", str(out)],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    report = json.loads(out.read_text())
    assert report["failures"] == 0 and report["cases"] == 400
    outcomes = report["outcomes"]
    # both sides are reached: some calls answer, some are refused with the module's errors
    assert any(k.startswith("answered") for k in outcomes), outcomes
    assert any(k.startswith("InputError") for k in outcomes), outcomes
    assert any(k.startswith("CameraError") for k in outcomes), outcomes
