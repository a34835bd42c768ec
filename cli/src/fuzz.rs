//! `hand_orientation fuzz`: seeded random and mutated inputs through every path that takes
//! input from outside the process — depth images, camera_info, tf, hand positions, bags and
//! model files — counting what each case did.
//!
//! Every case runs under `catch_unwind` and a clock: a panic or a case slower than
//! `--case-limit-ms` is a failure, and a watchdog ends the process (exit 3, naming the class
//! and case) when a case runs 20× over the limit, so a hang cannot pass for a slow run. An
//! abort (an allocation the machine cannot serve) ends the process, which the caller sees as
//! a failed run. Rejections are the product's typed errors, counted by variant.
//!
//! ```text
//! hand_orientation fuzz --cases 100000 --json docs/fuzz.json
//! ```

use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context, Result};
use clap::Args as ClapArgs;
use estimator_core::model::{ModelMeta, StageNet};
use estimator_core::pipeline::{Estimator, EstimatorSettings, HandGuess};
use estimator_core::preprocess::Preprocess;
use estimator_core::{Side, CROP_LEN};
use hand_synth::Stage;
use hand_training::StageNetTraining;
use nalgebra::{Point3, Quaternion, UnitQuaternion};
use ros_bridge::bag::{read_messages, BagWriter};
use ros_bridge::msg::geometry_msgs::{Transform, TransformStamped, Vector3};
use ros_bridge::msg::hand_orientation_msgs::HandOrientationArray;
use ros_bridge::msg::sensor_msgs::{CameraInfo, Image};
use ros_bridge::msg::std_msgs::Header;
use ros_bridge::msg::tf2_msgs::TFMessage;
use ros_bridge::processor::{FrameError, FrameProcessor, ProcessorConfig};
use ros_bridge::tf::{nanos, ros_time, TfBuffer, MAX_LINKS, MAX_SAMPLES};
use ros_sim::{OPTICAL_FRAME, TRACKER_FRAME};
use serde_json::json;

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    /// Cases per input class.
    #[arg(long, default_value_t = 1000)]
    pub cases: usize,
    /// Seed of the cases (the same seed gives the same cases).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Input classes, comma-separated: image, camera_info, tf, hands, bag, model, or "all".
    #[arg(long, default_value = "all")]
    pub classes: String,
    /// A case slower than this fails the run (ms).
    #[arg(long, default_value_t = 2000.0)]
    pub case_limit_ms: f64,
    /// Model folder (default: the shipped models).
    #[arg(long)]
    pub models: Option<PathBuf>,
    /// Write the counts as JSON.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The input classes.
const CLASSES: [&str; 6] = ["image", "camera_info", "tf", "hands", "bag", "model"];

/// splitmix64: a small seeded generator, the same cases on every machine.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
    fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    fn pick<'a, T>(&mut self, xs: &'a [T]) -> &'a T {
        &xs[self.below(xs.len() as u64) as usize]
    }
    /// A number from the edges of f64 or a plausible range.
    fn wild(&mut self, plausible: f64) -> f64 {
        const EDGES: [f64; 12] = [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            -0.0,
            1e-300,
            -1.0,
            1e300,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            1e7,
        ];
        if self.chance(0.4) {
            *self.pick(&EDGES)
        } else {
            (self.unit() * 2.0 - 1.0) * plausible * if self.chance(0.2) { 1e3 } else { 1.0 }
        }
    }
    /// A count near the edges of u32 or small.
    fn wild_u32(&mut self, plausible: u32) -> u32 {
        match self.below(6) {
            0 => 0,
            1 => u32::MAX,
            2 => self.next() as u32,
            3 => 1 << self.below(32),
            _ => self.below(u64::from(plausible) * 2 + 1) as u32,
        }
    }
}

/// Everything the cases start from: a good frame of the demo bag with its camera and tf.
struct Fixture {
    estimator: Estimator,
    image: Image,
    info: CameraInfo,
    tf: TfBuffer,
    hands: Vec<Point3<f64>>,
    dir: PathBuf,
    bags: Vec<Vec<u8>>,
    model: [Vec<u8>; 2],
}

