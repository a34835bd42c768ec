//! The simulator's frames for tests and notebooks: `render_people` and `render_scene`, each a
//! depth frame with every hand's truth. The one part of the module that uses `hand_synth`.

use super::*;
use hand_synth::{HandModel, KinectNoise, Scene, SceneConfig, SensorProfile, SimConfig, SimWorld};

/// A rendered frame as a float32 array of metres (NaN where nothing was measured).
fn metres_array(
    py: Python<'_>,
    image: estimator_core::DepthImage,
) -> PyResult<Bound<'_, PyArray2<f32>>> {
    let (w, h) = (
        image.view().width() as usize,
        image.view().height() as usize,
    );
    let metres: Vec<f32> = match image.into_data() {
        estimator_core::DepthData::Metres(m) => m,
        estimator_core::DepthData::Millimetres(mm) => mm
            .iter()
            .map(|v| {
                if *v == 0 {
                    f32::NAN
                } else {
                    f32::from(*v) / 1000.0
                }
            })
            .collect(),
    };
    numpy::PyArray1::from_vec(py, metres).reshape([h, w])
}

/// A frame of the simulator's people (seed, time → depth + every hand's truth), as the
/// simulator node and the demo bags make it.
#[pyfunction]
#[pyo3(signature = (seed, *, people = 2, sensor = None, t = 0.0))]
pub(crate) fn render_people<'py>(
    py: Python<'py>,
    seed: u64,
    people: usize,
    sensor: Option<&str>,
    t: f64,
) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
    if !(1..=4).contains(&people) || !t.is_finite() {
        return Err(Failure::Input(format!(
            "people must be 1 to 4 and t finite, not {people} and {t}"
        ))
        .into());
    }
    let model = HandModel::embedded().map_err(|e| Failure::Other(e.to_string()))?;
    let profile: SensorProfile = sensor.unwrap_or("kinect").parse().map_err(Failure::Input)?;
    let world = SimWorld::new(
        seed,
        SimConfig {
            people,
            ..SimConfig::for_sensor(profile)
        },
    );
    let frame = (t * 30.0).round().max(0.0) as u64;
    let (image, hands) = py.detach(|| world.frame(t, frame, &model));
    let cam = world.config.camera;
    let depth = metres_array(py, image)?;
    let labels = PyDict::new(py);
    labels.set_item(
        "camera",
        (cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height),
    )?;
    let list = pyo3::types::PyList::empty(py);
    for h in &hands {
        let d = PyDict::new(py);
        d.set_item("user", h.user)?;
        d.set_item("side", h.label.side.as_str())?;
        d.set_item("center", h.label.center.coords.as_slice().to_vec())?;
        d.set_item(
            "center_px",
            cam.project(&h.label.center).map(|p| (p.x, p.y)).ok(),
        )?;
        d.set_item("quaternion", xyzw(&h.label.camera_from_hand))?;
        d.set_item(
            "tracker_guess",
            h.label.tracker_guess.coords.as_slice().to_vec(),
        )?;
        list.append(d)?;
    }
    labels.set_item("hands", list)?;
    Ok((depth, labels))
}

/// One synthetic scene (seed → depth + labels), as the training data is made.
#[pyfunction]
#[pyo3(signature = (seed, *, noise = true, sensor = None))]
pub(crate) fn render_scene<'py>(
    py: Python<'py>,
    seed: u64,
    noise: bool,
    sensor: Option<&str>,
) -> PyResult<(Bound<'py, PyArray2<f32>>, Bound<'py, PyDict>)> {
    let model = HandModel::embedded().map_err(|e| Failure::Other(e.to_string()))?;
    let mut config = match sensor {
        None => SceneConfig::default(),
        Some(name) => {
            let p: SensorProfile = name.parse().map_err(Failure::Input)?;
            SceneConfig::for_sensor(p, p.hand_range_m(), !noise)
        }
    };
    if !noise {
        config.noise = KinectNoise::clean().into();
    }
    let scene = py.detach(|| Scene::sample(seed, &config, &model));
    let (image, _) = py.detach(|| scene.render_frame());
    let cam = scene.camera;
    let depth = metres_array(py, image)?;
    let hand = &scene.hand;
    let labels = PyDict::new(py);
    labels.set_item(
        "camera",
        (cam.fx, cam.fy, cam.cx, cam.cy, cam.width, cam.height),
    )?;
    labels.set_item("side", hand.side.as_str())?;
    labels.set_item("center", hand.center.coords.as_slice().to_vec())?;
    labels.set_item(
        "center_px",
        cam.project(&hand.center).map(|p| (p.x, p.y)).ok(),
    )?;
    labels.set_item("quaternion", xyzw(&hand.camera_from_hand))?;
    labels.set_item("rotation", rows(&hand.camera_from_hand))?;
    let k = &hand.keypoints;
    labels.set_item(
        "keypoints",
        [k.wrist, k.index_root, k.pinkie_root].map(|p| [p.x, p.y, p.z]),
    )?;
    labels.set_item(
        "joints",
        hand.joints
            .iter()
            .map(|p| [p.x, p.y, p.z])
            .collect::<Vec<_>>(),
    )?;
    labels.set_item(
        "tracker_guess",
        hand.tracker_guess.coords.as_slice().to_vec(),
    )?;
    labels.set_item(
        "pose_class",
        format!("{:?}", hand.pose_class).to_lowercase(),
    )?;
    Ok((depth, labels))
}
