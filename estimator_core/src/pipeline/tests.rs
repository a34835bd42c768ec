use super::*;
use crate::metrics::geodesic_angle_rad;
use crate::model::ModelMeta;
use crate::preprocess::Preprocess;
use crate::test_rng::seeded;
use crate::{DepthData, DepthImage};

/// A frame of hand-sized blobs (4.5 cm radius) in front of a wall at 2.5 m, and the camera;
/// enough for untrained networks, whose answers the tests compare with each other.
pub(crate) struct Blobs {
    pub(crate) image: DepthImage,
    pub(crate) camera: PinholeCamera,
    pub(crate) centres: Vec<Point3<f64>>,
}

pub(crate) fn blobs(centres: &[Point3<f64>]) -> Blobs {
    blobs_seen_by(PinholeCamera::xtion_vga(), centres)
}

fn blobs_seen_by(camera: PinholeCamera, centres: &[Point3<f64>]) -> Blobs {
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut depth = vec![2.5f32; w * h];
    for c in centres {
        for (k, d) in depth.iter_mut().enumerate() {
            let p = camera.unproject(&Point2::new((k % w) as f64, (k / w) as f64), c.z);
            let r = ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt();
            if r < 0.045 {
                *d = d.min((c.z - (0.045f64.powi(2) - r * r).sqrt() * 0.5) as f32);
            }
        }
    }
    Blobs {
        image: DepthImage::new(camera.width, camera.height, DepthData::Metres(depth)).unwrap(),
        camera,
        centres: centres.to_vec(),
    }
}

/// One blob at 1.2 m and the tracker's guess of it, 2 cm off.
fn one_hand() -> (Blobs, HandGuess) {
    let b = blobs(&[Point3::new(0.1, -0.05, 1.2)]);
    let guess = HandGuess {
        side: Side::Left,
        position_in_camera: b.centres[0] + nalgebra::Vector3::new(0.0, 0.02, 0.0),
    };
    (b, guess)
}

/// A pose network's metadata; a dense head's with a canonical palm that is not flat (its
/// fit then gives a rotation for the random networks' votes).
fn pose_meta(head: Head, pre: Preprocess) -> ModelMeta {
    let mut meta = ModelMeta::new(Stage::Pose, Some(head), pre, true);
    if head == Head::Dense {
        meta.canonical_joints = (0..crate::JOINTS)
            .map(|j| {
                let t = j as f64;
                [0.02 * t.sin(), 0.01 * t - 0.1, 0.015 * (1.7 * t).cos()]
            })
            .collect();
    }
    meta
}

/// Random networks drawn inside `seeded(seed, ..)`: a localization net with `loc_pre`, then one
/// pose net per metadata of `pose`, in order.
fn random_nets(seed: i64, loc_pre: Preprocess, pose: Vec<ModelMeta>) -> (StageNet, Vec<StageNet>) {
    seeded(seed, || {
        let loc = StageNet::new(ModelMeta::new(Stage::Localization, None, loc_pre, true));
        (loc, pose.into_iter().map(StageNet::new).collect())
    })
}

pub(crate) fn estimator() -> Estimator {
    let pre = Preprocess::default();
    let pose = Head::ALL.iter().map(|&h| pose_meta(h, pre)).collect();
    let (loc, pose) = random_nets(3, pre, pose);
    Estimator::new(loc, pose).unwrap()
}

#[test]
fn the_dense_heads_rotation_is_the_palm_fit_its_metadata_weights() {
    let (b, guess) = one_hand();
    let pre = Preprocess::default();
    // a canonical hand whose palm is not flat, so that the weights matter
    let canonical: Vec<[f64; 3]> = (0..crate::JOINTS)
        .map(|j| {
            let t = j as f64;
            [0.02 * t.sin(), 0.01 * t - 0.1, 0.015 * (1.7 * t).cos()]
        })
        .collect();
    let mut wrist = vec![1.0; PALM_JOINTS.len()];
    wrist[0] = 8.0;
    let mut meta = ModelMeta::new(Stage::Pose, Some(Head::Dense), pre, true);
    meta.canonical_joints = canonical.clone();
    let (loc, pose) = random_nets(1, pre, vec![meta]);
    let mut est = Estimator::new(loc, pose).unwrap();
    // one network, its metadata's weights changed between the two estimates
    let answers: Vec<Rotation3<f64>> = [vec![], wrist]
        .into_iter()
        .map(|weights| {
            est.pose[0].meta.palm_fit_weights = weights;
            let hand = est.estimate(&b.image.view(), &b.camera, &[guess]).remove(0);
            let hand = hand.unwrap();
            let points: Vec<Point3<f64>> = hand.joints().unwrap().iter().map(|j| j.0).collect();
            let weights = est.pose[0].meta.palm_weights();
            let want = palm_rotation(&canonical, &weights, &points, Side::Left).unwrap();
            let got = hand.heads[0].camera_from_hand;
            assert!(
                (got.matrix() - want.matrix()).norm() < 1e-12,
                "{got} against {want}"
            );
            got
        })
        .collect();
    // the same network's votes, fitted with other weights, give another rotation
    assert!(geodesic_angle_rad(&answers[0], &answers[1]) > 1e-4);
}