impl Fixture {
    fn new(models: &Path, dir: PathBuf) -> Result<Self> {
        let estimator = EstimatorSettings::with_models(models).build()?;
        let bag = crate::repo_root().join("bags/demo.bag");
        let messages = read_messages(&bag)?;
        let mut tf = TfBuffer::default();
        let mut image: Option<Image> = None;
        let mut info: Option<CameraInfo> = None;
        let mut images = 0;
        for m in &messages {
            if let Some(i) = &image {
                // the tracker's answer comes after the image
                if m.time_ns > nanos(&i.header.stamp) + 100_000_000 {
                    break;
                }
            }
            match m.topic.as_str() {
                "/tf" => {
                    tf.insert_all(&m.decode::<TFMessage>(&bag)?, false);
                }
                "/tf_static" => {
                    tf.insert_all(&m.decode::<TFMessage>(&bag)?, true);
                }
                "/camera/depth/camera_info" => info = Some(m.decode(&bag)?),
                "/camera/depth/image_raw" if image.is_none() => {
                    images += 1;
                    if images == 30 {
                        image = Some(m.decode(&bag)?);
                    }
                }
                _ => {}
            }
        }
        let (image, info) = (
            image.context("demo bag: no 30th image")?,
            info.context("demo bag: no camera_info")?,
        );
        let mut processor = FrameProcessor::new(ProcessorConfig::default())?;
        let out = processor.process(&estimator, &image, Some(&info), &tf, Instant::now())?;
        if out.array.hands.len() < 2 {
            bail!("the fixture frame has {} hands", out.array.hands.len());
        }
        let hands = out
            .array
            .hands
            .iter()
            .map(|h| ros_bridge::point(&h.tracker_position))
            .collect();
        std::fs::create_dir_all(&dir)?;
        let bags = small_bags(&dir, &image, &info, &messages, &bag)?;
        let model = tiny_model(&dir)?;
        Ok(Self {
            estimator,
            image,
            info,
            tf,
            hands,
            dir,
            bags,
            model,
        })
    }
}

/// Two small bags (plain and bz2 chunks) with one message of every type the product reads.
fn small_bags(
    dir: &Path,
    image: &Image,
    info: &CameraInfo,
    messages: &[ros_bridge::bag::BagMessage],
    demo: &Path,
) -> Result<Vec<Vec<u8>>> {
    let small = Image {
        height: 4,
        width: 4,
        step: 8,
        data: image.data[..32].to_vec(),
        ..image.clone()
    };
    let truth = messages
        .iter()
        .find(|m| m.tp == "hand_orientation_msgs/HandOrientationArray")
        .context("demo bag without ground truth")?
        .decode::<HandOrientationArray>(demo)?;
    let tf = messages
        .iter()
        .find(|m| m.topic == "/tf")
        .context("demo bag without tf")?
        .decode::<TFMessage>(demo)?;
    let mut out = Vec::new();
    for compress in [false, true] {
        let path = dir.join(format!("small_{compress}.bag"));
        let mut w = BagWriter::create(&path, compress)?;
        w.write("/camera/depth/camera_info", 1, info)?;
        w.write("/camera/depth/image_raw", 2, &small)?;
        w.write("/tf", 3, &tf)?;
        w.write("/hand_orientation_sim/ground_truth", 4, &truth)?;
        w.finish()?;
        out.push(std::fs::read(&path)?);
    }
    Ok(out)
}

/// A small localization network's files (weights, metadata).
fn tiny_model(dir: &Path) -> Result<[Vec<u8>; 2]> {
    tch::manual_seed(1);
    let mut meta = ModelMeta::new(Stage::Localization, None, Preprocess::default(), true);
    meta.conv_channels = vec![2, 2];
    meta.conv_kernels = vec![3, 3];
    meta.fc_width = 4;
    let path = dir.join("tiny.ot");
    StageNet::new(meta).save(&path)?;
    Ok([
        std::fs::read(&path)?,
        std::fs::read(path.with_extension("json"))?,
    ])
}

