//! How an estimator is set up: the one recipe the node, replay, bench and the Python module
//! follow, so that they cannot drift apart.

use std::path::PathBuf;

use super::*;
use crate::model::{checked_threads, default_threads, set_threads};

/// Why an estimator could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A head name, view count or second-view angle it cannot take.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A thread count out of its range.
    #[error(transparent)]
    Threads(#[from] crate::model::ThreadsError),
    /// A model file missing, damaged or mismatched.
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// Everything an estimator is set up from, with the defaults every entry point shares.
#[derive(Debug, Clone, PartialEq)]
pub struct EstimatorSettings {
    /// The model folder (default [`shipped_models_dir`]).
    pub models: PathBuf,
    /// Whose rotation is published (default [`DEFAULT_PUBLISHED`]); its heads always run.
    pub published: Published,
    /// Heads run beside the published ones, for their disagreement (default none).
    pub extra_heads: Vec<Head>,
    /// libtorch intra-op threads for the process (default [`default_threads`]).
    pub threads: i64,
    /// Test-time in-plane views (default 1; [`Estimator::set_views`]).
    pub views: usize,
    /// With one view, the disagreement beyond which a hand gets the second view (default
    /// [`DEFAULT_SECOND_VIEW_ABOVE_DEG`]; `None`: never).
    pub second_view_above: Option<f64>,
    /// Whether the localization stage refines the given positions (default true).
    pub refine: bool,
    /// Load the whole-frame hand detector (default false).
    pub detector: bool,
    /// The detector's weights (default: `detector.ot` in the model folder).
    pub detector_file: Option<PathBuf>,
    /// Which frames go through the folder's variants for a camera family, where it has them
    /// (default [`CameraKind::Auto`]).
    pub camera_kind: CameraKind,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self {
            models: shipped_models_dir(),
            published: Published::default(),
            extra_heads: Vec::new(),
            threads: default_threads().into(),
            views: 1,
            second_view_above: DEFAULT_SECOND_VIEW_ABOVE_DEG,
            refine: true,
            detector: false,
            detector_file: None,
            camera_kind: CameraKind::Auto,
        }
    }
}

impl EstimatorSettings {
    /// The defaults with the models of `dir`.
    pub fn with_models(dir: impl Into<PathBuf>) -> Self {
        Self {
            models: dir.into(),
            ..Self::default()
        }
    }

    /// The defaults with what is published and the heads beside it given by name (`None`:
    /// [`DEFAULT_PUBLISHED`]; `extra` a [`parse_heads`] list).
    pub fn with_heads(published: Option<&str>, extra: &str) -> Result<Self, ConfigError> {
        let (published, all) = select_heads(published, extra)?;
        let extra_heads = all
            .into_iter()
            .filter(|h| !published.heads().contains(h))
            .collect();
        Ok(Self {
            published,
            extra_heads,
            ..Self::default()
        })
    }

    /// A negative angle for the second view means never (as the node's parameter and the
    /// command line take it).
    pub fn second_view_above_or_never(mut self, degrees: f64) -> Self {
        self.second_view_above = never_if_negative(degrees);
        self
    }

    /// Every head that runs: the published ones, then those beside them.
    pub fn heads(&self) -> Vec<Head> {
        let mut heads = self.published.heads().to_vec();
        for &h in &self.extra_heads {
            if !heads.contains(&h) {
                heads.push(h);
            }
        }
        heads
    }

    /// Checks every setting, sets the process's thread count and loads the models.
    pub fn build(&self) -> Result<Estimator, SetupError> {
        let threads = checked_threads(self.threads)?;
        let mut estimator = Estimator::load(&self.models, &self.heads())?;
        estimator.set_views(self.views)?;
        estimator.set_second_view_above(self.second_view_above)?;
        estimator.set_published(self.published.clone());
        estimator.set_refine(self.refine);
        estimator.set_camera_kind(self.camera_kind);
        if self.detector {
            let path = self
                .detector_file
                .clone()
                .unwrap_or_else(|| self.models.join(crate::detect::DETECTOR_FILE));
            estimator.set_detector(Some(Detector::load(&path)?));
        }
        set_threads(threads);
        Ok(estimator)
    }

