//! The `hand_orientation` command as a user runs it.
#![allow(clippy::unwrap_used)] // test helpers outside #[test] functions

use std::process::Command;

fn cli() -> Command {
    Command::new(env!("CARGO_BIN_EXE_hand_orientation"))
}

/// Runs `command`, which must succeed (else its stderr is the failure).
fn succeeds(command: &mut Command) -> std::process::Output {
    let run = command.output().unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    run
}

#[test]
fn every_command_runs_with_idle_openmp_workers_asleep_unless_the_caller_chose() {
    let policy = |value: Option<&str>| {
        let mut cmd = cli();
        cmd.arg("doctor").env_remove("OMP_WAIT_POLICY");
        if let Some(v) = value {
            cmd.env("OMP_WAIT_POLICY", v);
        }
        let out = String::from_utf8(cmd.output().unwrap().stdout).unwrap();
        let line = out
            .lines()
            .find(|l| l.contains("libtorch + BLAS"))
            .unwrap()
            .to_string();
        line.split("OpenMP wait policy: ")
            .nth(1)
            .unwrap()
            .trim_end_matches(')')
            .to_string()
    };
    assert_eq!(policy(None), "PASSIVE");
    assert_eq!(policy(Some("ACTIVE")), "ACTIVE");
    assert_eq!(policy(Some("")), "libgomp's default");
}