/// What one case did.
type Outcome = String;

fn variant<E: std::fmt::Debug>(e: &E) -> String {
    let d = format!("{e:?}");
    d.split(|c: char| !c.is_alphanumeric() && c != '_')
        .next()
        .unwrap_or_default()
        .to_string()
}

fn frame_outcome(r: Result<ros_bridge::processor::FrameOutput, FrameError>) -> Outcome {
    match r {
        Ok(out) => {
            let mut o = format!("answered {} hand(s)", out.array.hands.len().min(4));
            if let Some(s) = out.skipped.first() {
                o += &format!(", skipped {:?}", s.kind);
            }
            o
        }
        Err(e) => format!("FrameError::{} ({})", variant(&e), e.kind()),
    }
}

fn mutate_bytes(rng: &mut Rng, bytes: &mut Vec<u8>) {
    match rng.below(5) {
        0 => {
            let at = rng.below(bytes.len() as u64 + 1) as usize;
            bytes.truncate(at);
        }
        1 => {
            for _ in 0..1 + rng.below(8) {
                if bytes.is_empty() {
                    break;
                }
                let at = rng.below(bytes.len() as u64) as usize;
                bytes[at] ^= 1 << rng.below(8);
            }
        }
        2 => {
            // a length field gone wild: 4 bytes anywhere
            if bytes.len() >= 4 {
                let at = rng.below(bytes.len() as u64 - 3) as usize;
                let v = rng.wild_u32(1000).to_le_bytes();
                bytes[at..at + 4].copy_from_slice(&v);
            }
        }
        3 => {
            // a range copied over another (records reordered or duplicated)
            if bytes.len() > 16 {
                let n = bytes.len() as u64;
                let (a, b) = (rng.below(n) as usize, rng.below(n) as usize);
                let len = (rng.below(4096) as usize).min(bytes.len() - a.max(b));
                let chunk = bytes[a..a + len].to_vec();
                bytes[b..b + len].copy_from_slice(&chunk);
            }
        }
        _ => {
            let at = rng.below(bytes.len() as u64 + 1) as usize;
            let extra: Vec<u8> = (0..rng.below(64)).map(|_| rng.next() as u8).collect();
            bytes.splice(at..at, extra);
        }
    }
}

fn image_case(rng: &mut Rng, fx: &Fixture, processor: &mut FrameProcessor) -> Outcome {
    let mut image = fx.image.clone();
    const ENCODINGS: [&str; 12] = [
        "16UC1",
        "32FC1",
        "mono16",
        "mono8",
        "rgb8",
        "8UC1",
        "16SC1",
        "64FC1",
        "32FC3",
        "",
        "16uc1",
        "bayer_rggb8",
    ];
    if rng.chance(0.5) {
        image.encoding = rng.pick(&ENCODINGS).to_string();
    }
    if rng.chance(0.4) {
        image.width = rng.wild_u32(640);
    }
    if rng.chance(0.4) {
        image.height = rng.wild_u32(480);
    }
    if rng.chance(0.4) {
        image.step = rng.wild_u32(1280);
    }
    if rng.chance(0.2) {
        image.is_bigendian = rng.next() as u8 % 3;
    }
    match rng.below(4) {
        0 => {
            let at = rng.below(image.data.len() as u64 + 1) as usize;
            image.data.truncate(at);
        }
        1 => {
            // random values, NaN and infinite floats among them
            for _ in 0..rng.below(2000) {
                let at = rng.below(image.data.len() as u64) as usize;
                image.data[at] = rng.next() as u8;
            }
        }
        2 if rng.chance(0.5) => image.data.extend((0..rng.below(5000)).map(|_| 0xff)),
        _ => {}
    }
    frame_outcome(processor.process(
        &fx.estimator,
        &image,
        Some(&fx.info),
        &fx.tf,
        Instant::now(),
    ))
}

