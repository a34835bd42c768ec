//! `hand_orientation._native`: the pyo3 adapter over `estimator_core`.
//!
//! Thin on purpose: convert arguments, call the core, convert the result. The Python package
//! in `python/hand_orientation` normalises what users pass (camera objects, CameraInfo, hand
//! guesses, rospy messages) and wraps the results; this module takes plain values.

#![allow(unsafe_code)] // pyo3's macros expand to unsafe FFI glue

mod errors;
mod geometry;
mod sim;
use errors::{frame_failure, CameraError, Error, Failure, InputError, ModelError};
use geometry::{
    camera, geodesic_deg, hand_frame, localization_error, orientation_error_deg, project, rows,
    side, unproject, xyzw, Intrinsics,
};
use hand_synth::SensorProfile;
use sim::{render_people, render_scene};

use std::path::PathBuf;
use std::sync::Mutex;

use estimator_core::detect::DETECTOR_FILE;
use estimator_core::frame::{Detect, FrameInput, FramePath, HandOrigin};
use estimator_core::geometry::Distortion;
use estimator_core::model::{max_threads as core_max_threads, Head};
use estimator_core::pipeline::{
    CameraFamily, CameraKind, Estimator as CoreEstimator, EstimatorSettings, HandEstimate,
    HandGuess, Published, BLEND_PUBLISHED, DEFAULT_HEADS, DEFAULT_PUBLISHED,
    DEFAULT_SECOND_VIEW_ABOVE_DEG,
};
use estimator_core::tracking::{TrackedHand, TrackerSettings};
use estimator_core::{DepthView, PinholeCamera};
use nalgebra::Point3;
use numpy::{PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// The largest depth PNG read (bytes of the file).
const MAX_PNG_BYTES: u64 = 64 << 20;

/// A 16-bit greyscale PNG (a depth frame as drivers and datasets save it, in the sensor's
/// unit) as a 2-D uint16 array. Only a regular file of at most 64 MiB is read, and an image of
/// at most 8192×8192 decoded; anything else is an InputError.
#[pyfunction]
#[allow(clippy::needless_pass_by_value)] // pyo3 extracts arguments as owned values
fn read_depth_png<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray2<u16>>> {
    let fail = |why: String| PyErr::from(Failure::Input(format!("{}: {why}", path.display())));
    let bytes = estimator_core::files::read_bounded(&path, MAX_PNG_BYTES)
        .map_err(|e| fail(e.to_string()))?;
    let (w, h, pixels) = py
        .detach(|| {
            let mut reader = image::ImageReader::with_format(
                std::io::Cursor::new(bytes),
                image::ImageFormat::Png,
            );
            let mut limits = image::Limits::default();
            limits.max_image_width = Some(8192);
            limits.max_image_height = Some(8192);
            limits.max_alloc = Some(256 << 20);
            reader.limits(limits);
            match reader.decode() {
                Ok(image::DynamicImage::ImageLuma16(buf)) => {
                    Ok((buf.width() as usize, buf.height() as usize, buf.into_raw()))
                }
                Ok(other) => Err(format!("a {:?} image, not 16-bit greyscale", other.color())),
                Err(e) => Err(e.to_string()),
            }
        })
        .map_err(fail)?;
    numpy::PyArray1::from_vec(py, pixels).reshape([h, w])
}

/// The libtorch threads an `Estimator` uses unless told (the cores available, at most 2).
#[pyfunction]
fn default_threads() -> i64 {
    i64::from(estimator_core::model::default_threads())
}

/// Which of one frame's detected hands to publish, in order (strongest first): a hand whose
/// estimated centre (m; `None` where its estimate failed) lies within `DISTINCT_HANDS_M` of one
/// kept before it is that hand (`estimator_core::pipeline::distinct_hands`).
#[pyfunction]
fn distinct_hands(centres: Vec<Option<[f64; 3]>>) -> PyResult<Vec<bool>> {
    if centres.len() > MAX_DISTINCT {
        return Err(InputError::new_err(format!(
            "{} centres: at most {MAX_DISTINCT}",
            centres.len()
        )));
    }
    let centres: Vec<Option<Point3<f64>>> =
        centres.into_iter().map(|c| c.map(Point3::from)).collect();
    let droppable = vec![true; centres.len()];
    Ok(estimator_core::pipeline::distinct_hands(
        &centres,
        &droppable,
        estimator_core::pipeline::DISTINCT_HANDS_M,
    ))
}

/// The most centres [`distinct_hands`] takes (its work grows with their square).
const MAX_DISTINCT: usize = 4096;

/// The most libtorch threads an `Estimator` accepts (4 per core available).
#[pyfunction]
fn max_threads() -> i64 {
    i64::from(core_max_threads())
}

/// A camera_info's `(distortion_model, D)` as the core's lens (`None`: no distortion).
fn distortion(given: Option<&(String, Vec<f64>)>) -> Result<Distortion, Failure> {
    match given {
        Some((model, d)) => Distortion::from_camera_info(model, d).map_err(Failure::Camera),
        None => Ok(Distortion::None),
    }
}

/// The two-stage estimator with its networks loaded once.
#[pyclass(name = "_Estimator", module = "hand_orientation._native")]
struct NativeEstimator {
    inner: Mutex<CoreEstimator>,
    /// The stream's state across calls: the undistortion map and the detected hands' tracks.
    path: Mutex<FramePath>,
    views: usize,
    head: Published,
    heads: Vec<Head>,
    models: PathBuf,
}

fn result_dict<'py>(
    py: Python<'py>,
    e: &HandEstimate,
    head: &Published,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let rotation = head
        .rotation(e)
        .ok_or_else(|| Failure::Other(format!("head {head} was not run")))?;
    d.set_item("side", e.side.as_str())?;
    d.set_item(
        "center",
        [
            e.center_in_camera.x,
            e.center_in_camera.y,
            e.center_in_camera.z,
        ],
    )?;
    d.set_item("center_px", (e.center_px.x, e.center_px.y))?;
    d.set_item("head", head.name())?;
    d.set_item("quaternion", xyzw(&rotation))?;
    d.set_item("rotation", rows(&rotation))?;
    let heads = PyDict::new(py);
    for h in &e.heads {
        heads.set_item(h.head.name(), xyzw(&h.camera_from_hand))?;
    }
    d.set_item("heads", heads)?;
    let kp = e
        .heads
        .iter()
        .find_map(|h| h.keypoints)
        .map(|k| [k.wrist, k.index_root, k.pinkie_root].map(|p| [p.x, p.y, p.z]));
    d.set_item("keypoints", kp)?;
    let joints = e.joints();
    d.set_item(
        "joints",
        joints.map(|j| j.iter().map(|(p, _)| [p.x, p.y, p.z]).collect::<Vec<_>>()),
    )?;
    d.set_item(
        "joint_spread",
        joints.map(|j| j.iter().map(|(_, s)| *s).collect::<Vec<_>>()),
    )?;
    d.set_item("disagreement_deg", e.disagreement_rad.to_degrees())?;
    d.set_item("confidence", e.confidence())?;
    d.set_item("vote_confidence", e.vote_confidence())?;
    d.set_item("check_margin_mm", e.check.map(|c| 1000.0 * c.margin_m()))?;
    d.set_item("check_cost_mm", e.check.map(|c| 1000.0 * c.cost_m))?;
    d.set_item("error", py.None())?;
    Ok(d)
}

