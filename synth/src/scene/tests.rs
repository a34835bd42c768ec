use super::*;
use crate::hand_model::{JointAngles, PosedHand};
use estimator_core::hand_shape::keypoints;
use estimator_core::metrics::orientation_error_rad;

fn scenes(n: u64, config: &SceneConfig) -> Vec<Scene> {
    let model = HandModel::embedded().unwrap();
    (0..n)
        .map(|i| Scene::sample(super::super::item_seed(77, i), config, &model))
        .collect()
}

#[test]
fn labels_sit_on_the_rendered_hand() {
    let config = SceneConfig {
        noise: KinectNoise::clean().into(),
        ..SceneConfig::default()
    };
    let mut on_hand = 0;
    let all = scenes(40, &config);
    for s in &all {
        let px = s.camera.project(&s.hand.center).unwrap();
        let r = 3.0;
        let buf = s.rasterize(Viewport::around(
            s.camera,
            px.x - r,
            px.y - r,
            px.x + r,
            px.y + r,
        ));
        let i = buf.index(px.x.round() as i64, px.y.round() as i64).unwrap();
        if buf.object[i] == object::HAND {
            on_hand += 1;
            // the label is a joint inside the hand; the surface seen there is the palm or
            // the back, or curled fingers in front of the palm (a fist: up to ~6 cm)
            assert!(
                (f64::from(buf.depth[i]) - s.hand.center.z).abs() < 0.07,
                "{} vs {}",
                buf.depth[i],
                s.hand.center.z
            );
        }
    }
    // the rest are hands seen edge-on or behind an occluder or their own fingers
    assert!(on_hand >= 30, "{on_hand}/40 centres project onto the hand");
}

#[test]
fn the_frame_label_is_the_keypoints_frame_for_both_sides() {
    for s in scenes(30, &SceneConfig::default()) {
        let r = s.hand.keypoints.frame(s.hand.side).unwrap();
        assert!(orientation_error_rad(&r, &s.hand.camera_from_hand) < 1e-9);
        let d = s.hand.center.coords.norm();
        assert!((0.8..=3.5 + 1e-9).contains(&d), "{d}");
    }
    let sides: Vec<Side> = scenes(60, &SceneConfig::default())
        .iter()
        .map(|s| s.hand.side)
        .collect();
    assert!(sides.contains(&Side::Left) && sides.contains(&Side::Right));
}

#[test]
fn uniform_orientations_cover_the_sphere_of_palm_directions() {
    // uniform over SO(3) ⇒ cos(angle between hand z and camera z) is uniform on [−1, 1]
    let cosines: Vec<f64> = scenes(300, &SceneConfig::default())
        .iter()
        .map(|s| (s.hand.camera_from_hand * Vector3::z()).z)
        .collect();
    let mean = cosines.iter().sum::<f64>() / cosines.len() as f64;
    let facing = cosines.iter().filter(|c| **c < -0.5).count() as f64 / cosines.len() as f64;
    assert!(mean.abs() < 0.1, "{mean}");
    assert!((facing - 0.25).abs() < 0.07, "{facing}");
}

#[test]
fn the_mixtures_default_scenes_are_the_default_configs_scenes() {
    let model = HandModel::embedded().unwrap();
    let all_default = SceneConfig {
        default_scene_share: 1.0,
        ..SceneConfig::sensor_mix(&SensorProfile::ALL)
    };
    for seed in 0..6 {
        let a = Scene::sample(seed, &all_default, &model);
        let b = Scene::sample(seed, &SceneConfig::default(), &model);
        assert_eq!(a.sensor, None);
        assert_eq!(a.hand, b.hand);
        assert_eq!(
            a.render_frame().0.to_millimetres(),
            b.render_frame().0.to_millimetres()
        );
    }
    let half = SceneConfig {
        default_scene_share: 0.5,
        ..SceneConfig::sensor_mix(&SensorProfile::ALL)
    };
    let n = scenes(200, &half)
        .iter()
        .filter(|s| s.sensor.is_none())
        .count();
    assert!(
        (70..=130).contains(&n),
        "{n} of 200 scenes from the default distribution"
    );
    // a share of 0 leaves the mixture's scenes as they were
    let mix = SceneConfig::sensor_mix(&SensorProfile::ALL);
    let none = SceneConfig {
        default_scene_share: 0.0,
        ..mix.clone()
    };
    let hands = |c: &SceneConfig| {
        scenes(10, c)
            .into_iter()
            .map(|s| s.hand)
            .collect::<Vec<_>>()
    };
    assert_eq!(hands(&mix), hands(&none));
}