fn camera_info_case(rng: &mut Rng, fx: &Fixture, processor: &mut FrameProcessor) -> Outcome {
    let mut info = fx.info.clone();
    for k in 0..9 {
        if rng.chance(0.15) {
            info.K[k] = rng.wild(600.0);
        }
    }
    for k in 0..12 {
        if rng.chance(0.1) {
            info.P[k] = rng.wild(600.0);
        }
    }
    if rng.chance(0.2) {
        info.D = (0..rng.below(20)).map(|_| rng.wild(1.0)).collect();
    }
    if rng.chance(0.2) {
        info.distortion_model = rng
            .pick(&["", "equidistant", "rational_polynomial", "x"])
            .to_string();
    }
    if rng.chance(0.2) {
        info.width = rng.wild_u32(640);
    }
    if rng.chance(0.2) {
        info.height = rng.wild_u32(480);
    }
    if rng.chance(0.1) {
        info.header.frame_id = rng
            .pick(&["", "other_frame", "/camera_depth_optical_frame"])
            .to_string();
    }
    frame_outcome(processor.process(
        &fx.estimator,
        &fx.image,
        Some(&info),
        &fx.tf,
        Instant::now(),
    ))
}

fn wild_transform(rng: &mut Rng) -> Transform {
    let q = if rng.chance(0.5) {
        UnitQuaternion::from_quaternion(Quaternion::new(
            rng.unit() - 0.5,
            rng.unit() - 0.5,
            rng.unit() - 0.5,
            rng.unit() - 0.5,
        ))
        .into_inner()
    } else {
        Quaternion::new(rng.wild(1.0), rng.wild(1.0), rng.wild(1.0), rng.wild(1.0))
    };
    Transform {
        translation: Vector3 {
            x: rng.wild(2.0),
            y: rng.wild(2.0),
            z: rng.wild(2.0),
        },
        rotation: ros_bridge::msg::geometry_msgs::Quaternion {
            x: q.i,
            y: q.j,
            z: q.k,
            w: q.w,
        },
    }
}

fn tf_case(
    rng: &mut Rng,
    case: usize,
    fx: &Fixture,
    tf: &mut TfBuffer,
    processor: &mut FrameProcessor,
) -> Outcome {
    let stamp = nanos(&fx.image.header.stamp);
    let names = [
        "left_hand_1",
        "right_hand_1",
        "left_hand_2",
        TRACKER_FRAME,
        OPTICAL_FRAME,
        "camera_link",
        "",
        "/left_hand_1",
    ];
    let mut transforms = Vec::new();
    for _ in 0..1 + rng.below(4) {
        // a new name each case (10^5 distinct frames), or one the tracker uses
        let child = if rng.chance(0.5) {
            format!("frame_{case}_{}", rng.below(4))
        } else {
            rng.pick(&names).to_string()
        };
        let parent = match rng.below(4) {
            0 => child.clone(), // a frame its own parent
            1 => format!("frame_{}_{}", case.saturating_sub(1), rng.below(4)),
            _ => rng.pick(&names).to_string(),
        };
        let t = match rng.below(6) {
            0 => 0,
            1 => i64::MAX,
            2 => -1_000_000_000,
            3 => stamp - rng.below(100_000_000_000) as i64, // a jump back
            _ => stamp + rng.below(200_000_000) as i64,
        };
        // names of any length up to 300 KB (refused beyond MAX_FRAME_ID_BYTES)
        let (child, parent) = if rng.chance(0.05) {
            let long = "n".repeat(rng.below(300_000) as usize);
            if rng.chance(0.5) {
                (format!("{child}{long}"), parent)
            } else {
                (child, format!("{parent}{long}"))
            }
        } else {
            (child, parent)
        };
        // stamp density: a burst of transforms of one link nanoseconds apart
        if rng.chance(0.02) {
            let burst = rng.below(5_000);
            for k in 0..burst {
                transforms.push(TransformStamped {
                    header: Header {
                        seq: 0,
                        stamp: ros_time(t.saturating_add(k as i64)),
                        frame_id: parent.clone(),
                    },
                    child_frame_id: child.clone(),
                    transform: wild_transform(rng),
                });
            }
        }
        transforms.push(TransformStamped {
            header: Header {
                seq: 0,
                stamp: ros_time(t),
                frame_id: parent,
            },
            child_frame_id: child,
            transform: wild_transform(rng),
        });
    }
    tf.insert_all(&TFMessage { transforms }, rng.chance(0.1));
    let source = names[rng.below(names.len() as u64) as usize];
    let lookup = tf.lookup(
        OPTICAL_FRAME,
        source,
        stamp + rng.below(1_000_000_000) as i64 - 500_000_000,
        0.1,
    );
    let mut o = match lookup {
        Ok(_) => "lookup ok".to_string(),
        Err(e) => format!("LookupError::{}", variant(&e)),
    };
    if tf.len() > MAX_LINKS || tf.samples() > MAX_SAMPLES {
        return format!(
            "UNBOUNDED tf buffer: {} links, {} samples",
            tf.len(),
            tf.samples()
        );
    }
    // the whole frame with this buffer, every tenth case (it runs the networks)
    if case % 10 == 0 {
        o = frame_outcome(processor.process(
            &fx.estimator,
            &fx.image,
            Some(&fx.info),
            tf,
            Instant::now(),
        ));
    }
    o
}