#[test]
fn a_palm_that_fits_no_rotation_fails_its_hand_where_it_is_published() {
    let (b, guess) = one_hand();
    let pre = Preprocess::default();
    let mut dense = ModelMeta::new(Stage::Pose, Some(Head::Dense), pre, true);
    // a canonical palm on a line: no rotation aligns it
    dense.canonical_joints = (0..crate::JOINTS)
        .map(|j| [0.0, 0.01 * j as f64, 0.0])
        .collect();
    let rot6d = ModelMeta::new(Stage::Pose, Some(Head::Rot6d), pre, true);
    let (loc, pose) = random_nets(2, pre, vec![dense, rot6d]);
    let mut est = Estimator::new(loc, pose).unwrap();
    let got = est.estimate(&b.image.view(), &b.camera, &[guess]).remove(0);
    assert!(
        matches!(got, Err(EstimateError::DegenerateFit { head: "dense" })),
        "{got:?}"
    );
    // published: rot6d only; the dense head beside it keeps its flag, the hand its answer
    est.set_published_heads(&[Head::Rot6d]);
    let got = est
        .estimate(&b.image.view(), &b.camera, &[guess])
        .remove(0)
        .unwrap();
    assert!(got.head(Head::Dense).unwrap().fit_failed);
    assert!(!got.head(Head::Rot6d).unwrap().fit_failed);
}

#[test]
fn every_hand_gets_an_answer_or_its_own_error_and_batching_changes_nothing() {
    let (b, good) = one_hand();
    let (image, cam) = (b.image, b.camera);
    let behind = HandGuess {
        side: Side::Left,
        position_in_camera: Point3::new(0.0, 0.0, -1.0),
    };
    let est = estimator();
    let both = est.estimate(&image.view(), &cam, &[good, behind, good]);
    assert_eq!(both.len(), 3);
    let first = both[0].as_ref().unwrap();
    assert_eq!(first.heads.len(), Head::ALL.len());
    assert!(matches!(
        both[1],
        Err(EstimateError::Input(crate::Error::BehindCamera { .. }))
    ));
    let alone = est
        .estimate(&image.view(), &cam, &[good])
        .remove(0)
        .unwrap();
    for (a, b) in first.heads.iter().zip(&alone.heads) {
        assert!(
            geodesic_angle_rad(&a.camera_from_hand, &b.camera_from_hand) < 1e-5,
            "batching changed {:?}",
            a.head
        );
    }
    assert!(first.heads[1].keypoints.is_some() == (first.heads[1].head == Head::Keypoint));
}