    /// What the settings do, for a log line: views, the second view as it runs, refinement and
    /// threads.
    pub fn describe(&self, estimator: &Estimator) -> String {
        let second = match (estimator.second_view_runs_above(), self.second_view_above) {
            (Some(deg), _) => format!("above {deg}°"),
            (None, Some(_)) if self.views == 1 => "never (one published head)".to_string(),
            (None, Some(_)) => "never (several views)".to_string(),
            (None, None) => "never".to_string(),
        };
        let detector = match estimator.detector() {
            Some(d) => format!(", detector at {:.2}", d.threshold),
            None => String::new(),
        };
        let variants: String = CameraFamily::ALL
            .into_iter()
            .filter_map(|family| {
                let heads = estimator.variant_heads(family);
                let names = heads
                    .iter()
                    .map(|h| h.name())
                    .collect::<Vec<_>>()
                    .join(", ");
                let frames = match self.camera_kind {
                    _ if heads.is_empty() => return None,
                    CameraKind::Auto => family.sizes_in_words(),
                    kind if kind == family.kind() => "every frame",
                    _ => return Some(format!(", {} variants not used", family.suffix())),
                };
                Some(format!(
                    ", {} variant of {names} for {frames}",
                    family.suffix()
                ))
            })
            .collect();
        format!(
            "{} view(s), second view {second}, refine {}, {} thread(s){detector}{variants}",
            self.views, self.refine, self.threads
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_parse_their_heads_and_refuse_what_they_cannot_take() {
        let s = EstimatorSettings::with_heads(Some("dense:16+rot6d"), "keypoint,rot6d").unwrap();
        assert_eq!(s.heads(), [Head::Dense, Head::Rot6d, Head::Keypoint]);
        assert_eq!(s.extra_heads, [Head::Keypoint]);
        assert_eq!(
            EstimatorSettings::with_heads(None, "none").unwrap(),
            EstimatorSettings::default()
        );
        assert!(EstimatorSettings::with_heads(Some("nope"), "").is_err());
        assert_eq!(
            EstimatorSettings::default()
                .second_view_above_or_never(-1.0)
                .second_view_above,
            None
        );
        let bad_threads = EstimatorSettings {
            threads: 0,
            ..EstimatorSettings::default()
        };
        assert!(matches!(bad_threads.build(), Err(SetupError::Threads(_))));
        let bad_views = EstimatorSettings {
            views: 0,
            ..EstimatorSettings::default()
        };
        assert!(matches!(bad_views.build(), Err(SetupError::Config(_))));
        let missing = EstimatorSettings {
            models: "/nonexistent".into(),
            ..EstimatorSettings::default()
        };
        assert!(matches!(missing.build(), Err(SetupError::Model(_))));
    }

    #[test]
    fn the_shipped_models_build_with_the_settings_they_were_given() {
        let s = EstimatorSettings {
            views: 2,
            refine: false,
            second_view_above: None,
            ..EstimatorSettings::with_heads(Some("dense:16+rot6d"), "none").unwrap()
        };
        let e = s.build().unwrap();
        assert_eq!(e.views(), 2);
        assert!(!e.refine());
        assert_eq!(e.second_view_above(), None);
        assert!(s.describe(&e).starts_with("2 view(s), second view never"));
        let d = EstimatorSettings::default();
        let e = d.build().unwrap();
        assert_eq!(
            d.describe(&e),
            format!(
                "1 view(s), second view never (one published head), refine true, {} thread(s), \
                 stereo variant of dense for the RealSense D400 image sizes",
                d.threads
            )
        );
    }

    #[test]
    fn a_folders_variants_load_beside_their_head_and_a_damaged_one_is_refused() {
        let dir = std::env::temp_dir().join(format!("ho_variants_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for name in ["localization", "pose_dense"] {
            for ext in ["ot", "json"] {
                let file = format!("{name}.{ext}");
                std::fs::copy(shipped_models_dir().join(&file), dir.join(&file)).unwrap();
            }
        }
        let settings = EstimatorSettings {
            models: dir.clone(),
            threads: 1,
            ..EstimatorSettings::default()
        };
        let e = settings.build().unwrap();
        for family in CameraFamily::ALL {
            assert!(e.variant_heads(family).is_empty());
        }
        for family in CameraFamily::ALL {
            let file = variant_model_file(Head::Dense, family);
            std::fs::copy(dir.join("pose_dense.ot"), dir.join(&file)).unwrap();
            std::fs::copy(
                dir.join("pose_dense.json"),
                dir.join(&file).with_extension("json"),
            )
            .unwrap();
        }
        let e = settings.build().unwrap();
        for family in CameraFamily::ALL {
            assert_eq!(e.variant_heads(family), [Head::Dense]);
        }
        assert_eq!(e.camera_kind(), CameraKind::Auto);
        assert!(
            settings.describe(&e).ends_with(
                "stereo variant of dense for the RealSense D400 image sizes, tof variant of \
                 dense for the Azure Kinect, Femto and Kinect v2 image sizes"
            ),
            "{}",
            settings.describe(&e)
        );
        for (kind, end) in [
            (
                CameraKind::Other,
                "stereo variants not used, tof variants not used",
            ),
            (
                CameraKind::TimeOfFlight,
                "stereo variants not used, tof variant of dense for every frame",
            ),
        ] {
            let s = EstimatorSettings {
                camera_kind: kind,
                ..settings.clone()
            };
            let e = s.build().unwrap();
            assert_eq!(e.camera_kind(), kind);
            assert!(s.describe(&e).ends_with(end), "{}", s.describe(&e));
        }
        std::fs::write(
            dir.join(variant_model_file(Head::Dense, CameraFamily::TimeOfFlight)),
            b"not a model",
        )
        .unwrap();
        let e = settings.build().unwrap_err();
        assert!(matches!(e, SetupError::Model(_)));
        assert!(e.to_string().contains("pose_dense.tof.ot"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
