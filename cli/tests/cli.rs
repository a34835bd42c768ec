//! The `hand_orientation` command as a user runs it.

use std::process::Command;

fn cli() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hand_orientation"))
}

#[test]
fn synth_writes_depth_pngs_labels_and_a_preview() {
    let out = std::env::temp_dir().join(format!("synth_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = cli().args(["synth", "--frames", "3", "--seed", "4", "--out"]).arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let stdout = String::from_utf8_lossy(&run.stdout);
    let last = stdout.lines().last().unwrap();
    let fps: f64 = last.strip_prefix("frames_per_s=").unwrap().parse().unwrap();
    assert!(fps > 0.0);

    let labels = std::fs::read_to_string(out.join("labels.jsonl")).unwrap();
    let lines: Vec<&str> = labels.lines().collect();
    assert_eq!(lines.len(), 3);
    for line in lines {
        for key in ["\"intrinsics\"", "\"tracker_guess\"", "\"keypoints_2d\"", "\"keypoints_3d\"", "\"center\"", "\"quaternion\"", "\"side\"", "\"distance_m\""] {
            assert!(line.contains(key), "{key} missing in {line}");
        }
    }
    let png = std::fs::read(out.join("depth/000000.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    // 16-bit greyscale: IHDR bit depth 16, colour type 0
    assert_eq!((png[24], png[25]), (16, 0));
    assert!(out.join("preview.png").exists());
    std::fs::remove_dir_all(&out).unwrap();
}

#[test]
fn synth_with_a_bad_output_folder_fails_with_a_clear_message() {
    let run = cli().args(["synth", "--frames", "1", "--out", "/proc/definitely/not/writable"]).output().unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("/proc/definitely/not/writable"), "{stderr}");
}
