//! The published confidence against the error: its calibration (fitted on the validation seed,
//! `eval-sensors --fit-confidence`), its reliability (how often a hand given probability p is
//! within the calibration's angle) and what keeping only the confident hands buys (risk against
//! coverage).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::{Context, Result};
use estimator_core::pipeline::Calibration;
use serde::Serialize;

/// The angle the calibration is the probability of being within (degrees).
pub const WITHIN_DEG: f64 = 30.0;
/// An answer beyond this is a large error (degrees).
const FAR_DEG: f64 = 45.0;
/// The thresholds of the risk–coverage table.
pub const THRESHOLDS: [f64; 4] = [0.3, 0.5, 0.7, 0.9];
/// Bins of the reliability table.
const BINS: usize = 10;

/// One hand: its vote confidence, the depth check's margin (m) and its error (degrees).
pub type Point = (f64, f64, f64);

/// Fits the calibration to `points` and writes it to `path` (JSON: the weights only; the
/// command that made it is in docs/evaluation_sensors.md and models/SELECTION.md).
pub fn fit_and_write(points: &[Point], path: &Path) -> Result<Calibration> {
    let hands: Vec<(f64, f64, bool)> = points
        .iter()
        .map(|&(v, m, e)| (v, m, e <= WITHIN_DEG))
        .collect();
    let c = Calibration::fit(WITHIN_DEG, &hands)
        .context("too few hands, or all on one side of the angle, to fit the confidence")?;
    std::fs::write(path, serde_json::to_string_pretty(&c)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(c)
}

/// The calibrated probability of a point.
fn probability(c: &Calibration, &(votes, margin_m, _): &Point) -> f64 {
    c.probability_of(votes, margin_m)
}

/// A bin of the reliability table.
#[derive(Debug, Clone, Serialize)]
pub struct Reliability {
    pub from: f64,
    pub to: f64,
    pub hands: usize,
    pub mean_probability: f64,
    /// The share of its hands within the angle (%).
    pub within_pct: f64,
}

/// Keeping the hands at or above a confidence.
#[derive(Debug, Clone, Serialize)]
pub struct Coverage {
    pub threshold: f64,
    /// The share of hands kept (%).
    pub kept_pct: f64,
    /// Of the kept hands, the share beyond 45° (%).
    pub beyond_45_pct: f64,
}

/// The confidence's figures on one set of hands.
#[derive(Debug, Clone, Serialize)]
pub struct ConfidenceFigures {
    pub calibration: Calibration,
    pub hands: usize,
    /// Of all the hands, the share beyond 45° (%).
    pub beyond_45_pct: f64,
    pub reliability: Vec<Reliability>,
    /// The largest gap between a bin's probability and its share within the angle, over bins of
    /// at least 20 hands (percentage points).
    pub largest_gap_pts: f64,
    pub coverage: Vec<Coverage>,
    /// How well each confidence tells the hands within 30° from those beyond 45° (AUC): the
    /// vote confidence alone, the depth check's margin alone, and the calibrated one.
    pub auc_votes: Option<f64>,
    pub auc_margin: Option<f64>,
    pub auc_calibrated: Option<f64>,
}

/// The figures of `c` on `points`.
pub fn figures(c: &Calibration, points: &[Point]) -> ConfidenceFigures {
    let p: Vec<f64> = points.iter().map(|x| probability(c, x)).collect();
    let n = points.len().max(1) as f64;
    let share = |of: &mut dyn Iterator<Item = bool>| {
        let (yes, all) = of.fold((0usize, 0usize), |(y, a), b| (y + usize::from(b), a + 1));
        100.0 * yes as f64 / all.max(1) as f64
    };
    let reliability: Vec<Reliability> = (0..BINS)
        .map(|b| {
            let (from, to) = (b as f64 / BINS as f64, (b + 1) as f64 / BINS as f64);
            let inside: Vec<usize> = (0..points.len())
                .filter(|&i| p[i] >= from && (p[i] < to || (b + 1 == BINS && p[i] <= to)))
                .collect();
            Reliability {
                from,
                to,
                hands: inside.len(),
                mean_probability: inside.iter().map(|&i| p[i]).sum::<f64>()
                    / inside.len().max(1) as f64,
                within_pct: share(&mut inside.iter().map(|&i| points[i].2 <= c.within_deg)),
            }
        })
        .collect();
    let largest_gap_pts = reliability
        .iter()
        .filter(|r| r.hands >= 20)
        .map(|r| (100.0 * r.mean_probability - r.within_pct).abs())
        .fold(0.0, f64::max);
    let coverage = THRESHOLDS
        .iter()
        .map(|&t| {
            let kept: Vec<usize> = (0..points.len()).filter(|&i| p[i] >= t).collect();
            Coverage {
                threshold: t,
                kept_pct: 100.0 * kept.len() as f64 / n,
                beyond_45_pct: share(&mut kept.iter().map(|&i| points[i].2 > FAR_DEG)),
            }
        })
        .collect();
    let auc_of = |score: &dyn Fn(usize) -> f64| {
        let good: Vec<f64> = (0..points.len())
            .filter(|&i| points[i].2 <= WITHIN_DEG)
            .map(score)
            .collect();
        let far: Vec<f64> = (0..points.len())
            .filter(|&i| points[i].2 > FAR_DEG)
            .map(score)
            .collect();
        auc(&good, &far)
    };
    ConfidenceFigures {
        calibration: *c,
        hands: points.len(),
        beyond_45_pct: share(&mut points.iter().map(|x| x.2 > FAR_DEG)),
        reliability,
        largest_gap_pts,
        coverage,
        auc_votes: auc_of(&|i| points[i].0),
        auc_margin: auc_of(&|i| points[i].1),
        auc_calibrated: auc_of(&|i| p[i]),
    }
}

/// The probability that a draw from `high` scores above one from `low` (ties count half).
pub fn auc(high: &[f64], low: &[f64]) -> Option<f64> {
    if high.is_empty() || low.is_empty() {
        return None;
    }
    let mut all: Vec<(f64, bool)> = high
        .iter()
        .map(|&h| (h, true))
        .chain(low.iter().map(|&l| (l, false)))
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0));
    // mid-ranks over ties
    let (mut rank_sum, mut i) = (0.0, 0);
    while i < all.len() {
        let j = (i..all.len())
            .find(|&j| all[j].0.total_cmp(&all[i].0).is_ne())
            .unwrap_or(all.len());
        let mid = (i + j + 1) as f64 / 2.0;
        rank_sum += mid * all[i..j].iter().filter(|x| x.1).count() as f64;
        i = j;
    }
    let (h, l) = (high.len() as f64, low.len() as f64);
    Some((rank_sum - h * (h + 1.0) / 2.0) / (h * l))
}

