"""scripts/steps_curve.py: the rot6d head's committed versions, evaluated from git, and the line
through their errors."""

import importlib.util
import json
import subprocess
import sys

import pytest


@pytest.fixture(scope="module")
def curve(root):
    spec = importlib.util.spec_from_file_location("steps_curve", root / "scripts/steps_curve.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_fit_recovers_a_line_and_its_slope(curve):
    xs = [15.0, 15.5, 16.0, 16.3]
    a, b = curve.fit(xs, [50.0 - 1.75 * x for x in xs])
    assert a == pytest.approx(50.0) and b == pytest.approx(-1.75)


def test_the_versions_come_from_history_oldest_first_ending_with_the_shipped_head(curve, root):
    versions, batch = curve.versions()
    steps = [s for s, _ in versions]
    assert steps == sorted(set(steps)), steps
    assert set(batch) == set(steps) and all(b > 0 for b in batch.values()), batch
    shipped = json.loads((root / "models/pose_rot6d.json").read_text())["training"]["steps"]
    assert steps[-1] == shipped


def test_the_newest_versions_are_evaluated_and_a_line_fitted(curve, root, tmp_path):
    if len(curve.versions()[0]) < 3:
        pytest.skip("a shallow clone: fewer than 3 versions of the rot6d head in its history")
    run = subprocess.run([sys.executable, str(root / "scripts/steps_curve.py"), "--out", str(tmp_path), "--last", "3",
                          "--samples", "16", "--seed", "5000000", "--fit-from", "0"],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    table = [line for line in run.stdout.splitlines() if line.startswith("| ") and line[2].isdigit()]
    assert len(table) == 3, run.stdout
    assert "| end to end |" in run.stdout and "b (° per doubling)" in run.stdout
    # each row is the eval of a git version beside the current other nets
    for steps, _ in curve.versions()[0][-3:]:
        meta = json.loads((tmp_path / f"rot6d_{steps}" / "pose_rot6d.json").read_text())
        assert meta["training"]["steps"] == steps
        assert (tmp_path / f"rot6d_{steps}" / "eval.json").exists()


def test_a_training_seed_is_refused(root, tmp_path):
    run = subprocess.run([sys.executable, str(root / "scripts/steps_curve.py"), "--out", str(tmp_path), "--seed", "3"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and "held-out seed" in run.stderr
