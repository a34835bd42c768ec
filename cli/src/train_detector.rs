//! `hand_orientation train-detector`: the whole-frame hand detector on on-the-fly synthetic
//! frames of every sensor profile (checkpoints, `--resume`).
//!
//! ```text
//!  data thread: DetectionFrame::sample(seed k) ─► Grid ─► a random window, and its mirror
//!               image with the sides swapped (two samples per frame)
//!  main thread: batches ─► focal + L1 loss ─► Adam, cosine schedule over --minutes
//! ```

use std::fs::OpenOptions;
use std::io::Write;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Parser;
use estimator_core::detect::{DetectorMeta, DetectorModel, Grid};
use hand_synth::{DetectionFrame, HandModel};
use hand_training::detector::{self, DetectorSample, HandTarget};

use crate::train::sidecar;
use serde::{Deserialize, Serialize};
use tch::nn::OptimizerConfig;

#[derive(Debug, Clone, Parser, Serialize, Deserialize)]
pub struct Args {
    /// Weights file to write (`.ot`; metadata beside it as `.json`).
    #[arg(long)]
    pub out: PathBuf,
    /// Stop (with a checkpoint) after this many minutes; the cosine schedule runs over them.
    #[arg(long)]
    pub minutes: f64,
    /// Samples per step (half of them mirror images of the other half's frames).
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    /// Peak learning rate (Adam).
    #[arg(long, default_value_t = 2e-3)]
    pub lr: f64,
    #[arg(long, default_value_t = 1e-4)]
    pub weight_decay: f64,
    /// Seed of the frames and the initial weights (< 1000; evaluation uses ≥ 1 000 000).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Sensor profiles to draw cameras from, comma-separated (`all`: every profile).
    #[arg(long, value_delimiter = ',', default_value = "all")]
    pub sensors: Vec<String>,
    #[arg(long, default_value_t = 200)]
    pub checkpoint_every: u64,
    /// Continue from the checkpoint at `--out` (a new cosine schedule over `--minutes`).
    #[arg(long)]
    pub resume: bool,
    /// libtorch threads for training.
    #[arg(long, default_value_t = 1)]
    pub threads: i32,
}

#[derive(Debug, Serialize, Deserialize)]
struct Progress {
    step: u64,
    frames: u64,
    elapsed_s: f64,
    args: Args,
}

/// The two training samples of frame `index` of the stream `seed`: a random window and the
/// mirror image of another.
pub fn frame_samples(
    seed: u64,
    index: u64,
    sensors: &[hand_synth::SensorProfile],
    model: &HandModel,
) -> [DetectorSample; 2] {
    let frame = DetectionFrame::sample(hand_synth::item_seed(seed, index), sensors, model);
    let grid = Grid::new(&frame.image.view(), &frame.camera)
        .unwrap_or_else(|e| unreachable!("a rendered frame fits its camera: {e}"));
    let hands: Vec<HandTarget> = frame
        .hands
        .iter()
        .map(|h| HandTarget {
            side: h.side,
            center: h.center,
            visible_px: h.visible_px,
        })
        .collect();
    // a uniform number in [0, 1) per draw, from the frame's own seed
    let uniform = |k: u64| {
        (hand_synth::item_seed(seed ^ 0xD37, index * 4 + k) >> 11) as f64 / (1u64 << 53) as f64
    };
    let one = |mirror: bool| {
        let k = 2 * u64::from(mirror);
        let origin = detector::window_origin(&grid, uniform(k), uniform(k + 1));
        DetectorSample::new(&grid, &frame.camera, &hands, origin, mirror)
    };
    [one(false), one(true)]
}