/// The report's section on the confidence.
pub fn markdown(md: &mut String, f: &ConfidenceFigures) {
    let c = &f.calibration;
    let _ = writeln!(
        md,
        "\n## The confidence\n\n`confidence` is the probability that the published rotation is \
         within {:.0}° of the truth: a logistic function of the vote confidence and the depth \
         check's margin (how much better the answer explains the depth than its twin turned \
         over about the fingers, in mm within ±10), fitted on the validation seed's hands of \
         every profile (`models/confidence.json`: intercept {:.3}, vote confidence {:.3}, margin \
         {:.3} per mm). Here on this run's {} hands of every profile, 0.3–4.5 m, of which \
         {:.1} % are beyond 45°.\n\nHow well each score tells the hands within 30° from those \
         beyond 45° (AUC): the vote confidence {}, the margin {}, the calibrated confidence \
         {}.\n\n| confidence | hands | mean confidence | within {:.0}° |\n|---|---|---|---|",
        c.within_deg,
        c.intercept,
        c.vote_confidence,
        c.margin_per_mm,
        f.hands,
        f.beyond_45_pct,
        fmt_auc(f.auc_votes),
        fmt_auc(f.auc_margin),
        fmt_auc(f.auc_calibrated),
        c.within_deg
    );
    for r in &f.reliability {
        let _ = writeln!(
            md,
            "| {:.1}–{:.1} | {} | {:.2} | {:.1} % |",
            r.from, r.to, r.hands, r.mean_probability, r.within_pct
        );
    }
    let _ = writeln!(
        md,
        "\nThe largest gap between a bin's mean confidence and its share within {:.0}° (bins of \
         20 hands or more): {:.1} points.\n\n| keep confidence ≥ | hands kept | of them beyond \
         45° |\n|---|---|---|",
        c.within_deg, f.largest_gap_pts
    );
    for k in &f.coverage {
        let _ = writeln!(
            md,
            "| {:.1} | {:.1} % | {:.1} % |",
            k.threshold, k.kept_pct, k.beyond_45_pct
        );
    }
}

fn fmt_auc(a: Option<f64>) -> String {
    a.map_or_else(|| "–".into(), |a| format!("{a:.2}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auc_counts_pairs_in_order_and_ties_as_half() {
        assert_eq!(auc(&[3.0, 4.0], &[1.0, 2.0]), Some(1.0));
        assert_eq!(auc(&[1.0, 2.0], &[3.0, 4.0]), Some(0.0));
        assert_eq!(auc(&[1.0], &[1.0]), Some(0.5));
        assert_eq!(auc(&[2.0, 1.0], &[1.5]), Some(0.5));
        assert_eq!(auc(&[], &[1.0]), None);
    }

    #[test]
    fn a_calibration_that_matches_the_outcomes_is_reliable_and_keeps_the_good_hands() {
        // within 30° exactly when the vote confidence is above 0.5, whatever the margin
        let points: Vec<Point> = (0..400)
            .map(|i| {
                let v = f64::from(i) / 400.0;
                (v, 0.0, if v > 0.5 { 10.0 } else { 60.0 })
            })
            .collect();
        let hands: Vec<(f64, f64, bool)> = points
            .iter()
            .map(|&(v, m, e)| (v, m, e <= WITHIN_DEG))
            .collect();
        let c = Calibration::fit(WITHIN_DEG, &hands).unwrap();
        let f = figures(&c, &points);
        assert_eq!(f.hands, 400);
        assert!(f.auc_calibrated.unwrap() > 0.99, "{f:?}");
        let at_half = &f.coverage[1];
        assert!((at_half.threshold - 0.5).abs() < 1e-12);
        assert!(at_half.beyond_45_pct < 2.0 && (45.0..55.0).contains(&at_half.kept_pct));
        assert_eq!(f.reliability.iter().map(|r| r.hands).sum::<usize>(), 400);
    }
}