fn hands_case(rng: &mut Rng, fx: &Fixture) -> Outcome {
    let Ok((depth, camera)) = FrameProcessor::frame_inputs(&fx.image, Some(&fx.info)) else {
        return "fixture frame refused".into();
    };
    let guesses: Vec<HandGuess> = (0..1 + rng.below(3))
        .map(|_| {
            let near = *rng.pick(&fx.hands);
            let p = match rng.below(4) {
                0 => Point3::new(rng.wild(1.0), rng.wild(1.0), rng.wild(3.0)),
                1 => Point3::new(near.x, near.y, -near.z), // behind the camera
                2 => near + nalgebra::Vector3::new(rng.wild(0.2), rng.wild(0.2), rng.wild(0.5)),
                _ => near + nalgebra::Vector3::new(rng.unit() - 0.5, rng.unit() - 0.5, 0.0) * 0.2,
            };
            HandGuess {
                side: if rng.chance(0.5) {
                    Side::Left
                } else {
                    Side::Right
                },
                position_in_camera: p,
            }
        })
        .collect();
    let results = fx.estimator.estimate(&depth.view(), &camera, &guesses);
    match &results[0] {
        Ok(e)
            if e.heads
                .iter()
                .all(|h| h.camera_from_hand.matrix().iter().all(|v| v.is_finite())) =>
        {
            "estimated".into()
        }
        Ok(_) => "NON-FINITE estimate".into(),
        Err(estimator_core::pipeline::EstimateError::Input(i)) => {
            format!("EstimateError::Input ({})", i.kind())
        }
        Err(e) => format!("EstimateError::{}", variant(e)),
    }
}

fn bag_case(rng: &mut Rng, case: usize, fx: &Fixture) -> Outcome {
    let mut bytes = fx.bags[case % fx.bags.len()].clone();
    for _ in 0..1 + rng.below(3) {
        mutate_bytes(rng, &mut bytes);
    }
    let path = fx.dir.join("case.bag");
    if let Err(e) = std::fs::write(&path, &bytes) {
        return format!("could not write the case: {e}");
    }
    match read_messages(&path) {
        Err(e) => format!("BagError::{}", variant(&e)),
        Ok(messages) => {
            let mut decoded = 0;
            let mut failed = 0;
            for m in &messages {
                let ok = match m.tp.as_str() {
                    "sensor_msgs/Image" => m.decode::<Image>(&path).is_ok(),
                    "sensor_msgs/CameraInfo" => m.decode::<CameraInfo>(&path).is_ok(),
                    "tf2_msgs/TFMessage" => m.decode::<TFMessage>(&path).is_ok(),
                    "hand_orientation_msgs/HandOrientationArray" => {
                        m.decode::<HandOrientationArray>(&path).is_ok()
                    }
                    _ => false,
                };
                if ok {
                    decoded += 1;
                } else {
                    failed += 1;
                }
            }
            format!(
                "read: {} decoded, {} refused",
                decoded.min(4),
                failed.min(4)
            )
        }
    }
}