enum Depth<'a> {
    Mm(PyReadonlyArray2<'a, u16>),
    M(PyReadonlyArray2<'a, f32>),
}

impl<'py> Depth<'py> {
    /// `depth` as a 2-D uint16 (mm) or float32 (m) array of the camera's size.
    fn of(depth: &Bound<'py, PyAny>, cam: &PinholeCamera) -> Result<Self, Failure> {
        let array = if let Ok(a) = depth.extract::<PyReadonlyArray2<'py, u16>>() {
            Depth::Mm(a)
        } else if let Ok(a) = depth.extract::<PyReadonlyArray2<'py, f32>>() {
            Depth::M(a)
        } else {
            let dtype = depth
                .getattr("dtype")
                .map(|d| d.to_string())
                .unwrap_or_else(|_| depth.get_type().to_string());
            let ndim = depth
                .getattr("ndim")
                .map(|d| d.to_string())
                .unwrap_or_else(|_| "?".into());
            return Err(Failure::Input(format!(
                "depth must be a 2-D numpy array of uint16 (millimetres) or float32 (metres); got dtype {dtype} with ndim {ndim}"
            )));
        };
        let shape = match &array {
            Depth::Mm(a) => a.shape().to_vec(),
            Depth::M(a) => a.shape().to_vec(),
        };
        if shape != [cam.height as usize, cam.width as usize] {
            return Err(Failure::Input(format!(
                "depth has shape {shape:?} but the camera is {}×{} (expected ({}, {}))",
                cam.width, cam.height, cam.height, cam.width
            )));
        }
        Ok(array)
    }

    /// Runs `f` on the array as a depth view: C-contiguous arrays are read in place, others
    /// are copied once.
    fn with_view<R>(
        &self,
        cam: &PinholeCamera,
        f: impl FnOnce(&DepthView<'_>) -> R,
    ) -> Result<R, Failure> {
        let (w, h) = (cam.width, cam.height);
        Ok(match self {
            Depth::Mm(a) => match a.as_slice() {
                Ok(s) => f(&DepthView::millimetres(w, h, s)?),
                Err(_) => {
                    let owned: Vec<u16> = a.as_array().iter().copied().collect();
                    f(&DepthView::millimetres(w, h, &owned)?)
                }
            },
            Depth::M(a) => match a.as_slice() {
                Ok(s) => f(&DepthView::metres(w, h, s)?),
                Err(_) => {
                    let owned: Vec<f32> = a.as_array().iter().copied().collect();
                    f(&DepthView::metres(w, h, &owned)?)
                }
            },
        })
    }
}

