"""The node's shipped configuration agrees with itself: every argument of node.launch that sets
a private parameter defaults to node.yaml's value, and node.yaml's head is the estimator's
default head (a launch file that overrides the yaml with a stale default changes what users run).
"""

import pathlib
import xml.etree.ElementTree as ET

import hand_orientation as ho
import yaml

ROOT = pathlib.Path(__file__).resolve().parents[2]
PKG = ROOT / "ros" / "hand_orientation"


def _yaml_defaults():
    return yaml.safe_load((PKG / "config" / "node.yaml").read_text())


def _launch_args(name):
    root = ET.parse(PKG / "launch" / name).getroot()
    args = {a.get("name"): a.get("default") for a in root.iter("arg")}
    params = {}
    for node in root.iter("node"):
        for p in node.iter("param"):
            value = p.get("value", "")
            if value.startswith("$(arg ") and value.endswith(")"):
                params[p.get("name")] = args[value[len("$(arg ") : -1]]
    return params


def _same(launch_value, yaml_value):
    # roslaunch types a param's string value like this (an empty value stays the empty string)
    parsed = yaml.safe_load(launch_value) if launch_value != "" else ""
    return parsed == yaml_value


def test_node_launch_defaults_are_node_yaml():
    defaults = _yaml_defaults()
    params = _launch_args("node.launch")
    assert params, "node.launch sets no parameter from an argument"
    for name, value in params.items():
        assert name in defaults, f"node.launch sets {name}, which node.yaml does not list"
        assert _same(value, defaults[name]), (
            f"node.launch's {name} defaults to {value!r}, node.yaml's to {defaults[name]!r}"
        )


def test_node_yaml_head_is_the_estimator_default():
    assert _yaml_defaults()["head"] == ho.DEFAULT_HEAD


def test_node_yaml_second_view_is_the_estimator_default():
    value = _yaml_defaults()["second_view_above_deg"]
    expected = ho.DEFAULT_SECOND_VIEW_ABOVE
    assert (value < 0 and expected is None) or value == expected


def test_each_camera_launch_file_names_its_cameras_kind():
    """A camera's own launch file says which family its frames are (they go through that
    family's variant at any image size, a depth registered to a colour camera too); every
    kind named is one the estimator takes."""
    expected = {"realsense.launch": "stereo", "azure_kinect.launch": "tof", "kinect2.launch": "tof",
                "node.launch": "auto"}
    for name, kind in expected.items():
        root = ET.parse(PKG / "launch" / name).getroot()
        args = {a.get("name"): a.get("default") for a in root.findall("arg")}
        assert args.get("camera_kind") == kind, (name, args.get("camera_kind"))
        # the camera's own launch file passes it on to the node
        if name != "node.launch":
            passed = [a.get("value") for inc in root.iter("include") for a in inc.iter("arg")
                      if a.get("name") == "camera_kind"]
            assert "$(arg camera_kind)" in passed, name
        assert ho.Estimator(camera_kind=kind, detector=False).camera_kind == kind
