"""scripts/check_layers.py on a small tree of its own: it passes the repository, and fails on an
import circle, a ROS name in the core, a 601-line file and a long function it does not hold."""

import shutil
import subprocess
import sys


def _tree(root, tmp_path):
    (tmp_path / "scripts").mkdir()
    shutil.copy(root / "scripts/check_layers.py", tmp_path / "scripts")
    for crate in ("estimator_core", "ros_bridge", "py_ext"):
        (tmp_path / crate / "src").mkdir(parents=True)
        (tmp_path / crate / "src/lib.rs").write_text("pub mod a;\npub mod b;\n")
        (tmp_path / crate / "src/a.rs").write_text("use crate::b::B;\npub struct A;\n")
        (tmp_path / crate / "src/b.rs").write_text("pub struct B;\n")
    return tmp_path


def _check(tree):
    return subprocess.run([sys.executable, str(tree / "scripts/check_layers.py")], capture_output=True, text=True)


def test_the_repository_passes(root):
    run = subprocess.run([sys.executable, str(root / "scripts/check_layers.py")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout


def test_a_circle_a_ros_name_a_long_file_and_an_unheld_long_function_fail(root, tmp_path):
    tree = _tree(root, tmp_path)
    assert _check(tree).returncode == 0
    core = tree / "estimator_core/src"
    (core / "b.rs").write_text("use crate::a::A;\npub struct B;\n")
    (core / "c.rs").write_text('pub const E: &str = "16UC1";\n' + "pub const X: u8 = 0;\n" * 600)
    (tree / "ros_bridge/src/b.rs").write_text("#[allow(clippy::too_many_lines)]\nfn f() {\n    let x = 1;\n}\n")
    run = _check(tree)
    assert run.returncode == 1
    out = run.stdout
    assert "import circle: estimator_core::a -> estimator_core::b; estimator_core::b -> estimator_core::a" in out
    assert "ROS name '16UC1' in estimator_core/src/c.rs" in out
    assert "estimator_core/src/c.rs: 601 lines outside its tests (at most 600)" in out
    assert "ros_bridge/src/b.rs: f takes #[allow(clippy::too_many_lines)]" in out
    # 600 lines and no circle pass again
    (core / "b.rs").write_text("pub struct B;\n")
    (core / "c.rs").write_text("pub const X: u8 = 0;\n" * 600)
    (tree / "ros_bridge/src/b.rs").write_text("pub struct B;\n")
    assert _check(tree).returncode == 0, _check(tree).stdout