#[test]
fn the_same_seed_renders_the_same_frame() {
    let model = HandModel::embedded().unwrap();
    let config = SceneConfig::default();
    let a = Scene::sample(5, &config, &model).render_frame().0;
    let b = Scene::sample(5, &config, &model).render_frame().0;
    let c = Scene::sample(6, &config, &model).render_frame().0;
    assert_eq!(a.to_millimetres(), b.to_millimetres());
    assert_ne!(a.to_millimetres(), c.to_millimetres());
}

#[test]
fn a_profiles_nearest_hands_lie_wholly_within_its_sensors_range() {
    for p in SensorProfile::ALL {
        let (near, _) = p.hand_range_m();
        let (min, _) = p.nominal_noise().range_m();
        let config = SceneConfig::for_sensor(p, (near, near + 0.05), false);
        for s in scenes(30, &config) {
            // off the axis too: the range is the sensor's along its axis
            assert!(s.hand.center.z >= near - 1e-9, "{p}: {}", s.hand.center.z);
            let nearest = s.hand.joints.iter().map(|j| j.z).fold(f64::MAX, f64::min);
            assert!(
                nearest >= min - 0.01,
                "{p}: a joint at {nearest:.3} m, range from {min}"
            );
        }
    }
}

#[test]
fn a_hand_turned_to_its_own_orientation_is_the_scene_and_turned_over_moves_only_the_hand() {
    for s in scenes(5, &SceneConfig::default()) {
        let px = s.camera.project(&s.hand.center).unwrap();
        let vp = Viewport::around(s.camera, px.x - 60.0, px.y - 60.0, px.x + 60.0, px.y + 60.0);
        let exact = s.rasterize(vp);
        let same = s.rasterize_with_hand_at(&s.hand.camera_from_hand, vp);
        // both empty (infinite) or within float rounding
        let close = |a: f32, b: f32| (a.is_infinite() && b.is_infinite()) || (a - b).abs() < 1e-5;
        assert!(exact
            .depth
            .iter()
            .zip(&same.depth)
            .all(|(a, b)| close(*a, *b)));
        let over = s.hand.camera_from_hand
            * Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI);
        let turned = s.rasterize_with_hand_at(&over, vp);
        let mut changed = 0;
        for ((a, b), (ia, ib)) in exact
            .depth
            .iter()
            .zip(&turned.depth)
            .zip(exact.object.iter().zip(&turned.object))
        {
            if !close(*a, *b) {
                changed += 1;
                // a pixel changes only where the hand was or now is
                assert!(*ia == object::HAND || *ib == object::HAND);
            }
        }
        assert!(
            changed > 20,
            "turning the hand over changed {changed} pixels"
        );
    }
}

#[test]
fn rest_keypoints_span_a_human_hand_and_the_palm_faces_the_flexion() {
    let m = HandModel::embedded().unwrap();
    let rest = m.pose(&JointAngles::default());
    let kp = keypoints(&rest, &m);
    let knuckle_width = (kp.index_root - kp.pinkie_root).norm();
    let palm_length = (nalgebra::center(&kp.index_root, &kp.pinkie_root) - kp.wrist).norm();
    assert!((0.05..0.10).contains(&knuckle_width), "{knuckle_width}");
    assert!((0.06..0.12).contains(&palm_length), "{palm_length}");
    // Flexing the index finger's knuckle (positive rotation about x, see flexion in
    // `articulation`) must move its tip out of the palm side, along +z of the hand frame.
    let frame = kp.frame(Side::Left).unwrap();
    let palm_normal = frame.matrix().column(2).into_owned();
    let tip = |p: &PosedHand| p.joint(&m, "index-finger-tip").unwrap();
    let mut angles = JointAngles::default();
    angles.rotations.push((
        "index-finger-phalanx-proximal".into(),
        Vector3::new(crate::articulation::FLEX_SIGN * 1.2, 0.0, 0.0),
    ));
    let flexed = m.pose(&angles);
    let moved = tip(&flexed) - tip(&rest);
    assert!(
        moved.dot(&palm_normal) > 0.03,
        "tip moved {moved:?}, palm normal {palm_normal:?}"
    );
    // The knuckles themselves stay: the labels do not depend on the articulation.
    assert!((keypoints(&flexed, &m).index_root - kp.index_root).norm() < 1e-9);
}
