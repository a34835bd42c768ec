//! The depth check: an answer rendered as a hand into the frame and compared with the depth it
//! came from.
//!
//! A hypothesis (side, centre, orientation) is drawn as the open hand of the vendored mesh
//! ([`hand_mesh`]), placed by [`crate::hand_shape::PlacedHand`] and merged into cubes of
//! [`CLUSTER_M`] (its faces turned away from the camera skipped), into the square of pixels
//! around the pose crop, sampled at about [`CHECK_PX`] pixels across. It is first slid along
//! the line of sight onto the observed surface
//! (the median disagreement of the pixels both show): the published centre lies on the surface,
//! the mesh's centre inside the hand. Then every pixel with a reading costs
//!
//! - where the hand is drawn: its disagreement with the reading, at most [`TOLERANCE_M`];
//! - where it is not, but the reading lies within [`BAND_M`] of the hand's depth: the
//!   tolerance (a surface near the hand that the hypothesis leaves unexplained);
//! - elsewhere nothing (background the hypothesis rightly leaves empty);
//!
//! and the cost is their mean (m). Lower is better.
//!
//! What it is used for, and what not (docs/method.md, "The depth check"): the estimate is
//! scored against its twin turned over about the finger axis (palm for back). How much better
//! the estimate explains the depth than its twin ([`DepthCheck::margin_m`]) tells good answers
//! from far ones about as well as the dense head's vote spread does, and the two together
//! better than either; the published confidence is calibrated on both. Taking the twin where it
//! scores better was measured and makes the answers worse (the open hand is not the hand's own
//! articulation), so the check never changes an orientation.

use nalgebra::{Point3, Rotation3, Vector3};

use crate::crop::CropBox;
use crate::geometry::mirror_point;
use crate::geometry::Side;
use crate::hand_shape::{keypoints, PlacedHand};
use crate::{DepthView, PinholeCamera};
use hand_mesh::{DepthBuffer, HandModel, Intrinsics, JointAngles, Mesh, MeshError, Viewport};

/// A pixel's disagreement counts at most this (m): a pixel the hypothesis puts on another
/// surface costs the same however far that surface is.
pub const TOLERANCE_M: f64 = 0.03;
/// A reading this close to the hand's depth (m) is a surface the hypothesis should explain.
pub const BAND_M: f64 = 0.08;
/// Pixels whose disagreement is beyond this (m) do not move the slide onto the surface.
const SLIDE_WINDOW_M: f32 = 0.1;

/// The check of one answer: its cost and its turned-over twin's (m, [`cost`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthCheck {
    pub cost_m: f64,
    pub turned_over_cost_m: f64,
}

impl DepthCheck {
    /// How much better the answer explains the depth than its twin turned over about the
    /// finger axis (m): positive where the answer is the better of the two.
    pub fn margin_m(&self) -> f64 {
        self.turned_over_cost_m - self.cost_m
    }
}

/// The hand of each side at the origin in its own hand frame, scale 1: a hypothesis is this
/// turned and moved, open or with its fingers bent as the answer's joints say.
#[derive(Debug, Clone)]
pub struct HandShape {
    left: PlacedHand,
    right: PlacedHand,
    model: HandModel,
    placements: [Placement; 2],
    /// The mesh's triangles as each side draws them (a right hand's wound the other way).
    triangles: [Vec<[u32; 3]>; 2],
    /// Draw an answer with joints (the dense head's) with its fingers bent to them
    /// ([`HandModel::reaching`]) instead of open.
    pub articulated: bool,
}

/// How the mesh of one side sits in its hand frame: a mesh point `m` (mirrored for a right
/// hand) of the hand with centre `c` and frame `R` is at `c + R·model_from_hand⁻¹·(m − center)`.
#[derive(Debug, Clone, Copy)]
struct Placement {
    model_from_hand: Rotation3<f64>,
    center: Point3<f64>,
    side: Side,
}

impl Placement {
    fn of(model: &HandModel, side: Side) -> Self {
        let posed = model.pose(&JointAngles::default());
        let mirror = |p: &Point3<f64>| mirrored_for(side, p);
        let model_from_hand = keypoints(&posed, model)
            .map(mirror)
            .frame(side)
            .unwrap_or_else(|_| Rotation3::identity());
        Self {
            model_from_hand,
            center: mirror(&posed.center(model)),
            side,
        }
    }