#[test]
fn hands_split_across_threads_get_the_answers_of_one_batch_in_order() {
    let b = blobs(&[
        Point3::new(-0.3, -0.1, 1.0),
        Point3::new(0.0, 0.0, 1.4),
        Point3::new(0.3, 0.1, 1.1),
        Point3::new(0.1, 0.25, 2.0),
        Point3::new(-0.2, 0.2, 0.9),
    ]);
    let (image, cam) = (&b.image, b.camera);
    let mut guesses: Vec<HandGuess> = b
        .centres
        .iter()
        .enumerate()
        .map(|(k, c)| HandGuess {
            side: if k % 2 == 0 { Side::Left } else { Side::Right },
            position_in_camera: *c,
        })
        .collect();
    guesses.insert(
        2,
        HandGuess {
            side: Side::Left,
            position_in_camera: Point3::new(0.0, 0.0, -1.0),
        },
    );
    let est = estimator();
    let one = est.estimate_on(&image.view(), &cam, &guesses, &mut StageTimes::default(), 1);
    assert!(one.iter().filter(|r| r.is_ok()).count() >= 4 && one[2].is_err());
    for threads in [2, 3, 8] {
        let mut times = StageTimes::default();
        let split = est.estimate_on(&image.view(), &cam, &guesses, &mut times, threads);
        assert_eq!(split.len(), guesses.len());
        for (a, b) in one.iter().zip(&split) {
            match (a, b) {
                (Ok(a), Ok(b)) => {
                    assert!(
                        (a.center_px - b.center_px).norm() < 1e-4,
                        "{threads} threads moved a centre"
                    );
                    for (x, y) in a.heads.iter().zip(&b.heads) {
                        let moved = geodesic_angle_rad(&x.camera_from_hand, &y.camera_from_hand);
                        assert!(
                            moved < 1e-4,
                            "{threads} threads changed {:?} by {moved:e} rad",
                            x.head
                        );
                    }
                }
                (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
                _ => panic!("{threads} threads: {a:?} vs {b:?}"),
            }
        }
        assert!(
            times.localization_forward_ms > 0.0 && times.pose_forward_ms.len() == Head::ALL.len()
        );
    }
}

#[test]
fn without_refinement_the_pose_crop_is_centred_on_the_given_position() {
    let (b, _) = one_hand();
    let (image, cam) = (b.image, b.camera);
    let exact = HandGuess {
        side: Side::Left,
        position_in_camera: b.centres[0],
    };
    let mut est = estimator();
    let refined = est.estimate(&image.view(), &cam, &[exact]);
    est.set_refine(false);
    assert!(!est.refine());
    let given = est.estimate(&image.view(), &cam, &[exact]);
    let truth = cam.project(&b.centres[0]).unwrap();
    let e = given[0].as_ref().unwrap();
    assert!(
        (e.center_px - truth).norm() < 1e-9,
        "{:?} vs {truth:?}",
        e.center_px
    );
    // the untrained localization net of the test estimator moves the centre
    assert!((refined[0].as_ref().unwrap().center_px - truth).norm() > 1e-3);
    let off = HandGuess {
        side: Side::Left,
        position_in_camera: Point3::new(50.0, 0.0, 1.0),
    };
    assert!(matches!(
        est.estimate(&image.view(), &cam, &[off])[0],
        Err(EstimateError::Input(crate::Error::CropOutsideImage { .. }))
    ));
}

#[test]
fn the_published_centre_is_the_dense_heads_voted_one_where_it_ran() {
    let (b, guess) = one_hand();
    let (image, cam) = (b.image, b.camera);
    let est = estimator();
    let e = est
        .estimate(&image.view(), &cam, &[guess])
        .remove(0)
        .unwrap();
    let joints = e.head(Head::Dense).and_then(|h| h.joints.clone()).unwrap();
    let voted = voted_center(&joints);
    assert!((e.center_in_camera - voted).norm() < 1e-12);
    assert!((e.center_px - cam.project(&voted).unwrap()).norm() < 1e-9);
    assert!((e.center_px - e.pose_input.crop_box.center_px).norm() > 1e-6);
    // without the dense head, the localization stage's centre
    let pre = Preprocess::default();
    let rot6d = ModelMeta::new(Stage::Pose, Some(Head::Rot6d), pre, true);
    let (loc, pose) = random_nets(6, pre, vec![rot6d]);
    let holistic = Estimator::new(loc, pose).unwrap();
    let h = holistic
        .estimate(&image.view(), &cam, &[guess])
        .remove(0)
        .unwrap();
    assert!((h.center_px - h.pose_input.crop_box.center_px).norm() < 1e-12);
}

#[test]
fn published_heads_parse_run_and_average() {
    assert_eq!(Published::default().name(), DEFAULT_PUBLISHED);
    assert_eq!(
        Published::parse("dense+rot6d").unwrap().heads(),
        &[Head::Dense, Head::Rot6d]
    );
    let weighted = Published::parse("dense:2+rot6d").unwrap();
    assert_eq!(weighted.heads(), &[Head::Dense, Head::Rot6d]);
    for (head, w) in [
        (Head::Dense, 2.0),
        (Head::Rot6d, 1.0),
        (Head::Keypoint, 0.0),
    ] {
        assert!((weighted.weight(head) - w).abs() < 1e-12, "{head:?}");
    }
    assert_eq!(Published::parse(&weighted.name()).unwrap(), weighted);
    assert_eq!(
        Published::parse("dense:1+rot6d:1").unwrap().name(),
        "dense+rot6d"
    );
    for bad in [
        "",
        "dense+",
        "dense+dense",
        "rot7d",
        "dense,rot6d",
        "dense:",
        "dense:0+rot6d",
        "dense:-1+rot6d",
        "dense:nan+rot6d",
        "dense:inf+rot6d",
        "dense:101+rot6d",
        "dense:2:3",
    ] {
        assert!(Published::parse(bad).is_err(), "{bad:?} was taken");
    }
    // the published heads always run, beside the listed ones
    let (published, heads) = select_heads(Some("dense+rot6d"), "keypoint").unwrap();
    assert_eq!(heads, [Head::Keypoint, Head::Dense, Head::Rot6d]);
    for none in ["none", ""] {
        assert_eq!(select_heads(None, none).unwrap().1, [Head::Dense]);
        assert_eq!(
            select_heads(Some(BLEND_PUBLISHED), none).unwrap().1,
            [Head::Dense, Head::Rot6d]
        );
    }
    let (b, guess) = one_hand();
    let e = estimator()
        .estimate(&b.image.view(), &b.camera, &[guess])
        .remove(0)
        .unwrap();
    let (dense, rot6d) = (
        e.head(Head::Dense).unwrap().camera_from_hand,
        e.head(Head::Rot6d).unwrap().camera_from_hand,
    );
    // two rotations' chordal mean lies halfway along the geodesic between them
    let mean = published.rotation(&e).unwrap();
    let apart = geodesic_angle_rad(&dense, &rot6d);
    assert!(apart > 1e-3, "the untrained heads agree: no test");
    for r in [&dense, &rot6d] {
        assert!((geodesic_angle_rad(&mean, r) - apart / 2.0).abs() < 1e-6);
    }
    // weighted 2 : 1, the mean lies nearer the heavier head, on the geodesic between them
    let pulled = Published::parse("dense:2+rot6d")
        .unwrap()
        .rotation(&e)
        .unwrap();
    let (to_dense, to_rot6d) = (
        geodesic_angle_rad(&pulled, &dense),
        geodesic_angle_rad(&pulled, &rot6d),
    );
    assert!(to_dense < to_rot6d, "{to_dense} {to_rot6d}");
    assert!((to_dense + to_rot6d - apart).abs() < 1e-6);
    assert_eq!(Published::head(Head::Rot6d).rotation(&e), Some(rot6d));
    // a head that did not run publishes nothing
    let mut without = e.clone();
    without.heads.retain(|h| h.head != Head::Rot6d);
    assert!(published.rotation(&without).is_none());
}

#[test]
fn in_plane_views_average_the_answers_of_the_turned_crops() {
    let (b, guess) = one_hand();
    let (cam, depth) = (b.camera, b.image.view());
    let mut est = estimator();
    assert!(est.set_views(0).is_err() && est.set_views(MAX_VIEWS + 1).is_err());
    assert_eq!(est.views(), 1);
    est.set_views(3).unwrap();
    // two hands in one batch: each hand's views are its own
    let both = est.estimate(&depth, &cam, &[guess, guess]);
    let got = both[0].as_ref().unwrap();

    // by hand, one crop at a time
    let turned = |first: &StageInput, stage: Stage, pre: &Preprocess| -> Vec<StageInput> {
        (0..3)
            .map(|j| {
                pre.cut(
                    &depth,
                    first
                        .crop_box
                        .rotated(std::f64::consts::TAU * f64::from(j) / 3.0),
                    first.reference_depth_m,
                    stage,
                    first.side,
                )
            })
            .collect()
    };
    let pre = est.localization.meta.preprocess;
    let first = pre
        .localization_input(&depth, &cam, &guess.position_in_camera, guess.side)
        .unwrap();
    let centres: Vec<Point2<f64>> = turned(&first, Stage::Localization, &pre)
        .iter()
        .map(|input| {
            let raw = est.localization.infer(&input.pixels).unwrap();
            input.crop_to_image(&Point2::new(f64::from(raw[0]), f64::from(raw[1])))
        })
        .collect();
    let centre = Point2::from(
        centres
            .iter()
            .map(|c| c.coords)
            .sum::<nalgebra::Vector2<f64>>()
            / 3.0,
    );
    assert!(
        centres.iter().any(|c| (c - centre).norm() > 1e-3),
        "the turned crops should answer differently"
    );
    for r in &both {
        let crop_centre = r.as_ref().unwrap().pose_input.crop_box.center_px;
        assert!(
            (crop_centre - centre).norm() < 1e-3,
            "{crop_centre:?} vs {centre:?}"
        );
    }
    let pre = est.pose[0].meta.preprocess;
    let depth_m = pre
        .hand_depth_m(&depth, &cam, &centre, guess.position_in_camera.z)
        .unwrap();
    let views = turned(
        &pre.pose_input(&depth, &cam, centre, depth_m, guess.side)
            .unwrap(),
        Stage::Pose,
        &pre,
    );
    for net in &est.pose {
        let head = net.meta.head.unwrap();
        let each: Vec<HeadEstimate> = views
            .iter()
            .map(|input| {
                decode_head(
                    head,
                    &net.meta,
                    &net.infer(&input.pixels).unwrap(),
                    input,
                    &cam,
                )
            })
            .collect();
        let fused = got.head(head).unwrap();
        let expected = match head {
            Head::Keypoint => {
                let mean = |f: fn(&HandKeypoints) -> Point3<f64>| {
                    Point3::from(
                        each.iter()
                            .map(|e| f(&e.keypoints.unwrap()).coords)
                            .sum::<nalgebra::Vector3<f64>>()
                            / 3.0,
                    )
                };
                let kp = HandKeypoints {
                    wrist: mean(|k| k.wrist),
                    index_root: mean(|k| k.index_root),
                    pinkie_root: mean(|k| k.pinkie_root),
                };
                assert!((fused.keypoints.unwrap().wrist - kp.wrist).norm() < 1e-5);
                kp.frame(guess.side).unwrap()
            }
            // the rotation nearest the mean matrix (nalgebra's own iteration, not ours)
            _ => Rotation3::from_matrix_eps(
                &(each
                    .iter()
                    .map(|e| e.camera_from_hand.into_inner())
                    .sum::<nalgebra::Matrix3<f64>>()
                    / 3.0),
                1e-12,
                0,
                Rotation3::identity(),
            ),
        };
        assert!(
            geodesic_angle_rad(&fused.camera_from_hand, &expected) < 1e-4,
            "{head:?}"
        );
    }
}

#[test]
fn an_aligned_head_turns_every_heads_box_and_has_two_views() {
    // an elongated blob at 1.2 m, its long axis at 0.6 rad in the image
    let camera = PinholeCamera::xtion_vga();
    let (w, h) = (camera.width as usize, camera.height as usize);
    let centre = Point3::new(0.05, 0.0, 1.2);
    let c_px = camera.project(&centre).unwrap();
    let (cos, sin) = (0.6f64.cos(), 0.6f64.sin());
    let depth: Vec<f32> = (0..w * h)
        .map(|k| {
            let (dx, dy) = ((k % w) as f64 - c_px.x, (k / w) as f64 - c_px.y);
            let (a, b) = ((cos * dx + sin * dy) / 40.0, (-sin * dx + cos * dy) / 15.0);
            if a * a + b * b < 1.0 {
                1.2
            } else {
                2.5
            }
        })
        .collect();
    let image = DepthImage::new(camera.width, camera.height, DepthData::Metres(depth)).unwrap();
    let guess = HandGuess {
        side: Side::Right,
        position_in_camera: centre,
    };
    let pre = Preprocess::default();
    let aligned = Preprocess {
        pose_align: PoseAlign::PrincipalAxis,
        ..pre
    };
    let pose = vec![
        ModelMeta::new(Stage::Pose, Some(Head::Rot6d), aligned, true),
        // trained on every in-plane turn: it takes the aligned boxes too
        ModelMeta::new(Stage::Pose, Some(Head::Quaternion), pre, true),
    ];
    let (loc, pose) = random_nets(4, pre, pose);
    let mut est = Estimator::new(loc, pose).unwrap();
    est.set_refine(false);
    est.set_second_view_above(None).unwrap();
    let run = |est: &Estimator| {
        est.estimate(&image.view(), &camera, &[guess])
            .remove(0)
            .unwrap()
    };
    let one = run(&est);
    let turn = one.pose_input.crop_box.angle_rad;
    let along = nalgebra::Rotation2::new(turn) * nalgebra::Vector2::y();
    assert!(
        along.dot(&nalgebra::Vector2::new(cos, sin)).abs() > 0.99,
        "turn {turn}"
    );
    let upright = crate::CropBox {
        angle_rad: 0.0,
        ..one.pose_input.crop_box
    };
    let expected = aligned.pose_aligned(&image.view(), upright, one.pose_input.reference_depth_m);
    assert!((expected.angle_rad - turn).abs() < 1e-12);
    // the box and its 180° turn are the only views; more ask for nothing more
    est.set_views(2).unwrap();
    let two = run(&est);
    est.set_views(4).unwrap();
    let four = run(&est);
    for head in [Head::Rot6d, Head::Quaternion] {
        let r = |e: &HandEstimate| e.head(head).unwrap().camera_from_hand;
        assert!(geodesic_angle_rad(&r(&one), &r(&two)) > 1e-4, "{head:?}");
        let d = geodesic_angle_rad(&r(&two), &r(&four));
        assert!(d < 1e-6, "{head:?} {d}");
    }
}

/// Whether two runs give every hand the same rotation from every head.
fn same_answers(a: &[HandEstimate], b: &[HandEstimate]) -> bool {
    same_answers_within(a, b, 1e-6)
}

/// How far one crop's answer moves when its batch holds one crop instead of two: oneDNN
/// picks its f32 kernels by batch size. Over 300 random initialisations of the test below the
/// largest move was 1.3e-5 rad; a turned crop moves a random net's answer by about 1.5 rad.
const BATCH_SIZE_NOISE_RAD: f64 = 1e-4;

fn same_answers_within(a: &[HandEstimate], b: &[HandEstimate], tolerance_rad: f64) -> bool {
    a.len() == b.len()
        && a.iter().zip(b).all(|(a, b)| {
            a.heads.iter().zip(&b.heads).all(|(x, y)| {
                geodesic_angle_rad(&x.camera_from_hand, &y.camera_from_hand) < tolerance_rad
            })
        })
}

#[test]
fn the_second_view_goes_to_the_hands_whose_heads_disagree_and_only_to_them() {
    // two blobs: two hands in one frame
    let camera = PinholeCamera::xtion_vga();
    let (w, h) = (camera.width as usize, camera.height as usize);
    let centres = [Point3::new(-0.25, 0.0, 1.2), Point3::new(0.25, 0.05, 1.4)];
    let px: Vec<Point2<f64>> = centres.iter().map(|c| camera.project(c).unwrap()).collect();
    let depth: Vec<f32> = (0..w * h)
        .map(|k| {
            let (x, y) = ((k % w) as f64, (k / w) as f64);
            let near =
                |c: &Point2<f64>| ((x - c.x) / 30.0).powi(2) + ((y - c.y) / 14.0).powi(2) < 1.0;
            if near(&px[0]) {
                1.2
            } else if near(&px[1]) {
                1.4
            } else {
                2.5
            }
        })
        .collect();
    let image = DepthImage::new(camera.width, camera.height, DepthData::Metres(depth)).unwrap();
    let guesses: Vec<HandGuess> = centres
        .iter()
        .zip([Side::Left, Side::Right])
        .map(|(c, side)| HandGuess {
            side,
            position_in_camera: *c,
        })
        .collect();
    let pre = Preprocess {
        pose_align: PoseAlign::PrincipalAxis,
        ..Preprocess::default()
    };
    let pose = [Head::Rot6d, Head::Quaternion]
        .into_iter()
        .map(|head| pose_meta(head, pre))
        .collect();
    let (loc, pose) = random_nets(5, pre, pose);
    let mut est = Estimator::new(loc, pose).unwrap();
    est.set_refine(false);
    assert_eq!(est.second_view_above(), DEFAULT_SECOND_VIEW_ABOVE_DEG);
    est.set_second_view_above(None).unwrap();
    // one group on one intra-op thread, whatever count the tests beside this one set: the
    // global count decides how the two hands are split into batches, and oneDNN's answers move
    // by up to 1e-5 rad with the batch size (BATCH_SIZE_NOISE_RAD)
    let run = |est: &Estimator| -> Vec<HandEstimate> {
        est.estimate_on(
            &image.view(),
            &camera,
            &guesses,
            &mut StageTimes::default(),
            1,
        )
        .into_iter()
        .map(Result::unwrap)
        .collect()
    };
    let same = |a: &[HandEstimate], b: &[HandEstimate]| same_answers(a, b);
    let one = run(&est);
    // the default's published heads are not these two: of them only rot6d counts, alone it
    // cannot disagree, and the second view never comes
    est.set_second_view_above(Some(0.0)).unwrap();
    assert!(same(&run(&est), &one));
    assert_eq!(est.second_view_runs_above(), None);
    est.set_published_heads(&[Head::Rot6d, Head::Quaternion]);
    assert_eq!(est.second_view_runs_above(), Some(0.0));
    est.set_second_view_above(None).unwrap();
    est.set_views(2).unwrap();
    let two = run(&est);
    est.set_views(1).unwrap();
    assert!(!same(&one, &two), "the turned crop changes the answers");
    // beyond every disagreement: the plain pipeline; below every one: two views for all
    est.set_second_view_above(Some(180.0)).unwrap();
    assert!(same(&run(&est), &one));
    est.set_second_view_above(Some(0.0)).unwrap();
    assert!(same(&run(&est), &two));
    // between the two hands' disagreements: the second view for the one above only
    let d: Vec<f64> = one
        .iter()
        .map(|e| e.disagreement_rad.to_degrees())
        .collect();
    assert!((d[0] - d[1]).abs() > 1e-3, "{d:?}");
    est.set_second_view_above(Some((d[0] + d[1]) / 2.0))
        .unwrap();
    let mixed = run(&est);
    let above = usize::from(d[1] > d[0]);
    // its turned crop went through a batch of one here, of two in `two`
    assert!(
        same_answers_within(
            &mixed[above..=above],
            &two[above..=above],
            BATCH_SIZE_NOISE_RAD
        ),
        "{d:?}"
    );
    assert!(
        same(&mixed[1 - above..2 - above], &one[1 - above..2 - above]),
        "{d:?}"
    );
    // with more views set, the second view adds nothing
    est.set_views(2).unwrap();
    assert!(same(&run(&est), &two));
    for bad in [f64::NAN, -1.0, 181.0] {
        assert!(est.set_second_view_above(Some(bad)).is_err());
    }
    // the parameter's form: negative is never, NaN is no number of degrees
    est.set_second_view_above_or_never(-1.0).unwrap();
    assert_eq!(est.second_view_above(), None);
    est.set_second_view_above_or_never(45.0).unwrap();
    assert_eq!(est.second_view_above(), Some(45.0));
    assert!(est.set_second_view_above_or_never(f64::NAN).is_err());
    assert!(est.set_second_view_above_or_never(181.0).is_err());
}

#[test]
fn pose_heads_with_different_preprocessing_are_refused() {
    let pre = Preprocess::default();
    let other = Preprocess {
        pose_side_m: 0.3,
        ..pre
    };
    let pose = vec![
        ModelMeta::new(Stage::Pose, Some(Head::Quaternion), pre, true),
        ModelMeta::new(Stage::Pose, Some(Head::Rot6d), other, true),
    ];
    let (loc, pose) = random_nets(7, pre, pose);
    assert!(Estimator::new(loc, pose).is_err());
}

#[test]
fn detections_move_to_the_localized_centre_at_their_depth_and_the_weaker_of_a_pair_goes() {
    use crate::detect::Detection;
    let b = blobs(&[Point3::new(0.1, -0.05, 1.2), Point3::new(-0.3, 0.1, 1.6)]);
    let view = b.image.view();
    let detection = |side, score, p: Point3<f64>| Detection {
        side,
        score,
        pixel: b.camera.project(&p).unwrap(),
        position_in_camera: p,
    };
    let first = detection(
        Side::Left,
        0.9,
        b.centres[0] + nalgebra::Vector3::new(0.03, 0.0, 0.01),
    );
    let second = detection(Side::Right, 0.7, b.centres[1]);
    // the same place as the first, weaker and named the other side: moved onto the same
    // centre, it goes
    let twin = detection(Side::Right, 0.5, first.position_in_camera);
    let mut est = estimator();
    let moved = est.refine_detections(&view, &b.camera, vec![first, second, twin]);
    assert_eq!(moved.len(), 2);
    let centres = est.localize(
        &view,
        &b.camera,
        &[first.guess(), second.guess()],
        &mut StageTimes::default(),
    );
    for ((m, d), c) in moved.iter().zip([first, second]).zip(centres) {
        let c = c.unwrap();
        assert_eq!((m.side, m.score), (d.side, d.score));
        assert!((m.pixel - c).norm() < 1e-9, "{:?} against {c:?}", m.pixel);
        assert!((m.position_in_camera.z - d.position_in_camera.z).abs() < 1e-12);
        assert!((b.camera.project(&m.position_in_camera).unwrap() - c).norm() < 1e-6);
    }
    est.set_refine(false);
    let kept = est.refine_detections(&view, &b.camera, vec![first, second, twin]);
    assert_eq!(kept, vec![first, second, twin]);
}

#[test]
fn each_familys_variants_see_the_frames_of_their_camera_kind_and_only_those() {
    let centre = Point3::new(0.1, -0.05, 1.2);
    let guess = HandGuess {
        side: Side::Left,
        position_in_camera: centre,
    };
    let cameras = [
        blobs(&[centre]),
        blobs_seen_by(
            PinholeCamera::new(425.0, 425.0, 423.5, 239.5, 848, 480).unwrap(),
            &[centre],
        ),
        blobs_seen_by(
            PinholeCamera::new(504.0, 504.0, 319.5, 287.5, 640, 576).unwrap(),
            &[centre],
        ),
    ];
    let mut est = estimator();
    for family in CameraFamily::ALL {
        assert!(est.variant_heads(family).is_empty());
    }
    let answers = |est: &Estimator| {
        cameras
            .iter()
            .map(|b| {
                est.estimate(&b.image.view(), &b.camera, &[guess])
                    .remove(0)
                    .unwrap()
            })
            .collect::<Vec<_>>()
    };
    let dense = |e: &HandEstimate| e.head(Head::Dense).unwrap().camera_from_hand;
    let same = |a: &HandEstimate, b: &HandEstimate| geodesic_angle_rad(&dense(a), &dense(b)) < 1e-6;
    let plain = answers(&est);
    // each family's dense variant: another network of the same kind
    let pre = Preprocess::default();
    let mut with_variant = Vec::new();
    for (seed, family) in [(11, CameraFamily::Stereo), (12, CameraFamily::TimeOfFlight)] {
        let variants = seeded(seed, || {
            Head::ALL
                .iter()
                .map(|&h| (h == Head::Dense).then(|| StageNet::new(pose_meta(h, pre))))
                .collect()
        });
        est.set_variants(family, variants).unwrap();
        assert_eq!(est.variant_heads(family), [Head::Dense]);
        est.set_camera_kind(family.kind());
        let now = answers(&est);
        for (a, b) in now.iter().zip(&plain) {
            assert!(!same(a, b), "{family:?}'s variant answers as the one model");
        }
        with_variant.push(now);
    }
    assert!(!same(&with_variant[0][0], &with_variant[1][0]));
    // which net each camera's frames go through: 0 the one model, 1 stereo, 2 time of flight
    for (kind, expected) in [
        (CameraKind::Auto, [0, 1, 2]),
        (CameraKind::Stereo, [1, 1, 1]),
        (CameraKind::TimeOfFlight, [2, 2, 2]),
        (CameraKind::Other, [0, 0, 0]),
    ] {
        est.set_camera_kind(kind);
        let now = answers(&est);
        for (i, (a, &net)) in now.iter().zip(&expected).enumerate() {
            let reference = match net {
                0 => &plain[i],
                n => &with_variant[n - 1][i],
            };
            assert!(same(a, reference), "{kind:?}, camera {i}: not net {net}");
            assert_eq!(
                est.variants_serving(&cameras[i].camera),
                [
                    None,
                    Some(CameraFamily::Stereo),
                    Some(CameraFamily::TimeOfFlight)
                ][net]
            );
            // the other heads never change (but for float rounding)
            let rot6d = |e: &HandEstimate| e.head(Head::Rot6d).unwrap().camera_from_hand;
            let d = geodesic_angle_rad(&rot6d(a), &rot6d(&plain[i]));
            assert!(d < 1e-6, "{kind:?}: {d}");
        }
    }
    // a variant of another head, or with other preprocessing, is refused, naming its file
    let mut other = pre;
    other.pose_side_m = 0.3;
    for wrong in [pose_meta(Head::Rot6d, pre), pose_meta(Head::Dense, other)] {
        let variants = seeded(13, || {
            Head::ALL
                .iter()
                .map(|&h| (h == Head::Dense).then(|| StageNet::new(wrong.clone())))
                .collect()
        });
        let e = est
            .set_variants(CameraFamily::TimeOfFlight, variants)
            .unwrap_err();
        assert!(e.to_string().contains("pose_dense.tof.ot"), "{e}");
    }
    assert!(est.set_variants(CameraFamily::Stereo, Vec::new()).is_err());
    assert_eq!(est.variant_heads(CameraFamily::Stereo), [Head::Dense]);
    assert_eq!(est.variant_heads(CameraFamily::TimeOfFlight), [Head::Dense]);
}

#[test]
fn camera_kinds_parse_by_name_and_auto_knows_each_familys_sizes() {
    let kinds = [
        CameraKind::Auto,
        CameraKind::Stereo,
        CameraKind::TimeOfFlight,
        CameraKind::Other,
    ];
    for kind in kinds {
        assert_eq!(kind.name().parse::<CameraKind>().unwrap(), kind);
        assert!(CameraKind::NAMES.contains(kind.name()));
    }
    let e = "d435".parse::<CameraKind>().unwrap_err();
    assert!(e.to_string().contains("auto, stereo, tof, other"), "{e}");
    assert_eq!(CameraKind::default(), CameraKind::Auto);
    let camera = |(w, h): (u32, u32)| {
        PinholeCamera::new(500.0, 500.0, 0.5 * w as f64, 0.5 * h as f64, w, h).unwrap()
    };
    assert_eq!(CameraKind::Auto.family(&PinholeCamera::xtion_vga()), None);
    for family in CameraFamily::ALL {
        for &size in family.sizes() {
            assert_eq!(
                CameraKind::Auto.family(&camera(size)),
                Some(family),
                "{size:?}"
            );
            assert_eq!(CameraKind::Other.family(&camera(size)), None);
        }
    }
    // no size is two families'
    assert!(STEREO_SIZES.iter().all(|s| !TOF_SIZES.contains(s)));
}

#[test]
fn a_variant_trained_on_smoothed_crops_gets_them_and_the_one_models_heads_do_not() {
    // far from a D435: the smoothing's window spans several cells of the pose crop
    let centre = Point3::new(0.05, 0.0, 2.4);
    let guess = HandGuess {
        side: Side::Right,
        position_in_camera: centre,
    };
    let b = blobs_seen_by(
        PinholeCamera::new(425.0, 425.0, 423.5, 239.5, 848, 480).unwrap(),
        &[centre],
    );
    let mut est = estimator();
    est.set_camera_kind(CameraKind::Stereo);
    let estimate = |est: &Estimator| {
        est.estimate(&b.image.view(), &b.camera, &[guess])
            .remove(0)
            .unwrap()
    };
    let plain = estimate(&est);
    let smoothed = Preprocess {
        pose_smoothing: Some(crate::crop::Smoothing {
            radius_px: 2.0,
            gate_m: 0.08,
        }),
        ..Preprocess::default()
    };
    let variants = seeded(21, || {
        Head::ALL
            .iter()
            .map(|&h| (h == Head::Dense).then(|| StageNet::new(pose_meta(h, smoothed))))
            .collect()
    });
    est.set_variants(CameraFamily::Stereo, variants).unwrap();
    let got = estimate(&est);
    // the crop is the variant's: smoothed, and so not the one model's
    let input = &got.pose_input;
    let cut = |pre: &Preprocess| {
        pre.cut(
            &b.image.view(),
            input.crop_box,
            input.reference_depth_m,
            Stage::Pose,
            input.side,
        )
        .pixels
    };
    assert_eq!(input.pixels, cut(&smoothed));
    let unsmoothed = cut(&Preprocess::default());
    let changed = input
        .pixels
        .iter()
        .zip(&unsmoothed)
        .filter(|(a, b)| (*a - *b).abs() > 1e-4)
        .count();
    assert!(changed > 50, "{changed} cells changed by the smoothing");
    // the heads without a variant still see the crops they were trained on
    for head in [Head::Rot6d, Head::Quaternion, Head::Keypoint] {
        let r = |e: &HandEstimate| e.head(head).unwrap().camera_from_hand;
        let d = geodesic_angle_rad(&r(&got), &r(&plain));
        assert!(d < 1e-6, "{head:?} moved by {d} rad");
    }
    // other cameras: no smoothing
    est.set_camera_kind(CameraKind::Other);
    let other = estimate(&est);
    assert_eq!(other.pose_input.pixels, plain.pose_input.pixels);
}