/// A detection as Python receives it: side, score, pixel, position (m), track id.
type DetectionTuple = (String, f64, (f64, f64), [f64; 3], u32);

/// Seconds since this module's first call: the stamp of a detection call that gives none.
fn seconds_since_start() -> f64 {
    static START: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    START
        .get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

#[pymethods]
impl NativeEstimator {
    #[new]
    #[pyo3(signature = (head = None, models = None, extra_heads = None, threads = None, views = 1, refine = true, second_view_above = DEFAULT_SECOND_VIEW_ABOVE_DEG, detector = None, detector_file = None, camera_kind = "auto", min_confidence = 0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        head: Option<&str>,
        models: Option<PathBuf>,
        extra_heads: Option<&str>,
        threads: Option<i64>,
        views: usize,
        refine: bool,
        second_view_above: Option<f64>,
        detector: Option<bool>,
        detector_file: Option<PathBuf>,
        camera_kind: &str,
        min_confidence: f64,
    ) -> PyResult<Self> {
        let camera_kind: CameraKind = camera_kind.parse().map_err(Failure::from)?;
        // a rospy node's package path finds the models of the hand_orientation package
        let models = models.unwrap_or_else(|| {
            estimator_core::model::shipped_models_dir_with(
                std::env::var_os("ROS_PACKAGE_PATH").as_deref(),
            )
        });
        // by default the detector is loaded where there is one
        let explicit = detector_file.is_some();
        let file = detector_file.unwrap_or_else(|| models.join(DETECTOR_FILE));
        let detector = detector.unwrap_or_else(|| explicit || file.is_file());
        let setup = EstimatorSettings {
            models,
            detector,
            detector_file: Some(file),
            threads: threads.unwrap_or_else(default_threads),
            views,
            refine,
            second_view_above,
            camera_kind,
            ..EstimatorSettings::with_heads(head, extra_heads.unwrap_or(DEFAULT_HEADS))
                .map_err(Failure::from)?
        };
        let inner = py.detach(|| setup.build()).map_err(Failure::from)?;
        // every detection is reported at once: a call is not necessarily one of a stream
        let mut path = FramePath::new(TrackerSettings {
            confirm_hits: 1,
            ..TrackerSettings::default()
        });
        path.set_min_confidence(min_confidence)
            .map_err(Failure::from)?;
        Ok(Self {
            inner: Mutex::new(inner),
            path: Mutex::new(path),
            heads: setup.heads(),
            head: setup.published,
            models: setup.models,
            views,
        })
    }

    #[getter]
    fn head(&self) -> String {
        self.head.name()
    }

    #[getter]
    fn heads(&self) -> Vec<&'static str> {
        self.heads.iter().map(|h| h.name()).collect()
    }

    #[getter]
    fn views(&self) -> usize {
        self.views
    }

    #[getter]
    fn second_view_above(&self) -> Option<f64> {
        self.inner.lock().ok().and_then(|e| e.second_view_above())
    }

    #[getter]
    fn refine(&self) -> bool {
        self.inner.lock().map_or(true, |e| e.refine())
    }

    #[getter]
    fn models(&self) -> PathBuf {
        self.models.clone()
    }

    #[getter]
    fn camera_kind(&self) -> &'static str {
        self.inner
            .lock()
            .map_or(CameraKind::Auto, |e| e.camera_kind())
            .name()
    }

    #[getter]
    fn variant_heads(&self) -> Vec<(&'static str, Vec<&'static str>)> {
        let inner = self.inner.lock();
        CameraFamily::ALL
            .into_iter()
            .map(|f| {
                let heads = inner.as_ref().map_or_else(
                    |_| Vec::new(),
                    |e| e.variant_heads(f).iter().map(|h| h.name()).collect(),
                );
                (f.suffix(), heads)
            })
            .collect()
    }

    #[getter]
    fn has_detector(&self) -> bool {
        self.inner.lock().is_ok_and(|e| e.detector().is_some())
    }

    #[allow(clippy::needless_pass_by_value)]
    /// Every hand the detector finds in `depth`: (side, score, (u, v) pixel, (x, y, z) m,
    /// track id), strongest first; `stamp` (s) lets the ids follow the hands from call to call.
    /// Without `track`, the frame's own detections: each its own side, track id 0, and the
    /// tracks are left as they were. Through the core's frame path ([`FramePath::detect`]):
    /// `distortion` is undone first, as [`Self::estimate`] undoes it.
    #[pyo3(signature = (depth, camera, stamp = None, track = true, distortion = None))]
    fn detect<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        camera: Intrinsics,
        stamp: Option<f64>,
        track: bool,
        distortion: Option<(String, Vec<f64>)>,
    ) -> PyResult<Vec<DetectionTuple>> {
        let cam = self::camera(camera)?;
        let array = Depth::of(depth, &cam)?;
        let distortion = self::distortion(distortion.as_ref())?;
        let stamp_s = stamp.unwrap_or_else(seconds_since_start);
        let (inner, path) = (&self.inner, &self.path);
        let found = array.with_view(&cam, |view| {
            py.detach(|| {
                let input = FrameInput {
                    depth: *view,
                    camera: cam,
                    distortion,
                    stamp_s,
                    given: &[],
                    detect: if track {
                        Detect::Tracked
                    } else {
                        Detect::Untracked
                    },
                };
                match (inner.lock(), path.lock()) {
                    (Ok(est), Ok(mut path)) => Ok(path.detect(&est, &input)),
                    _ => Err(()),
                }
            })
        })?;
        let tracked: Vec<TrackedHand> = found
            .map_err(|()| {
                Failure::Other("the estimator is unusable after a panic in another thread".into())
            })?
            .map_err(frame_failure)?;
        Ok(tracked
            .iter()
            .map(|t| {
                let d = &t.detection;
                (
                    t.side.as_str().to_string(),
                    d.score,
                    (d.pixel.x, d.pixel.y),
                    [
                        d.position_in_camera.x,
                        d.position_in_camera.y,
                        d.position_in_camera.z,
                    ],
                    t.id,
                )
            })
            .collect())
    }

    #[allow(clippy::needless_pass_by_value)] // pyo3 extracts arguments as owned values
    /// One frame through the core's frame path ([`FramePath::process`]), as the node takes it.
    /// `depth`: 2-D uint16 (mm, 0 = invalid) or float32 (m, NaN = invalid), C-contiguous arrays
    /// are read in place; `camera`: intrinsics tuple; `distortion`: (distortion_model, D) as a
    /// camera_info gives them, or none; `hands`: (side, (x, y, z)) guesses, or none for the
    /// detector to find them (`stamp` in s and `track` as in `detect`). One dict per hand:
    /// the given hands in order, then the detected ones (`track_id`, `detection_score`).
    #[pyo3(signature = (depth, camera, hands = None, distortion = None, stamp = None, track = true))]
    #[allow(clippy::too_many_arguments)]
    fn estimate<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        camera: Intrinsics,
        hands: Option<Vec<(String, [f64; 3])>>,
        distortion: Option<(String, Vec<f64>)>,
        stamp: Option<f64>,
        track: bool,
    ) -> PyResult<Vec<Bound<'py, PyDict>>> {
        let cam = self::camera(camera)?;
        let array = Depth::of(depth, &cam)?;
        let distortion = self::distortion(distortion.as_ref())?;
        let given = hands
            .iter()
            .flatten()
            .map(|(s, p)| {
                Ok(HandGuess {
                    side: side(s)?,
                    position_in_camera: Point3::from(*p),
                })
            })
            .collect::<PyResult<Vec<_>>>()?;
        let detect = match (&hands, track) {
            (Some(_), _) => Detect::Off,
            (None, true) => Detect::Tracked,
            (None, false) => Detect::Untracked,
        };
        let stamp_s = stamp.unwrap_or_else(seconds_since_start);
        let (inner, path) = (&self.inner, &self.path);
        let frame = array.with_view(&cam, |view| {
            py.detach(|| {
                let input = FrameInput {
                    depth: *view,
                    camera: cam,
                    distortion,
                    stamp_s,
                    given: &given,
                    detect,
                };
                match (inner.lock(), path.lock()) {
                    (Ok(est), Ok(mut path)) => Ok(path.process(&est, &input)),
                    _ => Err(()),
                }
            })
        })?;
        let frame = frame.map_err(|()| {
            Failure::Other("the estimator is unusable after a panic in another thread".into())
        })?;
        let frame = frame.map_err(frame_failure)?;
        frame
            .hands
            .iter()
            .map(|hand| {
                let d = match &hand.estimate {
                    Ok(e) => result_dict(py, e, &self.head)?,
                    Err(err) => {
                        let d = PyDict::new(py);
                        d.set_item("error", err.to_string())?;
                        d
                    }
                };
                d.set_item("side", hand.guess.side.as_str())?;
                match hand.origin {
                    HandOrigin::Given(i) => d.set_item("given", i)?,
                    HandOrigin::Detected { track_id, score } => {
                        d.set_item("track_id", track_id)?;
                        d.set_item("detection_score", score)?;
                        d.set_item(
                            "position",
                            [
                                hand.guess.position_in_camera.x,
                                hand.guess.position_in_camera.y,
                                hand.guess.position_in_camera.z,
                            ],
                        )?;
                    }
                }
                Ok(d)
            })
            .collect()
    }
}