    fn mirror(self, p: &Point3<f64>) -> Point3<f64> {
        mirrored_for(self.side, p)
    }

    /// A point of the hand at `center` with frame `camera_from_hand` in the mesh's own space.
    fn model_point(
        self,
        p: &Point3<f64>,
        center: &Point3<f64>,
        turn: &Rotation3<f64>,
    ) -> Point3<f64> {
        self.mirror(&(self.center + turn.inverse() * (p - center)))
    }

    /// A point of the mesh's own space placed with the hand at `center`, turned by `turn`.
    fn camera_point(
        self,
        m: &Point3<f64>,
        center: &Point3<f64>,
        turn: &Rotation3<f64>,
    ) -> Point3<f64> {
        center + turn * (self.mirror(m) - self.center)
    }
}

/// `p` of a left hand's mesh as the `side` hand has it (a right hand is its mirror image).
fn mirrored_for(side: Side, p: &Point3<f64>) -> Point3<f64> {
    match side {
        Side::Right => mirror_point(p),
        Side::Left => *p,
    }
}

impl HandShape {
    /// The vendored mesh, open.
    pub fn embedded() -> Result<Self, MeshError> {
        Ok(Self::new(&HandModel::embedded()?))
    }

    pub fn new(model: &HandModel) -> Self {
        let open = JointAngles::default();
        let at_origin = |side| {
            let origin = Point3::origin();
            let mut hand = PlacedHand::new(model, &open, side, 1.0, origin, Rotation3::identity());
            hand.mesh = clustered(&hand.mesh, CLUSTER_M);
            hand
        };
        Self {
            left: at_origin(Side::Left),
            right: at_origin(Side::Right),
            model: model.clone(),
            placements: [
                Placement::of(model, Side::Left),
                Placement::of(model, Side::Right),
            ],
            triangles: [
                model.triangles().to_vec(),
                // a mirror turns the winding inside out; keep normals pointing out of the skin
                model
                    .triangles()
                    .iter()
                    .map(|t| [t[0], t[2], t[1]])
                    .collect(),
            ],
            articulated: false,
        }
    }

    /// The vertices and triangles of the open `side` hand with its centre at `center` and its
    /// hand frame at `camera_from_hand`.
    pub fn placed(
        &self,
        side: Side,
        center: &Point3<f64>,
        camera_from_hand: &Rotation3<f64>,
    ) -> (Vec<Point3<f64>>, &[[u32; 3]]) {
        let hand = match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        };
        // the placed frame is the identity up to rounding: turn about the centre, then move
        let turn = camera_from_hand * hand.camera_from_hand.inverse();
        let vertices = hand
            .mesh
            .vertices
            .iter()
            .map(|v| center + turn * (v - hand.center))
            .collect();
        (vertices, &hand.mesh.triangles)
    }

    /// The `side` hand at `center` with frame `camera_from_hand`, its fingers bent so that
    /// they point at `joints` (camera frame, [`crate::JOINT_NAMES`] order), merged per
    /// [`CLUSTER_M`] cube ([`merged`]); and its twin, the same bent hand turned over about its
    /// finger axis.
    pub fn bent(
        &self,
        side: Side,
        center: &Point3<f64>,
        camera_from_hand: &Rotation3<f64>,
        joints: &[Point3<f64>],
    ) -> (Mesh, Mesh) {
        let which = usize::from(side == Side::Right);
        let place = self.placements[which];
        let turn = camera_from_hand * place.model_from_hand.inverse();
        let targets: Vec<Point3<f64>> = joints
            .iter()
            .map(|p| place.model_point(p, center, &turn))
            .collect();
        let posed = self.model.reaching(&targets);
        let placed = |turn: &Rotation3<f64>| {
            let vertices: Vec<Point3<f64>> = posed
                .vertices
                .iter()
                .map(|v| place.camera_point(v, center, turn))
                .collect();
            merged(&vertices, &self.triangles[which], CLUSTER_M)
        };
        let over = camera_from_hand * turned_over() * place.model_from_hand.inverse();
        (placed(&turn), placed(&over))
    }

    /// The check of the answer `camera_from_hand` for a `side` hand at `center` whose pose
    /// crop was `crop_box`; `joints`, where the answer has them and [`Self::articulated`] is
    /// set, bend its fingers (and its twin's, turned over with it). `None` where no pixel
    /// around the crop has a reading.
    #[allow(clippy::too_many_arguments)]
    pub fn check(
        &self,
        depth: &DepthView<'_>,
        camera: &PinholeCamera,
        crop_box: &CropBox,
        side: Side,
        center: &Point3<f64>,
        camera_from_hand: &Rotation3<f64>,
        joints: Option<&[Point3<f64>]>,
    ) -> Option<DepthCheck> {
        let over = camera_from_hand * turned_over();
        let cost_of = |vertices: &[Point3<f64>], triangles: &[[u32; 3]]| {
            cost(depth, camera, crop_box, vertices, triangles, center.z)
        };
        match joints.filter(|j| self.articulated && j.len() == crate::JOINTS) {
            Some(joints) => {
                let (answer, twin) = self.bent(side, center, camera_from_hand, joints);
                Some(DepthCheck {
                    cost_m: cost_of(&answer.vertices, &answer.triangles)?,
                    turned_over_cost_m: cost_of(&twin.vertices, &twin.triangles)?,
                })
            }
            None => {
                let open = |rotation: &Rotation3<f64>| {
                    let (vertices, triangles) = self.placed(side, center, rotation);
                    cost_of(&vertices, triangles)
                };
                Some(DepthCheck {
                    cost_m: open(camera_from_hand)?,
                    turned_over_cost_m: open(&over)?,
                })
            }
        }
    }
}

