//! What the depth check costs in `bench`: the headline frames without it, and with its hand
//! open and with its fingers bent to the voted joints, each in the same run.

use anyhow::Result;
use estimator_core::pipeline::{EstimatorSettings, Published};
use serde_json::{json, Value};

use crate::bench::{run_config, summary, Frames};
use crate::stats::mean_of as mean;

/// The headline (4 hands) with the depth check off, in the same run: what the check costs.
pub(crate) fn without(
    setup: &EstimatorSettings,
    head: &Published,
    frames: &Frames,
    repeat: usize,
    threads: i32,
) -> Result<Value> {
    let mut estimator = setup.build()?;
    estimator.set_check(false)?;
    let s = summary(&run_config(&estimator, head, frames, 4, repeat)?);
    eprintln!(
        "threads {threads}, 4 hands, without the depth check: p50 {:.2} ms",
        s["latency_ms"]["p50"].as_f64().unwrap_or(f64::NAN)
    );
    Ok(s)
}

/// The depth check's time in a frame of 4 hands (ms, the stage's mean) with its hand open and
/// with its fingers bent to the voted joints, in the same run.
pub(crate) fn by_hand(
    setup: &EstimatorSettings,
    head: &Published,
    frames: &Frames,
    repeat: usize,
) -> Result<Value> {
    let mut out = serde_json::Map::new();
    for (name, bent) in [("open", false), ("bent", true)] {
        let mut estimator = setup.build()?;
        estimator.set_check_bent(bent);
        let run = run_config(&estimator, head, frames, 4, repeat)?;
        let ms = mean(run.times.iter().map(|t| t.estimate.check_ms));
        eprintln!("4 hands, the depth check's hand {name}: {ms:.3} ms");
        out.insert(name.into(), json!(ms));
    }
    Ok(Value::Object(out))
}