fn model_case(rng: &mut Rng, fx: &Fixture) -> Outcome {
    let which = rng.below(2) as usize;
    let mut files = fx.model.clone();
    mutate_bytes(rng, &mut files[which]);
    let path = fx.dir.join("case.ot");
    let paths = [path.clone(), path.with_extension("json")];
    for p in &paths {
        let _ = std::fs::remove_file(p).or_else(|_| std::fs::remove_dir(p));
    }
    if std::fs::write(&paths[0], &files[0]).is_err()
        || std::fs::write(&paths[1], &files[1]).is_err()
    {
        return "could not write the case".into();
    }
    // special files: one of the two a link to a device, a FIFO or a directory
    if rng.chance(0.05) {
        let p = &paths[rng.below(2) as usize];
        let _ = std::fs::remove_file(p);
        let made = match rng.below(4) {
            0 => std::os::unix::fs::symlink("/dev/zero", p).is_ok(),
            1 => std::os::unix::fs::symlink("/dev/urandom", p).is_ok(),
            2 => std::fs::create_dir(p).is_ok(),
            _ => std::process::Command::new("mkfifo")
                .arg(p)
                .status()
                .is_ok_and(|s| s.success()),
        };
        if !made {
            return "could not make the special file".into();
        }
    }
    match StageNet::load(&path, Stage::Localization, None) {
        Err(e) => format!("ModelError::{}", variant(&e)),
        Ok(net) => match net.infer(&vec![0.5; CROP_LEN]) {
            Ok(v) if v.iter().all(|x| x.is_finite()) => "loaded, finite outputs".into(),
            Ok(_) => "loaded, non-finite outputs".into(),
            Err(e) => format!("loaded; ModelError::{} on inference", variant(&e)),
        },
    }
}

/// Keeps the files of a failing bag or model case (`case.*`) beside the run's folder, named
/// after the case, and says where.
fn keep_inputs(dir: &Path, class: &str, case: usize) {
    let kept = dir.with_file_name("ho_fuzz_failures");
    let _ = std::fs::create_dir_all(&kept);
    for ext in ["bag", "ot", "json"] {
        let from = dir.join(format!("case.{ext}"));
        if from.exists() && matches!(class, "bag" | "model") {
            let to = kept.join(format!("{class}_{case}.{ext}"));
            if std::fs::copy(&from, &to).is_ok() {
                eprintln!("fuzz: kept {}", to.display());
            }
        }
    }
}

fn rss_mb() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb / 1024.0)
}