#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_HEAD", DEFAULT_PUBLISHED)?;
    m.add("BLEND_HEAD", BLEND_PUBLISHED)?;
    m.add("DEFAULT_SECOND_VIEW_ABOVE", DEFAULT_SECOND_VIEW_ABOVE_DEG)?;
    m.add("JOINT_NAMES", estimator_core::JOINT_NAMES.to_vec())?;
    m.add("MAX_HANDS", estimator_core::pipeline::MAX_HANDS)?;
    m.add(
        "DISTINCT_HANDS_M",
        estimator_core::pipeline::DISTINCT_HANDS_M,
    )?;
    let sensors: Vec<&str> = SensorProfile::ALL.iter().map(|p| p.name()).collect();
    m.add("SENSORS", sensors)?;
    // the joints the dense head's palm fit aligns, in the order of `palm_fit_weights`
    m.add(
        "PALM_JOINTS",
        estimator_core::geometry::joints::PALM_JOINTS.to_vec(),
    )?;
    m.add(
        "JOINT_PARENTS",
        estimator_core::JOINT_PARENTS
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64))
            .collect::<Vec<_>>(),
    )?;
    m.add("Error", py.get_type::<Error>())?;
    m.add("InputError", py.get_type::<InputError>())?;
    m.add("CameraError", py.get_type::<CameraError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add_class::<NativeEstimator>()?;
    for f in [
        wrap_pyfunction!(project, m)?,
        wrap_pyfunction!(unproject, m)?,
        wrap_pyfunction!(orientation_error_deg, m)?,
        wrap_pyfunction!(geodesic_deg, m)?,
        wrap_pyfunction!(hand_frame, m)?,
        wrap_pyfunction!(localization_error, m)?,
        wrap_pyfunction!(render_scene, m)?,
        wrap_pyfunction!(render_people, m)?,
        wrap_pyfunction!(read_depth_png, m)?,
        wrap_pyfunction!(max_threads, m)?,
        wrap_pyfunction!(default_threads, m)?,
        wrap_pyfunction!(distinct_hands, m)?,
    ] {
        m.add_function(f)?;
    }
    Ok(())
}