#[test]
fn synth_writes_depth_pngs_labels_and_a_preview() {
    let out = std::env::temp_dir().join(format!("synth_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = succeeds(
        cli()
            .args(["synth", "--frames", "3", "--seed", "4", "--out"])
            .arg(&out),
    );
    let stdout = String::from_utf8_lossy(&run.stdout);
    let last = stdout.lines().last().unwrap();
    let fps: f64 = last.strip_prefix("frames_per_s=").unwrap().parse().unwrap();
    assert!(fps > 0.0);

    let labels = std::fs::read_to_string(out.join("labels.jsonl")).unwrap();
    let lines: Vec<&str> = labels.lines().collect();
    assert_eq!(lines.len(), 3);
    for line in lines {
        for key in [
            "\"intrinsics\"",
            "\"tracker_guess\"",
            "\"keypoints_2d\"",
            "\"keypoints_3d\"",
            "\"center\"",
            "\"quaternion\"",
            "\"side\"",
            "\"distance_m\"",
        ] {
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
    let run = cli()
        .args([
            "synth",
            "--frames",
            "1",
            "--out",
            "/proc/definitely/not/writable",
        ])
        .output()
        .unwrap();
    assert!(!run.status.success());
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(stderr.contains("/proc/definitely/not/writable"), "{stderr}");
}

fn losses(csv: &std::path::Path) -> Vec<f64> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect()
}

#[test]
fn a_short_training_lowers_the_loss_and_resumes_where_it_stopped() {
    let dir = std::env::temp_dir().join(format!("train_cli_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("localization.ot");
    let train = |steps: &str, extra: &[&str]| {
        let run = cli()
            .args([
                "train",
                "--stage",
                "localization",
                "--batch",
                "32",
                "--lr",
                "3e-3",
                "--seed",
                "900",
                "--steps",
                steps,
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    };
    train("30", &["--checkpoint-every", "10"]);
    let l = losses(&dir.join("localization.loss.csv"));
    assert_eq!(l.len(), 30);
    let first: f64 = l[..5].iter().sum::<f64>() / 5.0;
    let last: f64 = l[25..].iter().sum::<f64>() / 5.0;
    assert!(
        last < 0.7 * first,
        "loss did not fall: {first:.4} → {last:.4}"
    );
    // a longer schedule resumes from step 30, also from a checkpoint written before
    // --shift-sigma-px existed (the shipped models' checkpoints): it trained with the default,
    // and --loss; it continues with the loss asked for, here the distance instead of its square
    let progress = dir.join("localization.train.json");
    let text = std::fs::read_to_string(&progress).unwrap();
    let old: String = text
        .lines()
        .filter(|l| !l.contains("shift_sigma_px") && !l.contains("\"loss\":"))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(
        text.contains("shift_sigma_px") && text.contains("\"loss\": \"squared\""),
        "the checkpoint records the shift σ and the loss: {text}"
    );
    std::fs::write(&progress, old).unwrap();
    // steps a run logged after its last checkpoint before it was stopped: the resumed run redoes them
    let csv = dir.join("localization.loss.csv");
    std::fs::write(
        &csv,
        std::fs::read_to_string(&csv).unwrap() + "31,0.5,1.0e-3,9.0\n32,0.5,1.0e-3,9.1\n",
    )
    .unwrap();
    train("40", &["--resume", "--loss", "distance"]);
    let l = losses(&dir.join("localization.loss.csv"));
    assert_eq!(l.len(), 40);
    // the centre errors are well under one crop unit, so their distances exceed their squares
    assert!(
        l[30..].iter().sum::<f64>() / 10.0 > 2.0 * l[25..30].iter().sum::<f64>() / 5.0,
        "{l:?}"
    );
    let meta = std::fs::read_to_string(dir.join("localization.json")).unwrap();
    assert!(
        meta.contains("\"steps\": 40") && meta.contains("\"loss\": \"distance\""),
        "{meta}"
    );
    assert!(
        !meta.contains("shift_sigma_px"),
        "the pose stage's centre shift is no localization setting: {meta}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn training_refuses_a_meaningless_shift_sigma_or_loss() {
    let out = std::env::temp_dir()
        .join(format!("train_sigma_{}", std::process::id()))
        .join("pose.ot");
    for (flags, message) in [
        (&["--shift-sigma-px=-1"][..], "--shift-sigma-px -1"),
        (
            &["--loss", "l1"][..],
            "unknown loss 'l1' (squared or distance)",
        ),
        (&["--rotation-weight=-1"][..], "--rotation-weight -1"),
        // the rotation loss is the dense network's
        (
            &["--rotation-weight", "0.1"][..],
            "--rotation-weight is the dense network's",
        ),
        (
            &["--palm-fit-weights", "8,1,1,1,1,1,1,1,1"][..],
            "--palm-fit-weights weight the dense network's",
        ),
    ] {
        let run = cli()
            .args(["train", "--stage", "rot6d", "--steps", "2"])
            .args(flags)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(!run.status.success(), "{flags:?}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains(message), "{flags:?}: {err}");
    }
    assert!(!out.exists());
}

#[test]
fn training_takes_a_network_shape_records_it_and_keeps_it_on_resume() {
    let dir = std::env::temp_dir().join(format!("train_shape_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("pose_rot6d.ot");
    let train = |extra: &[&str]| {
        cli()
            .args([
                "train", "--stage", "rot6d", "--batch", "8", "--seed", "901", "--out",
            ])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let run = train(&[
        "--steps",
        "2",
        "--conv-channels",
        "8,8,16,16,32",
        "--fc-width",
        "24",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("pose_rot6d.json")).unwrap())
            .unwrap();
    assert_eq!(meta["conv_channels"], serde_json::json!([8, 8, 16, 16, 32]));
    assert_eq!(
        meta["conv_kernels"],
        serde_json::json!([5, 3, 3, 3, 3]),
        "a new depth gets 5 then 3s"
    );
    assert_eq!(meta["fc_width"], 24);
    // resuming with another shape is refused, naming the file; without the flags it continues
    let run = train(&["--steps", "4", "--resume", "--conv-channels", "8,8,8"]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(
        err.contains("pose_rot6d.ot") && err.contains("[8, 8, 16, 16, 32]"),
        "{err}"
    );
    let run = train(&["--steps", "4", "--resume"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert_eq!(losses(&dir.join("pose_rot6d.loss.csv")).len(), 4);
    // shapes that cannot be built
    for bad in [
        &["--conv-channels", "8,8,8,8,8,8,8"][..],
        &["--conv-channels", "8,0,8"],
        &["--conv-channels", "8,8", "--conv-kernels", "5,4"],
        &["--fc-width", "0"],
    ] {
        let other = dir.join("bad.ot");
        let run = cli()
            .args(["train", "--stage", "rot6d", "--steps", "2", "--out"])
            .arg(&other)
            .args(bad)
            .output()
            .unwrap();
        assert!(!run.status.success(), "{bad:?}");
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(err.contains(bad[bad.len() - 2]), "{bad:?}: {err}");
        assert!(!other.exists());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resumed_run_may_align_its_boxes_and_restart_its_schedule() {
    let dir = std::env::temp_dir().join(format!("train_align_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("pose_rot6d.ot");
    let train = |extra: &[&str]| {
        let run = cli()
            .args([
                "train", "--stage", "rot6d", "--batch", "8", "--seed", "902", "--lr", "1e-3",
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{extra:?}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
    };
    let align = || -> serde_json::Value {
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("pose_rot6d.json")).unwrap())
                .unwrap();
        meta["preprocess"]["pose_align"].clone()
    };
    train(&["--steps", "4"]);
    assert_eq!(align(), "none");
    train(&[
        "--steps",
        "8",
        "--resume",
        "--align",
        "principal-axis",
        "--restart-schedule",
    ]);
    assert_eq!(align(), "principal_axis");
    // the learning rate of the steps after the resumption: warm-up from 0 again, times a
    // cosine that starts again at 1 and ends at 0.05 over steps 4..8
    let lrs: Vec<f64> = std::fs::read_to_string(dir.join("pose_rot6d.loss.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert_eq!(lrs.len(), 8);
    for (k, lr) in lrs[4..].iter().enumerate() {
        let t = k as f64 / 4.0;
        let expected = 1e-3
            * (k as f64 / 100.0)
            * (0.05 + 0.95 * 0.5 * (1.0 + (std::f64::consts::PI * t).cos()));
        assert!(
            (lr - expected).abs() <= 1e-3 * expected + 1e-12,
            "step {}: {lr} vs {expected}",
            k + 4
        );
    }
    // the localization stage has no pose box to turn
    let run = cli()
        .args([
            "train",
            "--stage",
            "localization",
            "--steps",
            "2",
            "--align",
            "principal-axis",
            "--out",
        ])
        .arg(dir.join("localization.ot"))
        .output()
        .unwrap();
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--align"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_dense_network_is_widened_and_trained_on_from_its_step() {
    let dir = std::env::temp_dir().join(format!("train_widen_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (narrow, wide) = (dir.join("narrow.ot"), dir.join("wide/pose_dense.ot"));
    let train = |out: &std::path::Path, extra: &[&str]| {
        cli()
            .args([
                "train", "--stage", "dense", "--batch", "8", "--seed", "903", "--loss", "distance",
                "--out",
            ])
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    };
    let run = train(&narrow, &["--steps", "4"]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let widen = |channels: &str| {
        train(
            &wide,
            &[
                "--steps",
                "7",
                "--widen-from",
                narrow.to_str().unwrap(),
                "--conv-channels",
                channels,
            ],
        )
    };
    let run = widen("16,32,48,40,64");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    assert!(String::from_utf8_lossy(&run.stdout).contains("at step 4"));
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("wide/pose_dense.json")).unwrap())
            .unwrap();
    assert_eq!(
        meta["conv_channels"],
        serde_json::json!([16, 32, 48, 40, 64])
    );
    assert_eq!(meta["conv_dilations"], serde_json::json!([1, 1, 1, 2, 4]));
    assert_eq!(meta["training"]["steps"], 7);
    // the loss log goes on from the narrow network's: its 4 steps, then the wide one's 3
    let log = |p: &str| std::fs::read_to_string(dir.join(p)).unwrap();
    let (old, new) = (log("narrow.loss.csv"), log("wide/pose_dense.loss.csv"));
    assert_eq!(new.lines().count(), 1 + 7);
    assert!(new.starts_with(&old), "{new}");
    // resumed with the rotation loss: trained on, and the weight recorded
    let run = train(
        &wide,
        &["--steps", "9", "--resume", "--rotation-weight", "0.1"],
    );
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("wide/pose_dense.json")).unwrap())
            .unwrap();
    assert_eq!(meta["training"]["rotation_weight"], 0.1);
    assert!(meta.get("palm_fit_weights").is_none());
    assert_eq!(log("wide/pose_dense.loss.csv").lines().count(), 1 + 9);
    // the palm fit's weights: refused where they make no fit, else stored and kept on resume
    let run = train(
        &wide,
        &["--steps", "10", "--resume", "--palm-fit-weights", "1,1"],
    );
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr)
        .contains("--palm-fit-weights: palm fit weights [1.0, 1.0]"));
    for extra in [
        &[
            "--steps",
            "10",
            "--resume",
            "--rotation-weight",
            "0.1",
            "--palm-fit-weights",
            "8,1,1,1,1,1,1,1,1",
        ][..],
        &["--steps", "11", "--resume", "--rotation-weight", "0.1"][..],
    ] {
        let run = train(&wide, extra);
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        let meta: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join("wide/pose_dense.json")).unwrap(),
        )
        .unwrap();
        assert_eq!(
            meta["palm_fit_weights"],
            serde_json::json!([8.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
        );
    }
    assert_eq!(log("wide/pose_dense.loss.csv").lines().count(), 1 + 11);
    // narrower, or in place of the source: refused, naming the flag
    for (run, flag) in [
        (widen("8,24,40,40,48"), "--widen-from"),
        (
            train(
                &narrow,
                &[
                    "--steps",
                    "7",
                    "--widen-from",
                    narrow.to_str().unwrap(),
                    "--conv-channels",
                    "16,32,48,40,64",
                ],
            ),
            "--widen-from",
        ),
    ] {
        assert!(!run.status.success());
        assert!(
            String::from_utf8_lossy(&run.stderr).contains(flag),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn eval_writes_its_report_into_a_new_folder_with_every_breakdown() {
    let root = repo();
    let dir = std::env::temp_dir().join(format!("eval_report_{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let eval = |views: &str| {
        cli()
            .args([
                "eval",
                "--samples",
                "40",
                "--seed",
                "2100000",
                "--skip-ablations",
                "--views",
                views,
                "--models",
            ])
            .arg(root.join("models"))
            .arg("--json")
            .arg(dir.join("out.json"))
            .arg("--report")
            .arg(dir.join("new/sub/evaluation.md"))
            .output()
            .unwrap()
    };
    let run = eval("0");
    assert!(!run.status.success());
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("--views"),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let run = eval("2");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // the terminal's line has an end-to-end figure for every row, the one-view default too
    let headline = String::from_utf8_lossy(&run.stdout);
    assert!(
        headline.contains("one view") && !headline.contains("e2e —"),
        "{headline}"
    );
    let md = std::fs::read_to_string(dir.join("new/sub/evaluation.md")).unwrap();
    assert!(
        dir.join("new/sub/eval_shift.png").exists() && dir.join("new/sub/train_loss.png").exists()
    );
    assert!(
        md.contains("| views |") && md.contains("own training stream"),
        "{md}"
    );
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out.json")).unwrap()).unwrap();
    let views = &got["end_to_end_views"]["2"];
    assert_eq!(
        views["samples"], got["end_to_end"]["samples"],
        "the same hands with and without views"
    );
    assert!(
        (views["rot6d"]["mean_deg"].as_f64().unwrap()
            - got["end_to_end"]["rot6d"]["mean_deg"].as_f64().unwrap())
        .abs()
            > 1e-9,
        "views changed nothing"
    );
    // the default publishes the dense head: its row is paired with itself; the blend's row
    // has the second view where its heads disagree, its one-view row not
    use estimator_core::pipeline::{BLEND_PUBLISHED, DEFAULT_PUBLISHED};
    let e = &got["end_to_end"];
    assert_eq!(e[DEFAULT_PUBLISHED]["minus_default_mean_deg"], 0.0);
    assert!(e["second_view_pct"].as_f64().unwrap() > 0.0);
    let one_view = &e[format!("{BLEND_PUBLISHED}, one view")];
    assert_ne!(e[BLEND_PUBLISHED]["mean_deg"], one_view["mean_deg"]);
    assert_eq!(e[BLEND_PUBLISHED]["samples"], one_view["samples"]);
    assert!(md.contains("what publishing that head alone gives"), "{md}");
    let rot6d = &got["orientation"]["rot6d"];
    let (tail, mean_0) = (
        &rot6d["tail_shift_0"],
        rot6d["shift_0"]["mean_deg"].as_f64().unwrap(),
    );
    let share = tail["over_45_share_deg"].as_f64().unwrap();
    assert!(
        share <= mean_0
            && share >= 0.45 * tail["over_45_pct"].as_f64().unwrap()
            && tail["over_45_pct"].as_f64().unwrap() >= tail["over_90_pct"].as_f64().unwrap(),
        "{tail}"
    );
    assert!(md.contains("palm and back swapped"), "{md}");
    let in_groups: u64 = rot6d["by_side"]
        .as_object()
        .unwrap()
        .values()
        .map(|g| g["samples"].as_u64().unwrap())
        .sum();
    assert_eq!(in_groups, rot6d["shift_0"]["samples"].as_u64().unwrap());
    assert_eq!(
        rot6d["by_pose_class"]
            .as_object()
            .unwrap()
            .values()
            .map(|g| g["samples"].as_u64().unwrap())
            .sum::<u64>(),
        in_groups
    );
    assert!(
        rot6d["training_scenes_shift_0"]["mean_deg"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// CI's evaluation of the models in `models` (300 hands of a held-out seed that chose nothing)
/// and the guarded figures beyond models/thresholds.json's limits.
fn threshold_violations(models: &std::path::Path) -> Vec<String> {
    let root = repo();
    let thresholds: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("models/thresholds.json")).unwrap(),
    )
    .unwrap();
    let json = std::env::temp_dir().join(format!(
        "eval_ci_{}_{}.json",
        std::process::id(),
        models.file_name().unwrap().to_string_lossy()
    ));
    let run = cli()
        .args([
            "eval",
            "--samples",
            "300",
            "--seed",
            "2000000",
            "--skip-ablations",
            "--models",
        ])
        .arg(models)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    std::fs::remove_file(&json).ok();
    beyond_limits(&got, &thresholds)
}

/// The figures of an evaluation's JSON `got` beyond `limits`' "max" and "min" (JSON pointers to
/// their limits; a figure that is missing fails too).
fn beyond_limits(got: &serde_json::Value, limits: &serde_json::Value) -> Vec<String> {
    let value = |pointer: &str| {
        got.pointer(pointer)
            .and_then(serde_json::Value::as_f64)
            .unwrap_or(f64::NAN)
    };
    let mut failures = Vec::new();
    for (pointer, limit) in limits["max"].as_object().into_iter().flatten() {
        let (v, limit) = (value(pointer), limit.as_f64().unwrap());
        if v.is_nan() || v > limit {
            failures.push(format!("{pointer} = {v:.3} > {limit}"));
        }
    }
    for (pointer, limit) in limits["min"].as_object().into_iter().flatten() {
        let (v, limit) = (value(pointer), limit.as_f64().unwrap());
        if v.is_nan() || v < limit {
            failures.push(format!("{pointer} = {v:.3} < {limit}"));
        }
    }
    failures
}

/// The committed models on a small held-out set (seed never trained on) stay under the
/// thresholds in models/thresholds.json (4 standard errors above docs/evaluation.md's figures).
#[test]
fn the_committed_models_stay_under_their_thresholds() {
    let root = repo();
    let failures = threshold_violations(&root.join("models"));
    assert!(failures.is_empty(), "regressions: {failures:#?}");
}

/// The shipped detector on CI's small held-out set (150 frames of a seed that chose nothing)
/// keeps the recall, precision and side accuracy of its published hands above the limits in
/// models/thresholds.json ("detector": 4 standard errors below docs/detector_evaluation.md's
/// figures).
#[test]
fn the_committed_detector_stays_above_its_thresholds() {
    let root = repo();
    let thresholds: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("models/thresholds.json")).unwrap(),
    )
    .unwrap();
    let limits = &thresholds["detector"];
    let frames = limits["ci_frames"].as_u64().unwrap().to_string();
    let json = std::env::temp_dir().join(format!("eval_ci_detector_{}.json", std::process::id()));
    succeeds(
        cli()
            .args(["eval-detector", "--frames", &frames, "--seed", "2000000"])
            .args(["--skip-orientation", "--models"])
            .arg(root.join("models"))
            .arg("--json")
            .arg(&json),
    );
    let got: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    std::fs::remove_file(&json).ok();
    assert_eq!(
        limits["min"].as_object().map(|m| m.len()),
        Some(3),
        "{limits}"
    );
    let failures = beyond_limits(&got, limits);
    assert!(failures.is_empty(), "regressions: {failures:#?}");
}

/// The guard catches a regression of what is published: the dense head with the weights of its
/// first convolution scaled by 0.8 fails the default's own limits.
#[test]
fn a_damaged_model_fails_the_thresholds() {
    use estimator_core::model::{Head, StageNet};
    use hand_synth::Stage;
    use hand_training::StageNetTraining;
    let root = repo();
    let dir = std::env::temp_dir().join(format!("damaged_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for entry in std::fs::read_dir(root.join("models")).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() {
            std::fs::copy(&path, dir.join(path.file_name().unwrap())).unwrap();
        }
    }
    let path = dir.join("pose_dense.ot");
    let net = StageNet::load(&path, Stage::Pose, Some(Head::Dense)).unwrap();
    tch::no_grad(|| {
        let mut w = net.vs.variables()["conv0.weight"].shallow_clone();
        let scaled = &w * 0.8;
        w.copy_(&scaled);
    });
    net.save(&path).unwrap();
    let failures = threshold_violations(&dir);
    std::fs::remove_dir_all(&dir).ok();
    assert!(
        failures
            .iter()
            .any(|f| f.starts_with("/orientation/dense/") || f.starts_with("/end_to_end/dense/")),
        "the damaged dense head passed: {failures:#?}"
    );
}

fn repo() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// What `rosbag info` says of a bag (the ROS tool, not our reader).
fn rosbag_info(bag: &std::path::Path) -> String {
    let info = Command::new("rosbag")
        .arg("info")
        .arg(bag)
        .output()
        .unwrap();
    assert!(info.status.success(), "rosbag info {}", bag.display());
    String::from_utf8_lossy(&info.stdout).into_owned()
}

fn replay_json(bag: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let json = std::env::temp_dir().join(format!(
        "replay_{}_{}.json",
        std::process::id(),
        bag.file_stem().unwrap().to_string_lossy()
    ));
    succeeds(
        cli()
            .arg("replay")
            .arg(bag)
            .args(["--quiet", "--json"])
            .arg(&json)
            .args(extra),
    );
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

#[test]
fn replay_reports_accuracy_on_the_demo_bag_and_writes_a_bag_that_rosbag_reads() {
    let out_bag = std::env::temp_dir().join(format!("replay_out_{}.bag", std::process::id()));
    let r = replay_json(
        &repo().join("bags/demo.bag"),
        &["--out-bag", out_bag.to_str().unwrap()],
    );
    assert_eq!(r["frames"], 60);
    assert_eq!(r["dropped_frames"], 0);
    assert!(r["hands"].as_u64().unwrap() >= 200, "{r}");
    assert_eq!(r["hands"], r["matched_hands"]);
    // stage 1 must improve on the tracker's guess; random rotations would be ≈ 90° off
    assert!(
        r["center_mean_px"].as_f64().unwrap() < r["tracker_center_mean_px"].as_f64().unwrap(),
        "{r}"
    );
    // the shipped default gives 15.3° on this bag (deterministic with one thread); random
    // rotations would be ≈ 90° off
    assert!(r["orientation_mean_deg"].as_f64().unwrap() < 20.0, "{r}");
    assert_eq!(r["per_frame"].as_array().unwrap().len(), 60);
    assert_eq!(
        r["joint_error_hands"], r["matched_hands"],
        "the default head's joints: {r}"
    );
    let text = rosbag_info(&out_bag);
    assert!(
        text.contains("/hand_orientation/hands") && text.contains("visualization_msgs/MarkerArray"),
        "{text}"
    );
    std::fs::remove_file(&out_bag).unwrap();
}

#[test]
fn replay_with_the_dense_head_writes_every_joint_and_scores_it_against_the_truth() {
    let r = replay_json(
        &repo().join("bags/demo.bag"),
        &["--extra-heads", "rot6d,dense"],
    );
    assert_eq!(r["joint_error_hands"], r["matched_hands"], "{r}");
    // about 3 cm on this bag; joints voted at random would be off by the hand's size
    let error = r["joint_error_mean_m"].as_f64().unwrap();
    assert!(error > 0.0 && error < 0.045, "{r}");
    let hands: Vec<&serde_json::Value> = r["per_frame"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|f| f["hands"].as_array().unwrap())
        .collect();
    assert!(hands.len() >= 200, "{r}");
    let mut palm = Vec::new();
    for hand in hands {
        assert_eq!(hand["joints"].as_array().unwrap().len(), 25, "{hand}");
        assert_eq!(
            hand["joint_spread_m"].as_array().unwrap().len(),
            25,
            "{hand}"
        );
        let point = |j: usize| {
            let p = &hand["joints"][j];
            nalgebra::Point3::new(
                p[0].as_f64().unwrap(),
                p[1].as_f64().unwrap(),
                p[2].as_f64().unwrap(),
            )
        };
        palm.push((point(11) - point(0)).norm());
    }
    // the wrist and the middle finger's root are a palm's length apart (9 cm on the hand
    // model), whatever the pose
    palm.sort_by(f64::total_cmp);
    let median = palm[palm.len() / 2];
    assert!((0.07..0.12).contains(&median), "{median} m");
}

#[test]
fn sim_bag_is_a_pure_function_of_its_seed() {
    let dir = std::env::temp_dir().join(format!("simbag_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let make = |name: &str, seed: &str| {
        let path = dir.join(name);
        let run = cli()
            .args([
                "sim-bag",
                "--seconds",
                "0.4",
                "--rate",
                "5",
                "--people",
                "1",
                "--seed",
                seed,
                "--out",
            ])
            .arg(&path)
            .output()
            .unwrap();
        assert!(
            run.status.success(),
            "{}",
            String::from_utf8_lossy(&run.stderr)
        );
        std::fs::read(path).unwrap()
    };
    let (a, b, c) = (make("a.bag", "3"), make("b.bag", "3"), make("c.bag", "4"));
    assert_eq!(a, b);
    assert_ne!(a, c);
    let text = rosbag_info(&dir.join("a.bag"));
    assert!(
        text.contains("/camera/depth/image_raw") && text.contains("2 msgs"),
        "{text}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Bags of a simulated RealSense D435 (848×480) and Azure Kinect (640×576, its raw depth
/// distorted, rational_polynomial) under their drivers' topic names: the replay finds the
/// topics and the hands, and puts their centres where the truth is.
#[test]
fn replay_takes_other_cameras_bags_and_undoes_the_azure_kinects_distortion() {
    let dir = std::env::temp_dir().join(format!("sensorbags_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (sensor, topic) in [
        ("d435", "/camera/depth/image_rect_raw"),
        ("azure_nfov", "/depth/image_raw"),
    ] {
        let bag = dir.join(format!("{sensor}.bag"));
        succeeds(
            cli()
                .args(["sim-bag", "--seconds", "2", "--sensor", sensor, "--out"])
                .arg(&bag),
        );
        let text = rosbag_info(&bag);
        assert!(text.contains(topic), "{text}");
        let r = replay_json(&bag, &[]);
        assert_eq!(r["dropped_frames"], 0, "{sensor}: {r}");
        assert!(r["matched_hands"].as_u64().unwrap() >= 20, "{sensor}: {r}");
        // 1.4 px (D435) and 1.7 px (Azure) measured; the Azure bag's centres were 3.7 px off
        // with its distortion ignored
        assert!(r["center_mean_px"].as_f64().unwrap() < 2.5, "{sensor}: {r}");
        assert!(
            r["orientation_mean_deg"].as_f64().unwrap() < 60.0,
            "{sensor}: {r}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn replay_of_a_truncated_or_foreign_file_fails_naming_it() {
    let dir = std::env::temp_dir().join(format!("badbag_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bytes = std::fs::read(repo().join("bags/demo.bag")).unwrap();
    let cut = dir.join("cut.bag");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let text = dir.join("text.bag");
    std::fs::write(&text, "hello").unwrap();
    // special files: refused at once, a FIFO without blocking on its open
    let fifo = dir.join("fifo.bag");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let device = dir.join("zero.bag");
    std::os::unix::fs::symlink("/dev/zero", &device).unwrap();
    for bag in [&cut, &text, &dir.join("missing.bag"), &fifo, &device] {
        let started = std::time::Instant::now();
        let run = cli().arg("replay").arg(bag).output().unwrap();
        assert!(started.elapsed().as_secs() < 10, "{}", bag.display());
        let err = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success());
        assert!(
            err.contains(&*bag.file_name().unwrap().to_string_lossy()),
            "{err}"
        );
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn replay_reads_a_bag_written_by_pythons_rosbag_with_lz4_chunks() {
    let copy = std::env::temp_dir().join(format!("pycopy_{}.bag", std::process::id()));
    let script = "import rosbag, sys\n\
                  with rosbag.Bag(sys.argv[1]) as src, rosbag.Bag(sys.argv[2], 'w', compression='lz4') as dst:\n    \
                  for topic, msg, t in src.read_messages(raw=True):\n        \
                  dst.write(topic, msg, t, raw=True)\n";
    let run = Command::new("/usr/bin/python3")
        .args(["-c", script])
        .arg(repo().join("bags/demo.bag"))
        .arg(&copy)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let ours = replay_json(&repo().join("bags/demo.bag"), &["--extra-heads", "rot6d"]);
    let theirs = replay_json(&copy, &["--extra-heads", "rot6d"]);
    for key in ["frames", "hands", "orientation_mean_deg", "center_mean_px"] {
        assert_eq!(ours[key], theirs[key], "{key}");
    }
    std::fs::remove_file(&copy).unwrap();
}

#[test]
fn bench_reports_every_stage_and_the_python_reference_computes_the_same_answers() {
    // the default, the dense head alone, and the blend: the weighted mean of its rotation and
    // the holistic rot6d head's
    for head in [
        estimator_core::pipeline::DEFAULT_PUBLISHED,
        estimator_core::pipeline::BLEND_PUBLISHED,
    ] {
        bench_agrees_with_the_python_reference(head);
    }
}

fn bench_agrees_with_the_python_reference(head: &str) {
    let json = std::env::temp_dir().join(format!("bench_{}_{head}.json", std::process::id()));
    let run = cli()
        .args([
            "bench",
            "--head",
            head,
            "--repeat",
            "1",
            "--threads",
            "1",
            "--also-heads",
            "",
            "--also-views",
            "1",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let positive = |v: &serde_json::Value| v.as_f64().is_some_and(|x| x.is_finite() && x > 0.0);
    for key in [
        "fps_2_hands",
        "python_reference_ratio",
        "python_optimized_ratio",
        "compute_floor_ratio",
        "sgemm_gflops",
        "peak_rss_mb",
    ] {
        assert!(positive(&r[key]), "{key}: {}", r[key]);
    }
    for q in ["p50", "p95", "p99"] {
        assert!(positive(&r["latency_ms"][q]), "latency_ms.{q}");
    }
    for stage in [
        "decode_ms",
        "tf_lookup_ms",
        "localization_crop_ms",
        "localization_forward_ms",
        "pose_crop_ms",
        "output_ms",
    ] {
        assert!(positive(&r["stages_ms"][stage]), "{stage}");
    }
    for one in estimator_core::pipeline::Published::parse(head)
        .unwrap()
        .heads()
    {
        let name = one.name();
        assert!(positive(&r["stages_ms"]["pose_forward_ms"][name]), "{name}");
    }
    // the configurations track the hands they say (the demo bag has two people in view)
    for c in r["configurations"].as_array().unwrap() {
        let hands = c["hands"].as_f64().unwrap();
        let per_frame = c["result"]["hands_per_frame"].as_f64().unwrap();
        assert!(per_frame <= hands && per_frame > hands - 0.5, "{c}");
    }
    // the blend gives hands whose heads disagree a second view: the reference must too
    if head.contains('+') {
        assert!(
            positive(&r["second_views_per_frame"]),
            "{}",
            r["second_views_per_frame"]
        );
    }
    // an independent implementation (numpy + PyTorch, its own tf2 lookups) gives our answers
    for reference in ["python_reference", "python_optimized"] {
        let a = &r[reference]["agreement"];
        assert!(a["hands"].as_u64().unwrap() >= 200, "{a}");
        assert!(
            a["orientation_mean_deg"].as_f64().unwrap() < 0.01,
            "{reference}: {a}"
        );
        assert!(
            a["center_mean_px"].as_f64().unwrap() < 0.01,
            "{reference}: {a}"
        );
    }
    std::fs::remove_file(&json).unwrap();
}

#[test]
fn a_short_fuzz_pass_over_every_input_class_finds_no_crash_hang_or_unbounded_state() {
    let json = std::env::temp_dir().join(format!("fuzz_{}.json", std::process::id()));
    let run = cli()
        .args(["fuzz", "--cases", "300", "--seed", "7", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&run.stdout),
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(r["failures"], 0);
    for class in ["image", "camera_info", "tf", "hands", "bag", "model"] {
        let c = &r["classes"][class];
        assert_eq!(c["cases"], 300, "{class}");
        assert_eq!(c["panics"], 0, "{class}");
        assert_eq!(c["over_limit"], 0, "{class}");
        // the cases reach both sides: some inputs are used, some refused with a typed error
        let outcomes = c["outcomes"].as_object().unwrap();
        let used = |o: &str| {
            ["answered", "estimated", "read:", "loaded", "lookup ok"]
                .iter()
                .any(|p| o.starts_with(p))
        };
        assert!(outcomes.keys().any(|o| used(o)), "{class}: {outcomes:?}");
        assert!(
            outcomes.keys().any(|o| o.contains("Error")),
            "{class}: {outcomes:?}"
        );
    }
    assert!(r["classes"]["tf"]["tf_links_at_end"].as_u64().unwrap() <= 4096);
    std::fs::remove_file(&json).unwrap();
}

/// The hand detector the tests run (relative to the checkout).
const DETECTOR: &str = "models/detector.ot";

#[test]
fn replay_finds_the_hands_of_the_demo_bag_without_its_tracker() {
    let tracked = replay_json(&repo().join("bags/demo.bag"), &[]);
    let detector = repo().join(DETECTOR);
    let r = replay_json(
        &repo().join("bags/demo.bag"),
        &[
            "--hands-from",
            "detector",
            "--detector",
            detector.to_str().unwrap(),
        ],
    );
    assert_eq!(r["frames"], 60);
    let (matched, in_view) = (
        r["matched_hands"].as_u64().unwrap(),
        r["truth_hands_in_view"].as_u64().unwrap(),
    );
    // two people at 1.8-2.7 m, four hands; some hidden behind the other hand or the body
    assert!(matched as f64 >= 0.7 * in_view as f64, "{r}");
    assert!(
        r["hands"].as_u64().unwrap() <= matched + matched / 10,
        "detections that are no hand: {r}"
    );
    // from the detector's positions about as accurate as from the tracker's, on the hands it
    // names with the right side (one named with the wrong side is mirrored, docs/detector.md;
    // the sides are checked below)
    let named_right: Vec<f64> = r["per_frame"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|f| f["hands"].as_array().unwrap().iter())
        .filter(|h| h["truth_side"].is_string() && h["side"] == h["truth_side"])
        .filter_map(|h| h["orientation_error_deg"].as_f64())
        .collect();
    let named_right_mean = named_right.iter().sum::<f64>() / named_right.len().max(1) as f64;
    assert!(
        named_right.len() as f64 >= 0.6 * in_view as f64
            && named_right_mean < tracked["orientation_mean_deg"].as_f64().unwrap() + 3.0,
        "{named_right_mean} deg on {} hands named right: {r}",
        named_right.len()
    );
    assert!(
        r["center_mean_px"].as_f64().unwrap() < 4.0,
        "the localization stage refines the detector's centres: {r}"
    );
    // the sides of the detected hands, against the truth's (a tracker's own are its truth);
    // the shipped detector names 86 % of these hands right, a coin would name half
    let side = |r: &serde_json::Value| r["matched_side_right_pct"].as_f64().unwrap();
    assert!((side(&tracked) - 100.0).abs() < 1e-9, "{tracked}");
    assert!((75.0..=100.0).contains(&side(&r)), "{r}");
}

#[test]
fn a_short_detector_training_lowers_its_loss_and_eval_detector_reports_every_table() {
    let dir = std::env::temp_dir().join(format!("detector_{}", std::process::id()));
    let out = dir.join("detector.ot");
    succeeds(
        cli()
            .args(["train-detector", "--minutes", "0.4", "--batch", "8"])
            .args(["--checkpoint-every", "10", "--sensors", "kinect", "--out"])
            .arg(&out),
    );
    let loss = losses(&dir.join("detector.loss.csv"));
    assert!(loss.len() >= 12, "{loss:?}");
    let (first, last) = (
        loss[..5].iter().sum::<f64>() / 5.0,
        loss[loss.len() - 5..].iter().sum::<f64>() / 5.0,
    );
    assert!(last < first, "{first} → {last}");
    let json = dir.join("eval.json");
    let report = dir.join("eval.md");
    let eval = cli()
        .args([
            "eval-detector",
            "--frames",
            "6",
            "--clips",
            "2",
            "--clip-frames",
            "3",
            "--skip-orientation",
            "--detector",
        ])
        .arg(&out)
        .arg("--models")
        .arg(repo().join("models"))
        .arg("--json")
        .arg(&json)
        .arg("--report")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        eval.status.success(),
        "{}",
        String::from_utf8_lossy(&eval.stderr)
    );
    let e: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(e["by_distance"].as_array().unwrap().len(), 5);
    assert_eq!(e["sweep"].as_array().unwrap().len(), 11);
    // the published hands, the moved detections and the detector's own detections
    assert_eq!(e["detections_sweep"].as_array().unwrap().len(), 11);
    assert!(
        e["detections"]["hands"] == e["target_range"]["hands"]
            && e["moved"]["hands"] == e["target_range"]["hands"],
        "{e}"
    );
    // the streams: two of three frames, judged from the second frame on
    let streams = &e["streams"];
    assert_eq!(
        (
            streams["clips"].as_u64(),
            streams["frames_per_clip"].as_u64()
        ),
        (Some(2), Some(3)),
        "{e}"
    );
    assert!(streams["counts"]["hands"].as_u64().unwrap() > 0, "{e}");
    let md = std::fs::read_to_string(&report).unwrap();
    assert!(
        md.contains("| distance |")
            && md.contains("| sensor |")
            && md.contains("Streams of people"),
        "{md}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

/// `eval-sensors` with `models` and `extra` arguments on three profiles (active stereo,
/// structured light, time of flight): its JSON and its table.
fn eval_sensors(
    models: &std::path::Path,
    tag: &str,
    extra: &[&str],
) -> (serde_json::Value, String) {
    let three = [
        "--samples",
        "2",
        "--seed",
        "5",
        "--sensors",
        "d435,kinect,azure_nfov",
    ];
    eval_sensors_with(models, tag, &[&three[..], extra].concat())
}

/// `eval-sensors` with `models` and `args`: its JSON and its table.
fn eval_sensors_with(
    models: &std::path::Path,
    tag: &str,
    args: &[&str],
) -> (serde_json::Value, String) {
    let dir = std::env::temp_dir().join(format!("eval_sensors_{}_{tag}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (json, md) = (dir.join("sensors.json"), dir.join("sensors.md"));
    succeeds(
        cli()
            .args(["eval-sensors", "--models"])
            .arg(models)
            .arg("--json")
            .arg(&json)
            .arg("--report")
            .arg(&md)
            .args(args),
    );
    let out = (
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap(),
        std::fs::read_to_string(&md).unwrap(),
    );
    std::fs::remove_dir_all(&dir).unwrap();
    out
}

#[test]
fn eval_sensors_tables_each_profile_and_sends_each_family_through_its_variant() {
    // a folder whose variants are the one model itself: the figures must not move, only the
    // rows that went through one are marked
    let models = std::env::temp_dir().join(format!("eval_sensors_models_{}", std::process::id()));
    std::fs::create_dir_all(&models).unwrap();
    for name in ["localization", "pose_dense"] {
        for ext in ["ot", "json"] {
            std::fs::copy(
                repo().join(format!("models/{name}.{ext}")),
                models.join(format!("{name}.{ext}")),
            )
            .unwrap();
        }
    }
    for family in ["stereo", "tof"] {
        for ext in ["ot", "json"] {
            std::fs::copy(
                models.join(format!("pose_dense.{ext}")),
                models.join(format!("pose_dense.{family}.{ext}")),
            )
            .unwrap();
        }
    }
    let (auto, auto_md) = eval_sensors(&models, "auto", &[]);
    let (other, other_md) = eval_sensors(&models, "other", &["--camera-kind", "other"]);
    std::fs::remove_dir_all(&models).unwrap();
    let rows = |v: &serde_json::Value| v["rows"].as_array().unwrap().clone();
    assert_eq!(rows(&auto).len(), rows(&other).len());
    assert!(rows(&auto).len() >= 3 * 3, "{auto}");
    for r in rows(&other) {
        assert!(r["variant"].is_null(), "{r}");
    }
    for (a, o) in rows(&auto).iter().zip(rows(&other)) {
        let family = match a["sensor"].as_str().unwrap() {
            "d435" => serde_json::json!("stereo"),
            "azure_nfov" => serde_json::json!("tof"),
            _ => serde_json::Value::Null,
        };
        assert_eq!(a["variant"], family, "{a}");
        assert_eq!(a["samples"], 2);
        let deg = a["mean_deg"].as_f64().unwrap();
        assert!((0.0..=180.0).contains(&deg), "{a}");
        assert!(
            (deg - o["mean_deg"].as_f64().unwrap()).abs() < 1e-6,
            "{a} {o}"
        );
    }
    assert!(auto_md.contains("| d435 (stereo variant) |"), "{auto_md}");
    assert!(
        auto_md.contains("| azure_nfov (tof variant) |"),
        "{auto_md}"
    );
    assert!(auto_md.contains("| kinect |"), "{auto_md}");
    assert!(auto_md.contains("(`pose_dense.tof.ot`)"), "{auto_md}");
    assert!(!other_md.contains("variant"), "{other_md}");
    assert!(other["command"]
        .as_str()
        .unwrap()
        .ends_with("--sensors d435,kinect,azure_nfov --camera-kind other"));
}

#[test]
fn each_shipped_variant_beats_the_one_model_on_its_cameras() {
    // the CI set (seed 2 000 000, neither the report's nor the validation seed), both nets on
    // the same scenes; every family the shipped folder has a variant for
    let models = repo().join("models");
    let families = [
        ("stereo", "d415,d435,d455"),
        ("tof", "azure_nfov,azure_wfov,kinect_v2"),
    ];
    let mean = |v: &serde_json::Value| {
        let rows = v["rows"].as_array().unwrap();
        rows.iter()
            .map(|r| r["mean_deg"].as_f64().unwrap())
            .sum::<f64>()
            / rows.len() as f64
    };
    let shipped: Vec<_> = families
        .iter()
        .filter(|(family, _)| models.join(format!("pose_dense.{family}.ot")).is_file())
        .collect();
    assert!(!shipped.is_empty(), "the shipped folder has no variant");
    for (family, sensors) in shipped {
        let set = ["--sensors", sensors, "--seed", "2000000", "--samples", "25"];
        let (variant, _) = eval_sensors_with(&models, family, &set);
        let (one, _) = eval_sensors_with(
            &models,
            &format!("{family}_one"),
            &[&set[..], &["--camera-kind", "other"]].concat(),
        );
        assert!(variant["rows"]
            .as_array()
            .unwrap()
            .iter()
            .all(|r| r["variant"] == *family));
        assert!(
            mean(&variant) < mean(&one),
            "{family} variant {:.2} deg, the one model {:.2} deg",
            mean(&variant),
            mean(&one)
        );
    }
}