pub fn run(args: &Args) -> Result<()> {
    let classes: Vec<&str> = if args.classes == "all" {
        CLASSES.to_vec()
    } else {
        args.classes.split(',').map(str::trim).collect()
    };
    for c in &classes {
        if !CLASSES.contains(c) {
            bail!("--classes: unknown class {c:?} (of {CLASSES:?})");
        }
    }
    let models = args
        .models
        .clone()
        .unwrap_or_else(ros_bridge::shipped_models_dir);
    let dir = std::env::temp_dir().join(format!("ho_fuzz_{}", std::process::id()));
    let fx = Fixture::new(&models, dir.clone())?;
    // panics are counted, not printed case by case
    let default_hook = std::panic::take_hook();
    std::panic::set_hook(Box::new(|_| {}));

    // the watchdog: a case 20× over the limit is a hang
    let started_ms = Arc::new(AtomicU64::new(u64::MAX));
    let current = Arc::new(std::sync::Mutex::new(String::new()));
    let clock = Instant::now();
    {
        let (started_ms, current) = (Arc::clone(&started_ms), Arc::clone(&current));
        let limit = (args.case_limit_ms * 20.0) as u64;
        std::thread::spawn(move || loop {
            std::thread::sleep(Duration::from_millis(200));
            let s = started_ms.load(Ordering::Relaxed);
            let now = clock.elapsed().as_millis() as u64;
            if s != u64::MAX && now.saturating_sub(s) > limit {
                let case = current.lock().map(|c| c.clone()).unwrap_or_default();
                eprintln!("fuzz: HANG: {case} has run {} ms", now - s);
                std::process::exit(3);
            }
        });
    }

    let mut report = serde_json::Map::new();
    let mut failures = 0usize;
    for class in &classes {
        let mut rng =
            Rng(args.seed ^ (CLASSES.iter().position(|c| c == class).unwrap_or(0) as u64) << 56);
        let mut processor = FrameProcessor::new(ProcessorConfig::default())?;
        let mut tf = fx.tf.clone();
        let mut outcomes: BTreeMap<String, usize> = BTreeMap::new();
        let (mut panics, mut slow, mut max_ms, mut total_ms) = (0usize, 0usize, 0f64, 0f64);
        let rss_start = rss_mb();
        let class_started = Instant::now();
        for case in 0..args.cases {
            if let Ok(mut c) = current.lock() {
                *c = format!("{class} case {case} (seed {})", args.seed);
            }
            started_ms.store(clock.elapsed().as_millis() as u64, Ordering::Relaxed);
            let t = Instant::now();
            let result = catch_unwind(AssertUnwindSafe(|| match *class {
                "image" => image_case(&mut rng, &fx, &mut processor),
                "camera_info" => camera_info_case(&mut rng, &fx, &mut processor),
                "tf" => tf_case(&mut rng, case, &fx, &mut tf, &mut processor),
                "hands" => hands_case(&mut rng, &fx),
                "bag" => bag_case(&mut rng, case, &fx),
                _ => model_case(&mut rng, &fx),
            }));
            let ms = t.elapsed().as_secs_f64() * 1e3;
            started_ms.store(u64::MAX, Ordering::Relaxed);
            max_ms = max_ms.max(ms);
            total_ms += ms;
            let outcome = match result {
                Ok(o) => o,
                Err(_) => {
                    panics += 1;
                    eprintln!("fuzz: PANIC in {class} case {case} (seed {})", args.seed);
                    "PANIC".into()
                }
            };
            if ms > args.case_limit_ms {
                slow += 1;
                eprintln!("fuzz: SLOW {class} case {case}: {ms:.0} ms ({outcome})");
                keep_inputs(&fx.dir, class, case);
            }
            if outcome.starts_with("UNBOUNDED") || outcome.starts_with("NON-FINITE") {
                failures += 1;
                eprintln!("fuzz: {class} case {case}: {outcome}");
            }
            *outcomes.entry(outcome).or_default() += 1;
        }
        failures += panics + slow;
        let wall_s = class_started.elapsed().as_secs_f64();
        println!(
            "{class:12} {} cases in {wall_s:.0} s: {panics} panics, {slow} over {} ms (slowest {max_ms:.0} ms); RSS {:.0} -> {:.0} MB",
            args.cases,
            args.case_limit_ms,
            rss_start.unwrap_or(f64::NAN),
            rss_mb().unwrap_or(f64::NAN)
        );
        for (o, n) in &outcomes {
            println!("    {n:8}  {o}");
        }
        report.insert(
            class.to_string(),
            json!({
                "cases": args.cases, "panics": panics, "over_limit": slow, "max_ms": max_ms,
                "mean_ms": total_ms / args.cases.max(1) as f64, "wall_s": wall_s,
                "rss_mb_start": rss_start, "rss_mb_end": rss_mb(), "outcomes": outcomes,
                "tf_links_at_end": (*class == "tf").then(|| tf.len()),
            }),
        );
    }
    std::panic::set_hook(default_hook);
    let _ = std::fs::remove_dir_all(&dir);
    let summary = json!({
        "command": crate::command_line(),
        "seed": args.seed,
        "case_limit_ms": args.case_limit_ms,
        "failures": failures,
        "classes": report,
    });
    if let Some(path) = &args.json {
        if let Some(d) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(d)?;
        }
        std::fs::write(path, serde_json::to_string_pretty(&summary)? + "\n")?;
    }
    if failures > 0 {
        bail!("{failures} failing cases (panics, cases over the limit, unbounded state)");
    }
    println!("no panics, hangs or aborts");
    Ok(())
}
