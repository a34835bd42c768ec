//! `hand_orientation eval-sensors`: the default pipeline end to end on held-out scenes of every
//! depth-camera profile, per distance bin (the scenes training draws, one profile at a time).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args as ClapArgs;
use serde::Serialize;

use estimator_core::model::Head;
use estimator_core::pipeline::{
    variant_model_file, CameraFamily, CameraKind, EstimatorSettings, DEFAULT_HEADS,
    DEFAULT_PUBLISHED,
};
use hand_synth::{HandModel, SampleConfig, SceneConfig, SensorProfile};

use crate::confidence::ConfidenceFigures;
use crate::eval::eval_end_to_end;
use crate::tail::{TailBreakdown, TailKind};

#[derive(Debug, Clone, ClapArgs)]
pub struct Args {
    #[arg(long, default_value = "models")]
    pub models: PathBuf,
    #[arg(long)]
    pub json: PathBuf,
    /// Write the Markdown table here.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Hands per profile and distance bin.
    #[arg(long, default_value_t = 300)]
    pub samples: usize,
    /// Held-out seed (training seeds are < 1000; the report's is 1 000 000, validation 3 000 000).
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    /// Only these profiles (comma-separated; default every one).
    #[arg(long, value_delimiter = ',')]
    pub sensors: Option<Vec<SensorProfile>>,
    /// Which profiles go through the model folder's variants for a camera family, where it has
    /// them: auto (by their image size, as the product does), stereo or tof (every profile
    /// through that family's) or other (none: the one model everywhere).
    #[arg(long, default_value = "auto")]
    pub camera_kind: CameraKind,
    /// Fit the published confidence's calibration to this run's hands and write it here
    /// (`models/confidence.json`; on the validation seed).
    #[arg(long)]
    pub fit_confidence: Option<PathBuf>,
    /// Whether the depth check bends its hand's fingers to the voted joints (default: as the
    /// product does).
    #[arg(long)]
    pub check_bent: Option<bool>,
}

/// The distance bins of the sensor table (m): near (wrist, head and tabletop cameras), the
/// range the product was made for, far; and beyond 2.5 m, where stereo noise grows fastest.
pub const BINS: [(&str, f64, f64); 4] = [
    ("0.3-0.8", 0.3, 0.8),
    ("0.8-3.5", 0.8, 3.5),
    ("3.5-4.5", 3.5, 4.5),
    ("beyond 2.5", 2.5, 4.5),
];

#[derive(Debug, Clone, Serialize)]
pub struct Row {
    pub sensor: SensorProfile,
    pub bin: String,
    /// The bin within the profile's range (m).
    pub distance_m: (f64, f64),
    pub samples: usize,
    pub failed_pct: f64,
    pub mean_deg: f64,
    pub median_deg: f64,
    /// The published centre (the dense head's voted centre), mean error in px.
    pub center_mean_px: Option<f64>,
    /// The camera family whose variant the profile's frames went through (`stereo`, `tof`),
    /// if any (`CameraKind::Auto`: by the profile's image size).
    pub variant: Option<&'static str>,
    /// The large errors by kind ([`crate::tail`]).
    pub tail: Option<TailBreakdown>,
}

#[derive(Debug, Clone, Serialize)]
pub struct SensorEvaluation {
    pub command: String,
    pub models: String,
    pub seed: u64,
    pub published: String,
    pub rows: Vec<Row>,
    /// The calibrated confidence on this run's hands, where a calibration was loaded or fitted.
    pub confidence: Option<ConfidenceFigures>,
}

/// The bin's part of the profile's range, if the profile measures there.
fn within(profile: SensorProfile, lo: f64, hi: f64) -> Option<(f64, f64)> {
    let (a, b) = profile.hand_range_m();
    let (lo, hi) = (lo.max(a), hi.min(b));
    (hi - lo > 0.05).then_some((lo, hi))
}