/// The check's mesh keeps one vertex per cube of this side (m): a pixel of a VGA depth camera
/// is 3.5 mm wide at 2 m, and the sensors' noise is larger.
pub const CLUSTER_M: f64 = 0.01;

/// `mesh` with its vertices merged per cube of side `cell_m` (each cube's mean), the triangles
/// that collapse dropped: the same surface, to within a cube, in fewer triangles.
pub fn clustered(mesh: &Mesh, cell_m: f64) -> Mesh {
    let mut merged = merged(&mesh.vertices, &mesh.triangles, cell_m);
    // the same triangle twice (from any of its corners, same winding) is drawn once: the first
    let mut keyed: Vec<([u32; 3], usize)> = merged
        .triangles
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let mut key = *t;
            let first = (0..3).min_by_key(|&c| key[c]).unwrap_or(0);
            key.rotate_left(first);
            (key, i)
        })
        .collect();
    keyed.sort_unstable();
    keyed.dedup_by_key(|(key, _)| *key);
    let mut kept: Vec<usize> = keyed.into_iter().map(|(_, i)| i).collect();
    kept.sort_unstable();
    merged.triangles = kept.into_iter().map(|i| merged.triangles[i]).collect();
    merged
}

/// [`clustered`] of the mesh `vertices`/`triangles`, with a triangle that several collapse into
/// drawn as often (the same depth drawn again changes no pixel): for a mesh drawn once. The
/// cubes' vertices come in the order their first vertex has, and each cube's mean sums its
/// vertices in that order.
pub fn merged(vertices: &[Point3<f64>], triangles: &[[u32; 3]], cell_m: f64) -> Mesh {
    let keys: Vec<[i64; 3]> = vertices
        .iter()
        .map(|v| [v.x, v.y, v.z].map(|c| floor(c / cell_m)))
        .collect();
    let lo = keys
        .iter()
        .fold([i64::MAX; 3], |a, k| [0, 1, 2].map(|i| a[i].min(k[i])));
    let hi = keys
        .iter()
        .fold([i64::MIN; 3], |a, k| [0, 1, 2].map(|i| a[i].max(k[i])));
    let dims = [0, 1, 2].map(|i| usize::try_from(hi[i] - lo[i] + 1).unwrap_or(0));
    // a hand is about 25 cubes across: its cubes fit a dense grid, each cube numbered as its
    // first vertex comes (a mesh far larger than a hand is grown as far as this allows)
    let cells = dims.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
    let mut grid = vec![u32::MAX; cells.filter(|&c| c <= 1 << 22).unwrap_or(0)];
    let mut sparse = std::collections::HashMap::new();
    let mut sums: Vec<(Vector3<f64>, f64)> = Vec::new();
    let index: Vec<u32> = keys
        .iter()
        .zip(vertices)
        .map(|(k, v)| {
            let slot = if grid.is_empty() {
                sparse.entry(*k).or_insert(u32::MAX)
            } else {
                let at = [0, 1, 2].map(|i| (k[i] - lo[i]) as usize);
                &mut grid[(at[0] * dims[1] + at[1]) * dims[2] + at[2]]
            };
            if *slot == u32::MAX {
                *slot = sums.len() as u32;
                sums.push((Vector3::zeros(), 0.0));
            }
            let c = *slot as usize;
            sums[c].0 += v.coords;
            sums[c].1 += 1.0;
            *slot
        })
        .collect();
    Mesh {
        vertices: sums.iter().map(|(sum, n)| Point3::from(sum / *n)).collect(),
        triangles: triangles
            .iter()
            .map(|t| t.map(|k| index[k as usize]))
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect(),
    }
}

