//! The node with real ROS: its own roscore, `rosbag play` of the demo bag, the simulator by
//! `roslaunch`, a Python tf2_ros listener checking every published frame against ground truth,
//! and bad input between good frames.
#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

use std::process::Command;
use std::time::Duration;

use integration_tests::ros_procs::{release_bin, repo_root, Proc, RosCore};

/// The hand detector the tests run (relative to the checkout).
const DETECTOR: &str = "models/detector.ot";

/// The `detector:=` argument of a launch file for [`DETECTOR`].
fn detector_arg() -> String {
    format!("detector:={}", repo_root().join(DETECTOR).display())
}

fn json_line(output: &str) -> serde_json::Value {
    let line = output
        .lines()
        .rev()
        .find(|l| l.trim_start().starts_with('{'))
        .unwrap_or_else(|| panic!("no JSON line in:\n{output}"));
    serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"))
}

fn node_args() -> Vec<&'static str> {
    vec![
        "depth/image_raw:=/camera/depth/image_raw",
        "depth/camera_info:=/camera/depth/camera_info",
        "__name:=hand_orientation",
    ]
}

/// The replay's figures for the demo bag (the same processing, offline).
fn replay_demo() -> serde_json::Value {
    let out = std::env::temp_dir().join(format!("ho_replay_{}.json", std::process::id()));
    let status = Command::new(release_bin("hand_orientation"))
        .args(["replay", "bags/demo.bag", "--quiet", "--json"])
        .arg(&out)
        .current_dir(repo_root())
        .status()
        .unwrap();
    assert!(status.success());
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

/// Plays the demo bag into the running node while `tests/ros/tf_checker.py` (with `extra`
/// arguments) watches; the checker's JSON line.
fn play_demo_bag_checked(core: &RosCore, extra: &[&str]) -> serde_json::Value {
    let mut args = vec!["tests/ros/tf_checker.py", "--seconds", "60", "--idle", "3"];
    args.extend(extra);
    let mut checker = core.spawn("checker", "/usr/bin/python3", &args);
    std::thread::sleep(Duration::from_secs(2));
    let mut play = core.spawn("play", "rosbag", &["play", "-d", "1", "bags/demo.bag"]);
    assert!(
        play.wait(Duration::from_secs(60)).success(),
        "{}",
        play.output()
    );
    checker.wait(Duration::from_secs(60));
    json_line(&checker.output())
}

#[test]
fn a_played_bag_gives_orientation_frames_that_a_tf2_listener_finds_and_checks() {
    let core = RosCore::start("bag");
    let mut node = core.spawn("node", release_bin("hand_orientation_node"), &node_args());
    node.wait_for("depth from", Duration::from_secs(30));
    // the node restarted itself with idle OpenMP workers asleep, unless the caller chose a policy
    let policy = std::env::var("OMP_WAIT_POLICY").unwrap_or_else(|_| "PASSIVE".into());
    assert_eq!(node.env_var("OMP_WAIT_POLICY"), Some(policy));
    let live = play_demo_bag_checked(&core, &[]);
    let offline = replay_demo();
    let truth_hands = live["truth_hands"].as_u64().unwrap();
    let found = live["found"].as_u64().unwrap();
    assert_eq!(
        truth_hands, 240,
        "ground truth of 60 frames × 4 hands: {live}"
    );
    // every hand the replay estimates should be a tf frame live, give or take a late frame
    let expected = offline["matched_hands"].as_u64().unwrap();
    assert!(
        found as f64 >= 0.85 * expected as f64,
        "live found {found} frames, the replay estimates {expected}: {live}\n{}",
        node.output()
    );
    let live_error = live["orientation_mean_deg"].as_f64().unwrap();
    let offline_error = offline["orientation_mean_deg"].as_f64().unwrap();
    // the same processing: live and offline agree (tf timing differs a little); random
    // rotations would be ≈ 90° off
    assert!(
        (live_error - offline_error).abs() < 8.0,
        "live {live_error:.1}° vs replay {offline_error:.1}°"
    );
    // the replay's 15.3° for the shipped default on this bag, with room for late frames
    assert!(live_error < 22.0, "{live}");
    // frames the node's queue dropped are looked up between the answered ones, so the centre
    // moves with the hands (5.2 cm beside the other ROS tests, against about 1 cm in replay):
    // this bounds gross errors (units, frames), not the refinement
    assert!(live["center_mean_m"].as_f64().unwrap() < 0.1, "{live}");
    assert!(node.is_running());
}

#[test]
fn the_dense_head_publishes_every_joint_in_the_message_the_markers_and_tf() {
    let core = RosCore::start("joints");
    let mut args = node_args();
    args.extend(["_extra_heads:=rot6d,dense", "_joint_frames:=true"]);
    let mut node = core.spawn("node", release_bin("hand_orientation_node"), &args);
    node.wait_for("depth from", Duration::from_secs(30));
    let live = play_demo_bag_checked(&core, &["--joints"]);
    let found = live["found"].as_u64().unwrap();
    // the replay estimates 236 hands on this bag; live, a loaded machine loses some frames
    assert!(found >= 120, "{live}\n{}", node.output());
    // every estimate carries the 25 joints, and the skeleton has 24 bones
    assert_eq!(live["joint_counts"], serde_json::json!([25]), "{live}");
    assert_eq!(live["skeleton_points"], serde_json::json!([48]), "{live}");
    // the hands of the node's own messages (tf interpolates between the frames it answered;
    // its queue of one drops the frames a loaded machine is too slow for, 3 of 4 beside the
    // other ROS tests on 2 cores): enough of them for a mean
    let joint_hands = live["joint_hands"].as_u64().unwrap();
    assert!(joint_hands >= 20, "{live}");
    // the replay's joint error on this bag is about 3 cm; a net that voted at random would be
    // off by the hand's size (≈ 10 cm)
    let joint_error = live["joint_error_mean_m"].as_f64().unwrap();
    assert!(joint_error < 0.045, "{live}");
    // the joint frames sit on the message's joints: two looked up per hand, at its stamp
    assert!(
        live["joint_frames_found"].as_u64().unwrap() * 10 >= 2 * joint_hands * 9,
        "{live}"
    );
    assert!(
        live["joint_frame_error_max_m"].as_f64().unwrap() < 1e-6,
        "{live}"
    );
    assert!(node.is_running());
}

#[test]
fn the_simulator_and_the_node_by_roslaunch_answer_rostopic_and_tf2() {
    let core = RosCore::start("sim");
    let mut launch = core.spawn(
        "roslaunch",
        "roslaunch",
        &[
            "hand_orientation",
            "sim_demo.launch",
            "rviz:=false",
            "rate:=10",
        ],
    );
    launch.wait_for("depth from", Duration::from_secs(60));
    let mut echo = core.echo("/hand_orientation/hands");
    let seen = echo.saw("tracker_frame: \"", Duration::from_secs(30));
    let out = echo.output();
    assert!(
        seen && (out.contains("tracker_frame: \"left_hand_1\"")
            || out.contains("tracker_frame: \"right_hand_")),
        "rostopic echo:\n{out}\n{}",
        launch.output()
    );
    let (ok, show) = core.run(
        "rosmsg",
        &["show", "hand_orientation_msgs/HandOrientationArray"],
    );
    assert!(
        ok && show.contains("hand_orientation_msgs/HandOrientation[] hands"),
        "{show}"
    );
    let mut checker = core.spawn(
        "checker",
        "/usr/bin/python3",
        &["tests/ros/tf_checker.py", "--seconds", "8", "--idle", "3"],
    );
    checker.wait(Duration::from_secs(40));
    let live = json_line(&checker.output());
    let found = live["found"].as_u64().unwrap();
    let seen = live["truth_hands"].as_u64().unwrap();
    assert!(seen >= 40, "{live}");
    assert!(
        found as f64 >= 0.6 * seen as f64,
        "{live}\n{}",
        launch.output()
    );
    // 18-20° in three runs (the simulator's people move with the wall clock); random
    // rotations would be ≈ 90° off
    assert!(
        live["orientation_mean_deg"].as_f64().unwrap() < 28.0,
        "{live}"
    );
    assert!(launch.is_running());
}

/// Each camera's launch file with the simulator as that camera, published as its driver
/// publishes (topics, frame names; the Azure Kinect's raw depth distorted, rational_polynomial):
/// the node finds the simulated tracker's hands and puts them near the truth (matched by
/// position, as the detector's hands are in the camera-only test).
#[test]
fn the_node_runs_on_a_simulated_realsense_and_azure_kinect_by_their_launch_files() {
    for (launch, sensor, topic, hands_from) in [
        (
            "realsense.launch",
            "d435",
            "/camera/depth/image_rect_raw",
            "tracker",
        ),
        (
            "azure_kinect.launch",
            "azure_nfov",
            "/depth/image_raw",
            "tracker",
        ),
    ] {
        let core = RosCore::start(&format!("sim_{sensor}"));
        let sensor_arg = format!("sensor:={sensor}");
        let (detector, hands) = (detector_arg(), format!("hands_from:={hands_from}"));
        let args = [
            "hand_orientation",
            launch,
            "sim:=true",
            "rate:=10",
            &sensor_arg,
            &detector,
            &hands,
        ];
        let mut roslaunch = core.spawn("roslaunch", "roslaunch", &args);
        roslaunch.wait_for("depth from", Duration::from_secs(60));
        assert!(
            roslaunch
                .output()
                .contains(&format!("hands from {hands_from}")),
            "{}",
            roslaunch.output()
        );
        // the node says which frames its stereo variant serves: the D400 image sizes (the
        // D435's 848×480, not the Azure Kinect's 640×576)
        assert!(
            roslaunch
                .output()
                .contains("stereo variant of dense for the RealSense D400 image sizes"),
            "{}",
            roslaunch.output()
        );
        let (ok, info) = core.run("rostopic", &["info", topic]);
        assert!(ok && info.contains("sensor_msgs/Image"), "{info}");
        let live = checked_by_position(&core);
        let (found, seen) = (
            live["found"].as_u64().unwrap_or(0),
            live["truth_hands"].as_u64().unwrap_or(0),
        );
        // live, the node drops the frames it cannot keep up with (a queue of one): alone it
        // answers most of them, beside the other tests on 2 cores 40 of 108 were seen; where
        // its hands are is the centre check's below
        assert!(
            seen >= 40 && found as f64 >= 0.3 * seen as f64,
            "{sensor}: {live}\n{}",
            roslaunch.output()
        );
        // live, the simulated tracker lags and drifts, more on a loaded machine: 14 mm for the
        // D435 here, 35 mm for the Azure Kinect during a full test run (whether the distortion
        // is undone is the replay test's, where the truth is exact)
        assert!(
            live["center_mean_m"].as_f64().unwrap_or(1.0) < 0.06,
            "{sensor}: {live}"
        );
        assert!(
            live["orientation_mean_deg"].as_f64().unwrap_or(90.0) < 60.0,
            "{sensor}: {live}"
        );
        assert!(roslaunch.is_running());
    }
}

/// `tests/ros/tf_checker.py --by-position` for 8 s: the node's hands matched to the truth by
/// position, their frames looked up by a tf2 listener.
fn checked_by_position(core: &RosCore) -> serde_json::Value {
    let mut checker = core.spawn(
        "checker",
        "/usr/bin/python3",
        &[
            "tests/ros/tf_checker.py",
            "--seconds",
            "8",
            "--idle",
            "3",
            "--by-position",
        ],
    );
    checker.wait(Duration::from_secs(40));
    json_line(&checker.output())
}

/// A depth camera alone (the simulator publishes no tracker frame): the camera-only launch file
/// finds the hands with the detector and publishes a frame per hand, named by its track.
#[test]
fn the_camera_only_launch_file_publishes_hand_frames_from_the_depth_alone() {
    camera_only_on("kinect", 0.6, 35.0);
}

/// The camera-only launch file with another simulated camera than the Kinect (its driver
/// publishes on other topics): the simulator publishes where the node listens, and the node
/// answers.
#[test]
fn the_camera_only_launch_file_runs_with_every_simulated_camera() {
    // the D435's frames at 2.5 m and beyond are the detector's hardest (docs/detector.md)
    camera_only_on("d435", 0.3, 60.0);
    // the Azure Kinect's raw depth is distorted (rational_polynomial): the simulator distorts
    // each frame at the asked rate and the node undoes it
    camera_only_on("azure_nfov", 0.3, 60.0);
}

fn camera_only_on(sensor: &str, min_found: f64, max_error_deg: f64) {
    let core = RosCore::start(&format!("camera_only_{sensor}"));
    let sensor_arg = format!("sensor:={sensor}");
    let mut roslaunch = core.spawn(
        "roslaunch",
        "roslaunch",
        &[
            "hand_orientation",
            "camera_only.launch",
            "sim:=true",
            "rate:=10",
            &sensor_arg,
            &detector_arg(),
        ],
    );
    roslaunch.wait_for("depth from", Duration::from_secs(60));
    let (ok, tf) = core.run("rostopic", &["echo", "-n", "5", "/tf"]);
    assert!(ok, "{tf}");
    assert!(
        !tf.contains("child_frame_id: \"left_hand_1\"")
            && !tf.contains("child_frame_id: \"right_hand_1\""),
        "the simulator published tracker frames:\n{tf}"
    );
    let live = checked_by_position(&core);
    let (found, seen) = (
        live["found"].as_u64().unwrap_or(0),
        live["truth_hands"].as_u64().unwrap_or(0),
    );
    assert!(
        seen >= 40 && found as f64 >= min_found * seen as f64,
        "{sensor}: {live}\n{}",
        roslaunch.output()
    );
    assert!(
        live["same_side_share"].as_f64().unwrap_or(0.0) >= 0.9,
        "{sensor}: {live}"
    );
    assert!(
        live["orientation_mean_deg"].as_f64().unwrap_or(90.0) < max_error_deg,
        "{sensor}: {live}"
    );
    assert!(
        !roslaunch.output().contains("no depth image"),
        "{}",
        roslaunch.output()
    );
    assert!(roslaunch.is_running());
}

/// A node that gets no depth image says so every few seconds, naming the topic it listens on
/// (remapped), so a launch line with the wrong topic does not idle in silence.
#[test]
fn a_node_without_frames_warns_naming_its_topic() {
    let core = RosCore::start("silence");
    let mut node = core.spawn(
        "node",
        release_bin("hand_orientation_node"),
        &[
            "depth/image_raw:=/nowhere/depth/image_raw",
            "__name:=hand_orientation",
        ],
    );
    assert!(
        node.saw(
            "no depth image yet on /nowhere/depth/image_raw",
            Duration::from_secs(40)
        ),
        "{}",
        node.output()
    );
}

/// A tracker that names every hand by the other side (`~tracker_swaps_sides` of the simulator):
/// with `swap_sides:=auto` the node's detector finds it out, says so once, and the published
/// sides are the person's.
#[test]
fn a_tracker_that_mirrors_the_sides_is_found_out_and_corrected() {
    let core = RosCore::start("swapped");
    let mut roslaunch = core.spawn(
        "roslaunch",
        "roslaunch",
        &[
            "hand_orientation",
            "sim_demo.launch",
            "rviz:=false",
            "rate:=10",
            "tracker_swaps_sides:=true",
            "swap_sides:=auto",
            &detector_arg(),
        ],
    );
    roslaunch.wait_for("depth from", Duration::from_secs(60));
    roslaunch.wait_for("side check", Duration::from_secs(60));
    let out = roslaunch.output();
    assert!(out.contains("exchanged from now on"), "{out}");
    assert_eq!(out.matches("side check").count(), 1, "{out}");
    let live = checked_by_position(&core);
    assert!(
        live["found"].as_u64().unwrap_or(0) >= 20,
        "{live}\n{}",
        roslaunch.output()
    );
    assert!(
        live["same_side_share"].as_f64().unwrap_or(0.0) >= 0.95,
        "{live}"
    );
}

/// The tf attacks of a publisher that floods stamps, frame names and links: the node's memory
/// stays within 100 MB of where it was, good frames are answered throughout and after, and
/// the camera → tracker chain survives.
#[test]
fn tf_floods_of_stamps_names_and_links_leave_the_nodes_memory_and_answers_alone() {
    let core = RosCore::start("tf_flood");
    let mut args = vec!["hand_orientation", "hand_orientation_node"];
    args.extend(node_args());
    let mut node = core.spawn("node", "rosrun", &args);
    node.wait_for("depth from", Duration::from_secs(30));
    let pid = node.pid().to_string();
    let mut attacker = core.spawn(
        "attacker",
        "/usr/bin/python3",
        &["tests/ros/tf_flood.py", "bags/demo.bag", &pid],
    );
    assert!(
        attacker.wait(Duration::from_secs(240)).success(),
        "{}",
        attacker.output()
    );
    let r = json_line(&attacker.output());
    let (start, max, end) = (
        r["rss_start_mb"].as_f64().unwrap(),
        r["rss_max_mb"].as_f64().unwrap(),
        r["rss_end_mb"].as_f64().unwrap(),
    );
    eprintln!("tf floods: {r}");
    assert!(
        max - start < 100.0 && end - start < 100.0,
        "{r}\n{}",
        node.output()
    );
    for phase in ["before", "during", "after"] {
        assert!(r["answered"][phase].as_u64().unwrap() >= 3, "{phase}: {r}");
    }
    assert!(node.is_running());
}

/// The node started the way a ROS user starts it (`rosrun`), then `script` (a Python feeder
/// in tests/ros/) run against it with the demo bag: the node, for its log, and the feeder's
/// JSON line.
fn node_fed_by(core: &RosCore, script: &str, timeout: Duration) -> (Proc, serde_json::Value) {
    let mut args = vec!["hand_orientation", "hand_orientation_node"];
    args.extend(node_args());
    let mut node = core.spawn("node", "rosrun", &args);
    node.wait_for("depth from", Duration::from_secs(30));
    let mut feeder = core.spawn("feeder", "/usr/bin/python3", &[script, "bags/demo.bag"]);
    assert!(feeder.wait(timeout).success(), "{}", feeder.output());
    (node, json_line(&feeder.output()))
}

#[test]
fn bad_input_is_logged_and_dropped_and_good_frames_are_still_answered() {
    let core = RosCore::start("bad");
    let (mut node, result) = node_fed_by(&core, "tests/ros/bad_input.py", Duration::from_secs(60));
    let log = node.output();
    assert_eq!(result["first_good"], 1, "{result}\n{log}");
    assert!(
        result["with_hands_after"].as_u64().unwrap()
            >= result["with_hands_before_recovery"].as_u64().unwrap() + 2,
        "{result}\n{log}"
    );
    for expected in [
        "unsupported depth encoding \"rgb8\"",
        "camera_info says 640×480",
        "no valid pixel",
        "behind the camera",
        "outside the 640×480 image",
        "is stale",
        "\"unknown_optical_frame\" is unknown to tf",
        "field of view under a degree",
        "dropped a malformed camera_info message",
        "dropped a malformed depth image message",
        "dropped a malformed tf message",
    ] {
        assert!(
            log.contains(expected),
            "the node's log lacks {expected:?}:\n{log}"
        );
    }
    assert!(node.is_running(), "{log}");
}

#[test]
fn peers_that_announce_too_much_nest_too_deep_or_never_answer_are_cut_off() {
    let core = RosCore::start("oversized");
    let (mut node, result) = node_fed_by(&core, "tests/ros/oversized.py", Duration::from_secs(90));
    let log = node.output();
    // a node that trusted the announced 2 GiB would keep both connections open, reading
    for key in ["header_open_s", "message_open_s"] {
        let open = result[key].as_f64();
        assert!(
            open.is_some_and(|s| s < 1.0),
            "{key}: the node kept the connection open\n{result}\n{log}"
        );
    }
    // a call announcing 2 GiB is answered with an error once past the limit (upstream waited
    // for the 2 GiB); one nested a thousand deep is answered with an error (upstream's parser
    // overflowed its stack and aborted the node)
    for key in ["xmlrpc_long", "xmlrpc_deep"] {
        assert_eq!(
            result[key], "HTTP/1.1 400 Bad Request",
            "{key}\n{result}\n{log}"
        );
    }
    assert_eq!(result["xmlrpc_alive"], true, "{result}\n{log}");
    // the good frames come after a publisher that never answers the node's requestTopic: a node
    // that waits for it for ever (upstream) answers none
    assert!(
        result["good_frames_with_hands"].as_u64().unwrap_or(0) >= 2,
        "{result}\n{log}"
    );
    assert!(node.is_running(), "{log}");
}

#[test]
fn rosrust_and_genpy_agree_on_our_message_md5sums() {
    use rosrust::Message;
    let root = repo_root();
    for (name, ours) in [
        (
            "HandOrientationArray",
            ros_bridge::msg::hand_orientation_msgs::HandOrientationArray::md5sum(),
        ),
        (
            "HandOrientation",
            ros_bridge::msg::hand_orientation_msgs::HandOrientation::md5sum(),
        ),
        (
            "HeadResult",
            ros_bridge::msg::hand_orientation_msgs::HeadResult::md5sum(),
        ),
    ] {
        let out = Command::new("/usr/bin/python3")
            .args([
                "-c",
                &format!("from hand_orientation_msgs.msg import {name}; print({name}._md5sum)"),
            ])
            .env("PYTHONPATH", root.join("build/python"))
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert_eq!(
            String::from_utf8_lossy(&out.stdout).trim(),
            ours,
            "{name}: genpy and rosrust differ"
        );
    }
}

#[test]
fn the_message_package_builds_in_a_catkin_workspace_with_debians_catkin() {
    let ws = std::env::temp_dir().join(format!("ho_catkin_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&ws);
    std::fs::create_dir_all(ws.join("src")).unwrap();
    let copied = Command::new("cp")
        .arg("-r")
        .arg(repo_root().join("msg/hand_orientation_msgs"))
        .arg(ws.join("src"))
        .status()
        .unwrap();
    assert!(copied.success());
    // Debian's catkin runs with Debian's Python (the first python3 on PATH may lack catkin_pkg)
    let out = Command::new("catkin_make")
        .arg("-C")
        .arg(&ws)
        .arg("-DPYTHON_EXECUTABLE=/usr/bin/python3")
        .current_dir(&ws)
        .env("PWD", &ws)
        .env(
            "PATH",
            format!("/usr/bin:{}", std::env::var("PATH").unwrap_or_default()),
        )
        .output()
        .unwrap();
    let log = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "{log}");
    let header = ws.join("devel/include/hand_orientation_msgs/HandOrientationArray.h");
    let text = std::fs::read_to_string(&header)
        .unwrap_or_else(|e| panic!("{}: {e}\n{log}", header.display()));
    assert!(
        text.contains("struct HandOrientationArray_"),
        "{}",
        header.display()
    );
    std::fs::remove_dir_all(&ws).unwrap();
}

/// Resource parameters beyond their bounds stop the node with a message naming them, at once;
/// so does a camera kind it does not know.
#[test]
fn the_node_refuses_resource_parameters_beyond_their_bounds() {
    let core = RosCore::start("bounds");
    for (name, param, message) in [
        (
            "threads",
            "_threads:=1000000",
            "~threads: threads must be 1 to",
        ),
        (
            "queue",
            "_queue_size:=1000",
            "~queue_size of camera \"\": 1 to 8 frames, not 1000",
        ),
        (
            "camera_kind",
            "_camera_kind:=realsense",
            "~camera_kind: unknown camera kind \"realsense\" (auto, stereo, tof, other)",
        ),
    ] {
        node_refuses(&core, name, &[param], message);
    }
}

/// Starts the node as `name` with `params` and checks that it exits with an error whose text
/// contains `message`.
fn node_refuses(core: &RosCore, name: &str, params: &[&str], message: &str) {
    let mut args = vec!["__name:=".to_string() + name];
    args.extend(params.iter().map(|p| p.to_string()));
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let mut bad = core.spawn(name, release_bin("hand_orientation_node"), &args);
    assert!(
        !bad.wait(Duration::from_secs(60)).success(),
        "{}",
        bad.output()
    );
    assert!(bad.output().contains(message), "{}", bad.output());
}

#[test]
fn the_node_takes_in_plane_views_and_refuses_a_count_it_cannot_run() {
    let core = RosCore::start("views");
    node_refuses(
        &core,
        "hand_orientation",
        &["_views:=0"],
        "~views: views must be 1 to 16, not 0",
    );
    // another name: `_views:=0` above stays on the parameter server
    node_refuses(
        &core,
        "second_view",
        &["_second_view_above_deg:=200.0"],
        "~second_view_above_deg: the second view's disagreement must be 0 to 180 degrees, not 200",
    );
    // four views: frames of the demo bag are answered on /hands; an integer in YAML is a number
    // of degrees like any other, and the log says the second view does not run beside views
    let mut args = node_args();
    args.extend(["_views:=4", "_second_view_above_deg:=45"]);
    let mut node = core.spawn("node", release_bin("hand_orientation_node"), &args);
    node.wait_for("depth from", Duration::from_secs(30));
    assert!(
        node.output()
            .contains("4 view(s), second view never (several views), refine true"),
        "{}",
        node.output()
    );
    let mut echo = core.echo("/hand_orientation/hands");
    std::thread::sleep(Duration::from_secs(2));
    let mut play = core.spawn("play", "rosbag", &["play", "bags/demo.bag"]);
    assert!(
        echo.saw("tracker_frame: \"left_hand_1\"", Duration::from_secs(40)),
        "{}\n{}",
        echo.output(),
        node.output()
    );
    play.wait(Duration::from_secs(60));
    assert!(node.is_running());
}

#[test]
fn one_process_serves_two_cameras_with_one_model() {
    let core = RosCore::start("two");
    let mut node = core.spawn(
        "node",
        release_bin("hand_orientation_node"),
        &[
            "__name:=hand_orientation",
            "_cameras:=[cam_a, cam_b]",
            "_cam_b/frame_suffix:=_seen_by_b",
            "_cam_b/queue_size:=3",
            "_cam_b/joint_frames:=true",
            "_extra_heads:=rot6d,dense",
        ],
    );
    node.wait_for("cam_b: depth from", Duration::from_secs(30));
    // the per-camera settings reach their camera only
    let log = node.output();
    assert!(log.contains("cam_a/depth/image_raw (queue 1)"), "{log}");
    assert!(log.contains("cam_b/depth/image_raw (queue 3)"), "{log}");
    let mut tf = core.echo("/tf");
    let mut a = core.echo("/hand_orientation/cam_a/hands");
    let mut b = core.echo("/hand_orientation/cam_b/hands");
    std::thread::sleep(Duration::from_secs(2));
    let mut plays = Vec::new();
    for ns in ["cam_a", "cam_b"] {
        let image = format!("/camera/depth/image_raw:=/{ns}/depth/image_raw");
        let info = format!("/camera/depth/camera_info:=/{ns}/depth/camera_info");
        plays.push(core.spawn(
            &format!("play_{ns}"),
            "rosbag",
            &["play", "bags/demo.bag", &image, &info],
        ));
    }
    for (name, echo) in [("cam_a", &mut a), ("cam_b", &mut b)] {
        // cam_b has a frame suffix of its own (`~cam_b/frame_suffix`), cam_a the shared default
        let frame = if name == "cam_b" {
            "frame: \"left_hand_1_seen_by_b\""
        } else {
            "frame: \"left_hand_1_orientation\""
        };
        let seen = echo.saw(frame, Duration::from_secs(40));
        assert!(seen, "{name}: {}\n{}", echo.output(), node.output());
        assert!(echo.output().contains("tracker_frame: \"left_hand_1\""));
    }
    // cam_b publishes joint frames (`~cam_b/joint_frames`), cam_a does not
    assert!(
        tf.saw(
            "left_hand_1_seen_by_b_index_finger_tip",
            Duration::from_secs(20)
        ),
        "{}",
        tf.output()
    );
    let tf = tf.output();
    assert!(
        !tf.contains("left_hand_1_orientation_index_finger_tip"),
        "{tf}"
    );
    assert!(
        node.output().matches("models ").count() == 2,
        "both cameras are set up:\n{}",
        node.output()
    );
}

#[test]
fn the_bag_demo_launch_file_plays_the_demo_bag_into_the_node() {
    let core = RosCore::start("bagdemo");
    let mut launch = core.spawn(
        "roslaunch",
        "roslaunch",
        &["hand_orientation", "bag_demo.launch", "rviz:=false"],
    );
    launch.wait_for("depth from", Duration::from_secs(60));
    // the first frames of the bag come before the tracker's first answer
    let mut echo = core.echo("/hand_orientation/hands");
    assert!(
        echo.saw("tracker_frame: \"", Duration::from_secs(40)),
        "rostopic echo:\n{}\n{}",
        echo.output(),
        launch.output()
    );
    assert!(launch.is_running());
}

#[test]
fn idle_connections_beyond_the_limit_leave_the_nodes_threads_memory_and_rate_alone() {
    let core = RosCore::start("connection_flood");
    let mut args = vec!["hand_orientation", "hand_orientation_node"];
    args.extend(node_args());
    let mut node = core.spawn("node", "rosrun", &args);
    node.wait_for("depth from", Duration::from_secs(30));
    let pid = node.pid().to_string();
    let mut flood = core.spawn(
        "flood",
        "/usr/bin/python3",
        &["tests/ros/connection_flood.py", "bags/demo.bag", &pid],
    );
    assert!(
        flood.wait(Duration::from_secs(120)).success(),
        "{}",
        flood.output()
    );
    let r = json_line(&flood.output());
    eprintln!("connection flood: {r}");
    let log = node.output();
    let f = |k: &str| r[k].as_f64().unwrap_or(f64::NAN);
    // upstream served every connection on a thread of its own: 2 000 more threads, +237 MB
    assert!(f("connections_opened") >= 2000.0, "{r}");
    // ~max_connections (16) threads serve XML-RPC; the TCPROS handshakes take at most
    // rosrust::MAX_HANDSHAKES more, each for at most the idle timeout
    assert!(
        f("threads_max_xmlrpc") - f("threads_before") <= 20.0,
        "{r}\n{log}"
    );
    let handshakes = rosrust::MAX_HANDSHAKES as f64;
    assert!(
        f("threads_max") - f("threads_before") <= 20.0 + handshakes,
        "{r}\n{log}"
    );
    assert!(f("new_subscriber_messages") >= 5.0, "{r}\n{log}");
    assert!(f("rss_max_mb") - f("rss_before_mb") <= 30.0, "{r}\n{log}");
    assert!(
        f("answered_per_s_held") >= 0.9 * f("answered_per_s_before"),
        "{r}\n{log}"
    );
    assert_eq!(r["xmlrpc_alive_after"], true, "{r}\n{log}");
    assert!(log.contains("beyond ~max_connections"), "{log}");
    assert!(node.is_running(), "{log}");
}

/// Sends SIGINT to `proc`, as Ctrl-C and roslaunch stop a node.
fn interrupt(proc: &Proc) {
    let pid = proc.pid().to_string();
    assert!(Command::new("kill")
        .args(["-INT", &pid])
        .status()
        .unwrap()
        .success());
}

/// Start–stream–SIGINT cycles per mode in the test (the longer measurement is in
/// docs/reliability.md).
const STOP_CYCLES: usize = 5;

#[test]
fn a_node_stopped_while_it_streams_exits_with_status_0_every_time() {
    let core = RosCore::start("stop_cycles");
    let modes: [(&str, &[&str]); 2] = [
        ("detector", &["_rate:=30", "_people:=3", "_tracker:=false"]),
        ("tracker", &["_rate:=30", "_people:=2"]),
    ];
    for (mode, sim_params) in modes {
        let mut sim_args = vec!["hand_orientation", "hand_orientation_sim"];
        sim_args.extend_from_slice(sim_params);
        let _sim = core.spawn(&format!("sim_{mode}"), "rosrun", &sim_args);
        let hands_from = format!("_hands_from:={mode}");
        for cycle in 0..STOP_CYCLES {
            let mut args = vec!["hand_orientation", "hand_orientation_node", &hands_from];
            args.extend(node_args());
            let mut node = core.spawn(&format!("node_{mode}_{cycle}"), "rosrun", &args);
            node.wait_for("depth from", Duration::from_secs(30));
            // stopped in the middle of the stream, frames in the networks
            std::thread::sleep(Duration::from_secs(2));
            interrupt(&node);
            let status = node.wait(Duration::from_secs(20));
            assert!(
                status.success(),
                "{mode} cycle {cycle}: {status}\n{}",
                node.output()
            );
        }
    }
}

#[test]
fn a_node_stopped_before_it_finds_a_master_exits_with_status_0_even_if_its_shell_ignored_sigint() {
    // a shell's background job starts with SIGINT ignored; the node's own handler must still
    // see the stop while it waits for a master that is not there
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .unwrap_or(9);
    let dir = std::env::temp_dir().join(format!("ho_no_master_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let node = release_bin("hand_orientation_node");
    let mut cmd = Command::new("sh");
    cmd.args([
        "-c",
        "trap '' INT; exec \"$0\"",
        &node.display().to_string(),
    ]);
    let env = [(
        "ROS_MASTER_URI".to_string(),
        format!("http://127.0.0.1:{port}/"),
    )];
    let mut proc = Proc::spawn("node", cmd, &env, &dir);
    proc.wait_for("no ROS master yet", Duration::from_secs(60));
    interrupt(&proc);
    let status = proc.wait(Duration::from_secs(10));
    assert!(status.success(), "{status}\n{}", proc.output());
    std::fs::remove_dir_all(&dir).ok();
}