pub fn run(args: &Args) -> Result<SensorEvaluation> {
    let model = HandModel::embedded()?;
    let settings = EstimatorSettings {
        models: args.models.clone(),
        camera_kind: args.camera_kind,
        ..EstimatorSettings::with_heads(None, DEFAULT_HEADS)?
    };
    let mut estimator = settings.build()?;
    if let Some(bent) = args.check_bent {
        estimator.set_check_bent(bent);
    }
    let published = settings.published.clone();
    let sensors = args
        .sensors
        .clone()
        .unwrap_or_else(|| SensorProfile::ALL.to_vec());
    let mut rows = Vec::new();
    // every checked hand of the disjoint bins (not "beyond 2.5", which repeats others' range)
    let mut checked = Vec::new();
    for (k, &sensor) in sensors.iter().enumerate() {
        let variant = estimator
            .variants_serving(&sensor.camera())
            .map(CameraFamily::suffix);
        for (b, &(name, lo, hi)) in BINS.iter().enumerate() {
            let Some(range) = within(sensor, lo, hi) else {
                continue;
            };
            let base = SampleConfig {
                scene: SceneConfig::for_sensor(sensor, range, false),
                ..SampleConfig::default()
            };
            // each profile and bin its own scenes, the same for every model folder
            let seed = args.seed + 10_000 * (1 + sensor as u64) + 100 * b as u64;
            let e = eval_end_to_end(&estimator, &published, &base, seed, args.samples, &model)?;
            if hi <= 3.5 || lo >= 3.5 {
                checked.extend_from_slice(&e.checked);
            }
            let head = e
                .heads
                .get(DEFAULT_PUBLISHED)
                .context("the default head's row")?;
            rows.push(Row {
                sensor,
                bin: name.to_string(),
                distance_m: range,
                samples: e.samples,
                failed_pct: e.failed_pct,
                mean_deg: head.summary.mean_deg,
                median_deg: head.summary.median_deg,
                center_mean_px: e.dense_voted_center.as_ref().map(|c| c.mean_px),
                variant,
                tail: e.tail.clone(),
            });
            let r = rows.last().context("a row")?;
            println!(
                "{sensor:>10} {name:>10} ({:.2}–{:.2} m): {:5.1}° mean, {:5.1}° median, centre {:.2} px, {:.1} % failed  [{}/{}]",
                range.0,
                range.1,
                r.mean_deg,
                r.median_deg,
                r.center_mean_px.unwrap_or(f64::NAN),
                r.failed_pct,
                k + 1,
                sensors.len()
            );
        }
    }
    let calibration = match &args.fit_confidence {
        Some(path) => Some(crate::confidence::fit_and_write(&checked, path)?),
        None => estimator.calibration().copied(),
    };
    let out = SensorEvaluation {
        command: regenerate_command(args),
        models: args.models.display().to_string(),
        seed: args.seed,
        published: DEFAULT_PUBLISHED.to_string(),
        rows,
        confidence: calibration.map(|c| crate::confidence::figures(&c, &checked)),
    };
    std::fs::write(&args.json, serde_json::to_string_pretty(&out)?)
        .with_context(|| format!("writing {}", args.json.display()))?;
    if let Some(report) = &args.report {
        std::fs::write(report, markdown(&out))
            .with_context(|| format!("writing {}", report.display()))?;
    }
    Ok(out)
}

fn regenerate_command(args: &Args) -> String {
    let mut c = format!(
        "hand_orientation eval-sensors --models {} --json {} --samples {} --seed {}",
        args.models.display(),
        args.json.display(),
        args.samples,
        args.seed
    );
    if let Some(r) = &args.report {
        let _ = write!(c, " --report {}", r.display());
    }
    if let Some(s) = &args.sensors {
        let names: Vec<&str> = s.iter().map(|p| p.name()).collect();
        let _ = write!(c, " --sensors {}", names.join(","));
    }
    if args.camera_kind != CameraKind::Auto {
        let _ = write!(c, " --camera-kind {}", args.camera_kind.name());
    }
    if let Some(f) = &args.fit_confidence {
        let _ = write!(c, " --fit-confidence {}", f.display());
    }
    if let Some(b) = args.check_bent {
        let _ = write!(c, " --check-bent {b}");
    }
    c
}