/// `x.floor() as i64` without a call into the maths library (the baseline x86-64 target has
/// no rounding instruction), for |x| < 2⁶³.
fn floor(x: f64) -> i64 {
    let t = x as i64;
    t - i64::from((t as f64) > x)
}

/// The turn about the hand's own finger axis (y) that swaps palm and back.
pub fn turned_over() -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::y_axis(), std::f64::consts::PI)
}

/// The check looks at about this many pixels across the crop (the pose network sees 64):
/// a larger crop is sampled every `side / CHECK_PX`-th pixel, rendered at that resolution.
pub const CHECK_PX: f64 = 64.0;

/// The camera sampled every `step`-th pixel: pixel `(i, j)` of it is pixel `(i·step, j·step)`
/// of `camera`.
fn sampled(camera: &PinholeCamera, step: u32) -> Intrinsics {
    let s = f64::from(step);
    Intrinsics {
        fx: camera.fx / s,
        fy: camera.fy / s,
        cx: camera.cx / s,
        cy: camera.cy / s,
        width: camera.width.div_ceil(step),
        height: camera.height.div_ceil(step),
    }
}

/// The cost of the mesh `vertices`/`triangles` (camera frame) against `depth` around
/// `crop_box`, as the module says, on the square of pixels around the crop (its longer side,
/// within the image) sampled every [`CHECK_PX`]-th of it; `hand_z` is the hand's depth (m).
/// `None` where no pixel there has a reading.
pub fn cost(
    depth: &DepthView<'_>,
    camera: &PinholeCamera,
    crop_box: &CropBox,
    vertices: &[Point3<f64>],
    triangles: &[[u32; 3]],
    hand_z: f64,
) -> Option<f64> {
    let side = crop_box.size_px.x.max(crop_box.size_px.y);
    let step = (side / CHECK_PX).floor().clamp(1.0, 64.0) as u32;
    let grid = sampled(camera, step);
    let (c, r, s) = (crop_box.center_px, 0.5 * side, f64::from(step));
    let viewport = Viewport::around(
        grid,
        (c.x - r) / s,
        (c.y - r) / s,
        (c.x + r) / s,
        (c.y + r) / s,
    );
    let mut drawn = DepthBuffer::new(grid, viewport);
    drawn.mesh_front(vertices, triangles, 1);
    let width = viewport.width();
    // (observed, drawn) of every pixel with a reading
    let mut pixels = Vec::with_capacity(width * viewport.height());
    for j in 0..viewport.height() {
        for i in 0..width {
            let (x, y) = (
                i64::from(step) * (i64::from(viewport.x0) + i as i64),
                i64::from(step) * (i64::from(viewport.y0) + j as i64),
            );
            if let Some(o) = depth.depth_m(x, y) {
                pixels.push((o, drawn.depth[j * width + i]));
            }
        }
    }
    if pixels.is_empty() {
        return None;
    }
    let mut both: Vec<f32> = pixels
        .iter()
        .filter(|(o, d)| d.is_finite() && (d - o).abs() < SLIDE_WINDOW_M)
        .map(|(o, d)| d - o)
        .collect();
    let slide = if both.is_empty() {
        0.0
    } else {
        let mid = both.len() / 2;
        *both.select_nth_unstable_by(mid, f32::total_cmp).1
    };
    let (tolerance, band, hand_z) = (TOLERANCE_M as f32, BAND_M as f32, hand_z as f32);
    let sum: f64 = pixels
        .iter()
        .map(|&(o, d)| {
            let c = if d.is_finite() {
                (d - slide - o).abs().min(tolerance)
            } else if (o - hand_z).abs() < band {
                tolerance
            } else {
                0.0
            };
            f64::from(c)
        })
        .sum();
    Some(sum / pixels.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DepthData, DepthImage};
    use nalgebra::Vector2;

    /// The depth image of `vertices` alone (NaN where nothing is drawn).
    fn rendered(
        camera: &PinholeCamera,
        vertices: &[Point3<f64>],
        triangles: &[[u32; 3]],
    ) -> DepthImage {
        let mut buffer = DepthBuffer::new(camera, Viewport::full(camera));
        buffer.mesh(vertices, triangles, 1);
        let data = buffer
            .depth
            .iter()
            .map(|&z| if z.is_finite() { z } else { f32::NAN })
            .collect();
        DepthImage::new(camera.width, camera.height, DepthData::Metres(data)).unwrap()
    }

    fn crop_at(camera: &PinholeCamera, center: &Point3<f64>) -> CropBox {
        let px = camera.project(center).unwrap();
        let side = camera.focal_px() * 0.3 / center.z;
        CropBox {
            center_px: px,
            size_px: Vector2::new(side, side),
            angle_rad: 0.0,
        }
    }

    #[test]
    fn the_true_hypothesis_costs_nothing_and_its_twin_turned_over_costs_more() {
        let shape = HandShape::embedded().unwrap();
        let camera = PinholeCamera::xtion_vga();
        let center = Point3::new(0.05, -0.02, 1.2);
        // the back of a curled hand would tell palm from back; the open hand's thumb does
        let truth = Rotation3::from_euler_angles(0.4, -0.3, 0.8);
        let (v, t) = shape.placed(Side::Left, &center, &truth);
        let image = rendered(&camera, &v, t);
        let crop = crop_at(&camera, &center);
        let check = shape
            .check(
                &image.view(),
                &camera,
                &crop,
                Side::Left,
                &center,
                &truth,
                None,
            )
            .unwrap();
        assert!(check.cost_m < 1e-4, "{check:?}");
        assert!(check.margin_m() > 1e-3, "{check:?}");
        // the twin as the answer: the margin changes sign
        let twin = truth * turned_over();
        let flipped = shape
            .check(
                &image.view(),
                &camera,
                &crop,
                Side::Left,
                &center,
                &twin,
                None,
            )
            .unwrap();
        assert!(flipped.margin_m() < -1e-3, "{flipped:?}");
    }

    #[test]
    fn a_bent_hand_is_explained_by_its_joints_better_than_by_the_open_hand() {
        let model = HandModel::embedded().unwrap();
        let mut shape = HandShape::new(&model);
        shape.articulated = true;
        let camera = PinholeCamera::xtion_vga();
        let center = Point3::new(-0.04, 0.02, 1.0);
        let mut fist = JointAngles::default();
        for finger in ["index", "middle", "ring", "pinky"] {
            for joint in ["proximal", "intermediate", "distal"] {
                fist.rotations.push((
                    format!("{finger}-finger-phalanx-{joint}"),
                    Vector3::new(1.2, 0.0, 0.0),
                ));
            }
        }
        fist.rotations
            .push(("thumb-metacarpal".into(), Vector3::new(0.4, 0.6, 0.0)));
        for side in [Side::Left, Side::Right] {
            let truth = Rotation3::from_euler_angles(0.3, 0.5, -0.6);
            let hand = PlacedHand::new(&model, &fist, side, 1.0, center, truth);
            let image = rendered(&camera, &hand.mesh.vertices, &hand.mesh.triangles);
            let crop = crop_at(&camera, &center);
            let check = |joints| {
                shape
                    .check(
                        &image.view(),
                        &camera,
                        &crop,
                        side,
                        &hand.center,
                        &hand.camera_from_hand,
                        joints,
                    )
                    .unwrap()
            };
            let bent = check(Some(&hand.joints));
            let open = check(None);
            // what is left is the merged cubes and the thumb's roll, which joints do not fix
            assert!(bent.cost_m < 4e-3, "{side:?}: {bent:?} {open:?}");
            assert!(
                bent.cost_m < 0.5 * open.cost_m,
                "{side:?}: {bent:?} {open:?}"
            );
            assert!(bent.margin_m() > 1e-3, "{side:?}: {bent:?}");
            // the bent hand's own joints: the mesh reaches them
            let (mesh, _) = shape.bent(side, &hand.center, &hand.camera_from_hand, &hand.joints);
            let tip = hand.joints[9];
            let nearest = mesh
                .vertices
                .iter()
                .map(|v| (v - tip).norm())
                .fold(f64::MAX, f64::min);
            assert!(
                nearest < 0.015,
                "{side:?}: the index tip is {nearest} m from the mesh"
            );
        }
    }

    #[test]
    fn the_fast_floor_is_the_floor() {
        for x in [
            -2.5,
            -2.0,
            -1e-12,
            -0.0,
            0.0,
            1e-12,
            0.999_999,
            1.0,
            3.7,
            1e12 + 0.5,
        ] {
            assert_eq!(floor(x), x.floor() as i64, "{x}");
        }
    }

    #[test]
    fn the_clustered_mesh_is_the_hand_in_fewer_triangles() {
        let model = HandModel::embedded().unwrap();
        let origin = Point3::origin();
        let flat = JointAngles::default();
        let full = PlacedHand::new(
            &model,
            &flat,
            Side::Left,
            1.0,
            origin,
            Rotation3::identity(),
        )
        .mesh;
        let coarse = clustered(&full, CLUSTER_M);
        assert!(
            coarse.triangles.len() * 2 < full.triangles.len(),
            "{}",
            coarse.triangles.len()
        );
        // every vertex of the full mesh lies within a cube's diagonal of a coarse one
        for v in &full.vertices {
            let nearest = coarse
                .vertices
                .iter()
                .map(|c| (c - v).norm())
                .fold(f64::MAX, f64::min);
            assert!(nearest <= CLUSTER_M * 3f64.sqrt(), "{nearest}");
        }
    }

    #[test]
    fn the_faces_turned_towards_the_camera_draw_the_same_hand_as_the_whole_mesh() {
        let shape = HandShape::embedded().unwrap();
        let camera = PinholeCamera::xtion_vga();
        let center = Point3::new(0.02, 0.03, 0.9);
        for side in [Side::Left, Side::Right] {
            for k in 0..8 {
                let r = Rotation3::from_euler_angles(0.7 * f64::from(k), -0.4 * f64::from(k), 1.1);
                let (v, t) = shape.placed(side, &center, &r);
                let (mut all, mut front) = (
                    DepthBuffer::new(camera, Viewport::full(camera)),
                    DepthBuffer::new(camera, Viewport::full(camera)),
                );
                all.mesh(&v, t, 1);
                front.mesh_front(&v, t, 1);
                let drawn = all.depth.iter().filter(|z| z.is_finite()).count();
                let differ = all
                    .depth
                    .iter()
                    .zip(&front.depth)
                    .filter(|(a, b)| {
                        !(a.is_infinite() && b.is_infinite()) && (*a - *b).abs() > 1e-4
                    })
                    .count();
                // a few pixels on silhouette edges where a back face peeks past rounding
                assert!(
                    drawn > 500 && differ * 100 <= drawn,
                    "{side:?} {k}: {differ} of {drawn}"
                );
            }
        }
    }

    #[test]
    fn a_hand_slid_along_its_ray_still_costs_nothing_and_a_crop_of_holes_has_no_check() {
        let shape = HandShape::embedded().unwrap();
        let camera = PinholeCamera::xtion_vga();
        let center = Point3::new(0.0, 0.0, 2.0);
        let r = Rotation3::from_euler_angles(0.2, 0.1, -0.5);
        let (v, t) = shape.placed(Side::Right, &center, &r);
        let image = rendered(&camera, &v, t);
        let crop = crop_at(&camera, &center);
        let surface = center - Vector3::new(0.0, 0.0, 0.012);
        let check = shape
            .check(
                &image.view(),
                &camera,
                &crop,
                Side::Right,
                &surface,
                &r,
                None,
            )
            .unwrap();
        assert!(check.cost_m < 3e-3, "{check:?}");
        let empty =
            DepthImage::new(640, 480, DepthData::Metres(vec![f32::NAN; 640 * 480])).unwrap();
        assert_eq!(
            shape.check(
                &empty.view(),
                &camera,
                &crop,
                Side::Right,
                &center,
                &r,
                None
            ),
            None
        );
    }
}