pub fn run(args: &Args) -> Result<()> {
    if args.seed >= 1_000_000 {
        bail!(
            "--seed {} is in the held-out range (≥ 1 000 000)",
            args.seed
        );
    }
    if !(args.minutes > 0.0 && args.minutes.is_finite()) || args.batch < 2 {
        bail!("--minutes must be positive and --batch at least 2");
    }
    let sensors = crate::train::sensor_list(&args.sensors)?;
    let progress_path = sidecar(&args.out, "train.json");
    let loss_path = sidecar(&args.out, "loss.csv");
    hand_training::flush_denormals();
    tch::set_num_threads(args.threads);
    tch::manual_seed(args.seed as i64);
    let (mut model, mut step, mut frames, elapsed_before) = if args.resume {
        let text = std::fs::read_to_string(&progress_path)
            .with_context(|| format!("--resume: reading {}", progress_path.display()))?;
        let p: Progress = serde_json::from_str(&text)?;
        let mut m = DetectorModel::load(&args.out)?;
        m.vs.unfreeze();
        println!("resuming {} at step {}", args.out.display(), p.step);
        (m, p.step, p.frames, p.elapsed_s)
    } else {
        if let Some(dir) = args.out.parent() {
            std::fs::create_dir_all(dir)?;
        }
        std::fs::write(&loss_path, "step,loss,lr,elapsed_s\n")?;
        let m = DetectorModel::new(DetectorMeta::default());
        // scores start near 0.1, as CenterNet's do: the focal loss's first steps are then not
        // spent on the background
        tch::no_grad(|| {
            if let Some(b) = &m.net.head.bs {
                let _ = b.narrow(0, 0, 2).fill_(-2.19);
            }
        });
        (m, 0, 0, 0.0)
    };

    let earlier: Vec<serde_json::Value> = model.meta.training["commands"]
        .as_array()
        .cloned()
        .or_else(|| model.meta.training.get("command").map(|c| vec![c.clone()]))
        .unwrap_or_default();
    let (tx, rx) = mpsc::sync_channel::<Vec<DetectorSample>>(3);
    let (seed, per_batch, gen_sensors) = (args.seed, args.batch.div_ceil(2), sensors.clone());
    let mut next = frames;
    std::thread::spawn(move || {
        let Ok(hand) = HandModel::embedded() else {
            return;
        };
        loop {
            let mut batch = Vec::with_capacity(2 * per_batch);
            for _ in 0..per_batch {
                batch.extend(frame_samples(seed, next, &gen_sensors, &hand));
                next += 1;
            }
            if tx.send(batch).is_err() {
                break;
            }
        }
    });

    let mut opt = tch::nn::Adam {
        wd: args.weight_decay,
        ..Default::default()
    }
    .build(&model.vs, args.lr)?;
    let mut log = OpenOptions::new()
        .append(true)
        .create(true)
        .open(&loss_path)?;
    let start = Instant::now();
    let warmup_from = step;
    let mut smoothed = f64::NAN;
    let mut waited = 0.0;
    loop {
        let t0 = Instant::now();
        let batch = rx.recv().context("the frame generator stopped")?;
        waited += t0.elapsed().as_secs_f64();
        frames += batch.len().div_ceil(2) as u64;
        let t = (start.elapsed().as_secs_f64() / (args.minutes * 60.0)).min(1.0);
        let lr = crate::train::scheduled_lr(args.lr, step - warmup_from, 100.0, t);
        opt.set_lr(lr);
        let l = detector::loss(&model, &batch, true);
        opt.backward_step(&l);
        let value = l.f_double_value(&[])?;
        if !value.is_finite() {
            bail!("loss became {value} at step {step}; lower --lr");
        }
        smoothed = if smoothed.is_nan() {
            value
        } else {
            0.98 * smoothed + 0.02 * value
        };
        step += 1;
        let elapsed = elapsed_before + start.elapsed().as_secs_f64();
        writeln!(log, "{step},{value:.6},{lr:.3e},{elapsed:.1}")?;
        let done = t >= 1.0;
        if step % args.checkpoint_every == 0 || done {
            // every run that trained these weights, first to last
            let mut commands: Vec<serde_json::Value> = earlier.clone();
            commands.push(crate::train::recorded_command().into());
            model.meta.training = serde_json::json!({
                "commands": commands,
                "seed": args.seed,
                "steps": step,
                "frames": frames,
                "batch": args.batch,
                "lr": args.lr,
                "sensors": args.sensors,
                "wall_time_s": elapsed.round(),
            });
            detector::save(&model, &args.out)?;
            let p = Progress {
                step,
                frames,
                elapsed_s: elapsed,
                args: args.clone(),
            };
            std::fs::write(&progress_path, serde_json::to_string_pretty(&p)? + "\n")?;
            println!(
                "step {step}: loss {smoothed:.4}, {frames} frames, {:.0} % waiting for frames",
                100.0 * waited / start.elapsed().as_secs_f64().max(1e-9)
            );
        }
        if done {
            return Ok(());
        }
    }
}