/// The table: a row per profile, per bin the mean (median) error and the published centre.
pub fn markdown(e: &SensorEvaluation) -> String {
    let mut by_sensor: BTreeMap<SensorProfile, BTreeMap<&str, &Row>> = BTreeMap::new();
    for r in &e.rows {
        by_sensor.entry(r.sensor).or_default().insert(&r.bin, r);
    }
    let mut md = String::from("# The default on every camera profile\n\n");
    let _ = writeln!(
        md,
        "End to end with the default (`{}`) on held-out scenes of each profile (seed {}), per \
         distance bin: orientation mean (median) error in degrees, and the published centre's \
         mean error in px. Each bin holds the part of it where the profile's hands lie wholly \
         within the sensor's range (`–`: none; the JSON gives each bin's distances). Each \
         profile's scenes are the training mixture's (docs/synthetic_data.md): its cameras \
         drawn around the nominal one, close views and held objects included; the Kinect row is \
         therefore harder than the report's Kinect scenes (docs/evaluation.md). The targets: ≤ 15° and ≤ 3 px at 0.8–3.5 m, ≤ 15° at \
         0.3–0.8 m, ≤ 20° at 3.5–4.5 m, and ≤ 20° beyond 2.5 m for the stereo cameras.\n\n`{}`\n",
        e.published, e.seed, e.command
    );
    let mut marked = false;
    for family in CameraFamily::ALL {
        if e.rows.iter().any(|r| r.variant == Some(family.suffix())) {
            marked = true;
            let _ = write!(
                md,
                "Rows marked *{} variant* went through the model folder's dense net for the {} \
                 cameras (`{}`), as the product does by default at their image sizes. ",
                family.suffix(),
                family.cameras_in_words(),
                variant_model_file(Head::Dense, family)
            );
        }
    }
    if marked {
        let _ = writeln!(
            md,
            "The others went through the one model for every camera.\n"
        );
    }
    let _ = write!(md, "| profile |");
    for (name, _, _) in BINS {
        let _ = write!(md, " {name} m |");
    }
    let _ = writeln!(md, "\n|---|{}", "---|".repeat(BINS.len()));
    for (sensor, bins) in &by_sensor {
        let variant = bins
            .values()
            .find_map(|r| r.variant)
            .map_or(String::new(), |v| format!(" ({v} variant)"));
        let _ = write!(md, "| {sensor}{variant} |");
        for (name, _, _) in BINS {
            match bins.get(name) {
                Some(r) => {
                    let _ = write!(
                        md,
                        " {:.1}° ({:.1}°), {} px |",
                        r.mean_deg,
                        r.median_deg,
                        r.center_mean_px
                            .map_or("–".to_string(), |c| format!("{c:.2}"))
                    );
                }
                None => md.push_str(" – |"),
            }
        }
        md.push('\n');
    }
    tail_table(&mut md, e);
    if let Some(c) = &e.confidence {
        crate::confidence::markdown(&mut md, c);
    }
    md
}

/// The large errors of every profile and bin by kind ([`crate::tail`]).
fn tail_table(md: &mut String, e: &SensorEvaluation) {
    let _ = writeln!(
        md,
        "\n## The large errors by kind\n\nPer profile and bin, the same hands: the share of hands \
         beyond 45° and the degrees of the mean they make, then each kind's part of those (share \
         of all hands, degrees of the mean), and the share beyond 90°. A far-off hand gets the \
         first kind that applies: *holes* (more than half of the pose crop's centre half without \
         a reading), *off the hand* (the published centre more than 4 cm from the hand's), *side \
         wrong*, *turned over* (the error a turn of more than 120° about an axis within 30° of \
         the fingers: palm taken for back), *about the palm normal* (its axis within 30° of the \
         palm normal), *other*; *no answer* counts 90°. The last two columns are the ceiling \
         of a check of each answer against its depth (render and compare, `cli/src/tail.rs`), \
         with the scene known exactly but for the hand's orientation: of the hands beyond 45°, \
         the share whose true orientation explains the observed depth better than the \
         estimate; of those within 30°, the share whose estimate explains it better than the \
         estimate turned over about its fingers; in brackets the same with the articulation \
         unknown (every hypothesis rendered as the flat, open hand).\n"
    );
    let kinds: Vec<TailKind> = TailKind::ALL
        .into_iter()
        .filter(|k| {
            e.rows.iter().any(|r| {
                r.tail
                    .as_ref()
                    .and_then(|t| t.beyond.get("45"))
                    .is_some_and(|b| b.kinds.get(k.name()).is_some_and(|p| p.0 > 0.0))
            })
        })
        .collect();
    let _ = write!(md, "| profile | bin | mean | beyond 45° |");
    for k in &kinds {
        let _ = write!(md, " {} |", k.name());
    }
    let _ = writeln!(
        md,
        " beyond 90° | check: truth wins beyond 45° | check: estimate wins within 30° |\n|---|---|---|---|{}---|---|---|",
        "---|".repeat(kinds.len())
    );
    for r in &e.rows {
        let Some(t) = &r.tail else { continue };
        let (Some(b45), Some(b90)) = (t.beyond.get("45"), t.beyond.get("90")) else {
            continue;
        };
        let _ = write!(
            md,
            "| {} | {} m | {:.1}° | {:.1} % ({:.1}°) |",
            r.sensor, r.bin, t.mean_deg, b45.pct, b45.share_deg
        );
        for k in &kinds {
            let (pct, deg) = b45.kinds.get(k.name()).copied().unwrap_or_default();
            let _ = write!(md, " {pct:.1} % ({deg:.1}°) |");
        }
        let pct = |p: Option<f64>| p.map_or("–".to_string(), |p| format!("{p:.1} %"));
        let pct2 = |a, b| format!("{} ({})", pct(a), pct(b));
        let _ = writeln!(
            md,
            " {:.1} % ({:.1}°) | {} | {} |",
            b90.pct,
            b90.share_deg,
            pct2(
                b45.check_prefers_truth_pct,
                b45.flat_check_prefers_truth_pct
            ),
            pct2(t.check_keeps_good_pct, t.flat_check_keeps_good_pct)
        );
    }
}
