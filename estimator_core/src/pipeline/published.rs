//! What is published: the heads, their weights, and the heads run beside them.

use super::*;

/// The single shipped head with the lowest end-to-end mean on the validation seed
/// (models/README.md): the one whose joints, centre and confidence the pipeline uses.
pub const JOINTS_HEAD: Head = Head::Dense;

/// What is published when nothing is chosen: the dense head's rotation. It meets the real-time
/// targets, which [`BLEND_PUBLISHED`] misses at twice the network work for a fraction of a
/// degree (models/README.md, "Real time and the default").
pub const DEFAULT_PUBLISHED: &str = "dense";

/// The most accurate choice on the validation seeds: the chordal mean of the dense and rot6d
/// heads' rotations, the dense one weighted sixteen times, with the second view where they
/// disagree ([`DEFAULT_SECOND_VIEW_ABOVE_DEG`]); the dense and rot6d networks both run.
pub const BLEND_PUBLISHED: &str = "dense:16+rot6d";

/// The heads run beside the published ones when nothing is chosen: none. (The holistic heads
/// add nothing to the published rotation and cost a pose network each.)
pub const DEFAULT_HEADS: &str = "none";

/// The largest weight a published head may have.
pub const MAX_HEAD_WEIGHT: f64 = 100.0;

/// The rotation published for a hand: one head's, or the weighted chordal mean
/// ([`crate::geometry::chordal_mean`]) of several heads' rotations, written as their names
/// joined by `+`, each with an optional `:weight` (`"dense:2+rot6d"`: the dense head's
/// rotation weighted twice; no weight is 1). Every head it names is run.
#[derive(Debug, Clone, PartialEq)]
pub struct Published {
    heads: Vec<Head>,
    weights: Vec<f64>,
}

impl Published {
    /// `"dense"`, `"dense+rot6d"`, `"dense:2+rot6d"`, …: distinct head names joined by `+`,
    /// each with an optional weight after a `:` (above 0, at most [`MAX_HEAD_WEIGHT`]).
    pub fn parse(text: &str) -> Result<Self, ConfigError> {
        let bad = || ConfigError::UnknownHead(text.to_string());
        let (mut heads, mut weights) = (Vec::new(), Vec::new());
        for term in text.split('+') {
            let (name, weight) = match term.split_once(':') {
                Some((name, w)) => (name, w.trim().parse::<f64>().map_err(|_| bad())?),
                None => (term, 1.0),
            };
            let head = Head::from_name(name.trim()).ok_or_else(bad)?;
            if heads.contains(&head) || !(weight > 0.0 && weight <= MAX_HEAD_WEIGHT) {
                return Err(bad());
            }
            heads.push(head);
            weights.push(weight);
        }
        Ok(Self { heads, weights })
    }

    /// The unweighted mean of `heads`' rotations (the default's where `heads` is empty).
    pub fn of(heads: &[Head]) -> Self {
        if heads.is_empty() {
            return Self::default();
        }
        Self {
            heads: heads.to_vec(),
            weights: vec![1.0; heads.len()],
        }
    }

    /// One head's rotation.
    pub fn head(head: Head) -> Self {
        Self {
            heads: vec![head],
            weights: vec![1.0],
        }
    }

    /// The heads it combines, at least one.
    pub fn heads(&self) -> &[Head] {
        &self.heads
    }

    /// The weight of `head` in the mean (0 for a head it does not combine).
    pub fn weight(&self, head: Head) -> f64 {
        self.heads
            .iter()
            .position(|&h| h == head)
            .map_or(0.0, |i| self.weights[i])
    }

    /// The names joined by `+`, each with its weight where that is not 1, as
    /// [`Published::parse`] reads them.
    pub fn name(&self) -> String {
        self.heads
            .iter()
            .zip(&self.weights)
            .map(|(h, &w)| {
                if (w - 1.0).abs() < f64::EPSILON {
                    h.name().to_string()
                } else {
                    format!("{}:{w}", h.name())
                }
            })
            .collect::<Vec<_>>()
            .join("+")
    }

    /// The published rotation of an estimate (`None` where one of its heads did not run).
    pub fn rotation(&self, estimate: &HandEstimate) -> Option<Rotation3<f64>> {
        let rotations = self
            .heads
            .iter()
            .map(|&h| estimate.head(h).map(|e| &e.camera_from_hand))
            .collect::<Option<Vec<_>>>()?;
        match rotations.as_slice() {
            [one] => Some(**one),
            many => crate::geometry::chordal_mean(
                many.iter().copied().zip(self.weights.iter().copied()),
            ),
        }
    }
}

impl Default for Published {
    fn default() -> Self {
        Self::parse(DEFAULT_PUBLISHED).unwrap_or_else(|_| unreachable!("shipped head names"))
    }
}

impl std::fmt::Display for Published {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name())
    }
}

/// A setting of the estimator that it cannot take.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ConfigError {
    #[error(
        "unknown head {0:?} (keypoint, quaternion, rot6d, dense; heads joined by + for their \
         mean, each with an optional :weight above 0 and at most {MAX_HEAD_WEIGHT}; all for a \
         list)"
    )]
    UnknownHead(String),
    #[error("views must be 1 to {MAX_VIEWS}, not {0}")]
    Views(usize),
    #[error("the second view's disagreement must be 0 to 180 degrees, not {0}")]
    SecondView(String),
    #[error("unknown camera kind {0:?} ({names})", names = CameraKind::NAMES)]
    UnknownCameraKind(String),
    #[error("min_confidence must be 0 to 1, not {0}")]
    MinConfidence(String),
}

/// Parses a comma-separated list of heads, "all" (the three holistic heads; the dense head
/// runs when named), or "none" / "" (no heads beyond the published ones).
pub fn parse_heads(list: &str) -> Result<Vec<Head>, ConfigError> {
    match list.trim() {
        "all" => return Ok(Head::HOLISTIC.to_vec()),
        "" | "none" => return Ok(Vec::new()),
        _ => {}
    }
    list.split(',')
        .map(|h| Head::from_name(h.trim()).ok_or_else(|| ConfigError::UnknownHead(h.to_string())))
        .collect()
}

/// What is published (`None`: [`DEFAULT_PUBLISHED`]) and the heads to run (a [`parse_heads`]
/// list), the published ones always among them.
pub fn select_heads(
    head: Option<&str>,
    heads: &str,
) -> Result<(Published, Vec<Head>), ConfigError> {
    let published = match head {
        None => Published::default(),
        Some(h) => Published::parse(h)?,
    };
    let mut heads = parse_heads(heads)?;
    for &h in published.heads() {
        if !heads.contains(&h) {
            heads.push(h);
        }
    }
    Ok((published, heads))
}
