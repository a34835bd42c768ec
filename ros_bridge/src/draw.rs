//! Pictures of depth: colour maps, projected hand axes, contact sheets.

use estimator_core::{DepthView, PinholeCamera};
use image::{Rgb, RgbImage};
use nalgebra::{Point2, Point3, Rotation3};

/// A perceptual rainbow (near = warm, far = cool); invalid pixels are black.
pub fn colour_depth(depth_m: f32, near_m: f32, far_m: f32) -> Rgb<u8> {
    if !depth_m.is_finite() {
        return Rgb([0, 0, 0]);
    }
    let t = ((depth_m - near_m) / (far_m - near_m)).clamp(0.0, 1.0);
    // piecewise-linear approximation of the turbo colour map, reversed (near is red)
    let stops: [(f32, [f32; 3]); 6] = [
        (0.0, [0.85, 0.15, 0.05]),
        (0.2, [0.99, 0.55, 0.10]),
        (0.4, [0.85, 0.90, 0.20]),
        (0.6, [0.30, 0.95, 0.50]),
        (0.8, [0.15, 0.60, 0.95]),
        (1.0, [0.20, 0.15, 0.50]),
    ];
    let k = stops
        .iter()
        .rposition(|(s, _)| *s <= t)
        .unwrap_or(0)
        .min(stops.len() - 2);
    let (s0, c0) = stops[k];
    let (s1, c1) = stops[k + 1];
    let a = (t - s0) / (s1 - s0);
    let c = |i: usize| ((c0[i] * (1.0 - a) + c1[i] * a) * 255.0) as u8;
    Rgb([c(0), c(1), c(2)])
}

/// Draws a line of `thickness` px from `a` to `b` (clipped to the image).
pub fn line(img: &mut RgbImage, a: Point2<f64>, b: Point2<f64>, colour: Rgb<u8>, thickness: i64) {
    let steps = (b - a).norm().ceil().max(1.0) as usize;
    for s in 0..=steps {
        let p = a + (b - a) * (s as f64 / steps as f64);
        dot(img, p, colour, thickness / 2);
    }
}

/// A filled square of half-size `radius` px.
pub fn dot(img: &mut RgbImage, p: Point2<f64>, colour: Rgb<u8>, radius: i64) {
    let (w, h) = (i64::from(img.width()), i64::from(img.height()));
    for dy in -radius..=radius {
        for dx in -radius..=radius {
            let (x, y) = (p.x.round() as i64 + dx, p.y.round() as i64 + dy);
            if x >= 0 && y >= 0 && x < w && y < h {
                img.put_pixel(x as u32, y as u32, colour);
            }
        }
    }
}

pub const AXIS_COLOURS: [Rgb<u8>; 3] = [Rgb([255, 40, 40]), Rgb([40, 230, 40]), Rgb([60, 90, 255])];

/// What [`hand_overlay`] draws of a hand (camera frame).
#[derive(Debug, Clone, Copy)]
pub struct OverlayHand<'a> {
    pub center: &'a Point3<f64>,
    pub camera_from_hand: &'a Rotation3<f64>,
    pub keypoints: &'a estimator_core::HandKeypoints,
    pub tracker_guess: &'a Point3<f64>,
}

/// The hand frame's axes (8 cm long) at the hand centre, the keypoints and the tracker guess,
/// drawn into an image whose pixel `q` shows camera pixel `origin + q / scale`.
pub fn hand_overlay(
    img: &mut RgbImage,
    camera: &PinholeCamera,
    hand: OverlayHand<'_>,
    origin: Point2<f64>,
    scale: f64,
) {
    let project = |p: &Point3<f64>| {
        camera
            .project(p)
            .ok()
            .map(|q| Point2::from((q - origin) * scale))
    };
    axes_overlay(
        img,
        camera,
        hand.center,
        hand.camera_from_hand,
        origin,
        scale,
        2,
    );
    for p in [
        hand.keypoints.wrist,
        hand.keypoints.index_root,
        hand.keypoints.pinkie_root,
    ] {
        if let Some(q) = project(&p) {
            dot(img, q, Rgb([255, 255, 255]), 1);
        }
    }
    if let Some(g) = project(hand.tracker_guess) {
        let w = Rgb([255, 0, 255]);
        line(
            img,
            g - nalgebra::Vector2::new(4.0, 0.0),
            g + nalgebra::Vector2::new(4.0, 0.0),
            w,
            1,
        );
        line(
            img,
            g - nalgebra::Vector2::new(0.0, 4.0),
            g + nalgebra::Vector2::new(0.0, 4.0),
            w,
            1,
        );
    }
}

/// A rotation's axes (8 cm long, x red, y green, z blue) at `center`, drawn into an image whose
/// pixel `q` shows camera pixel `origin + q / scale`.
pub fn axes_overlay(
    img: &mut RgbImage,
    camera: &PinholeCamera,
    center: &Point3<f64>,
    camera_from_hand: &Rotation3<f64>,
    origin: Point2<f64>,
    scale: f64,
    thickness: i64,
) {
    let project = |p: &Point3<f64>| {
        camera
            .project(p)
            .ok()
            .map(|q| Point2::from((q - origin) * scale))
    };
    let Some(c) = project(center) else { return };
    for (k, colour) in AXIS_COLOURS.iter().enumerate() {
        let tip = center + camera_from_hand.matrix().column(k).into_owned() * 0.08;
        if let Some(t) = project(&tip) {
            line(img, c, t, *colour, thickness);
        }
    }
}

/// A square window of the depth image, `side_px` wide around `center`, enlarged to `size` px
/// by nearest neighbour (so the sensor's pixels stay visible); returns it with its origin and scale.
pub fn zoom(
    depth: &DepthView<'_>,
    center: Point2<f64>,
    side_px: f64,
    size: u32,
    near_far: (f32, f32),
) -> (RgbImage, Point2<f64>, f64) {
    let origin = center - nalgebra::Vector2::new(side_px, side_px) / 2.0;
    let scale = f64::from(size) / side_px;
    let img = RgbImage::from_fn(size, size, |x, y| {
        let u = (origin.x + (f64::from(x) + 0.5) / scale).floor() as i64;
        let v = (origin.y + (f64::from(y) + 0.5) / scale).floor() as i64;
        colour_depth(
            depth.depth_m(u, v).unwrap_or(f32::NAN),
            near_far.0,
            near_far.1,
        )
    });
    (img, origin, scale)
}

/// One hand for [`estimates_sheet`].
#[derive(Debug, Clone, Copy)]
pub struct SheetHand {
    pub center: Point3<f64>,
    pub camera_from_hand: Rotation3<f64>,
    pub tracker_guess: Point3<f64>,
    /// Side of the pose crop's box (image px).
    pub box_px: f64,
}

/// The node's debug image: per hand a close-up of the depth around the estimated centre (the
/// pose crop's box) with the estimated axes (x red, y green, z blue) and the tracker's guess.
pub fn estimates_sheet(
    depth: &DepthView<'_>,
    camera: &PinholeCamera,
    hands: &[SheetHand],
) -> RgbImage {
    let tiles: Vec<RgbImage> = hands
        .iter()
        .map(
            |SheetHand {
                 center,
                 camera_from_hand: rotation,
                 tracker_guess: guess,
                 box_px: side_px,
             }| {
                let px = camera
                    .project(center)
                    .unwrap_or_else(|_| Point2::new(camera.cx, camera.cy));
                let z = center.z as f32;
                let (mut tile, origin, scale) =
                    zoom(depth, px, side_px * 1.25, 192, (z - 0.2, z + 0.2));
                axes_overlay(&mut tile, camera, center, rotation, origin, scale, 2);
                if let Ok(g) = camera.project(guess) {
                    let g = Point2::from((g - origin) * scale);
                    let w = Rgb([255, 0, 255]);
                    line(
                        &mut tile,
                        g - nalgebra::Vector2::new(5.0, 0.0),
                        g + nalgebra::Vector2::new(5.0, 0.0),
                        w,
                        1,
                    );
                    line(
                        &mut tile,
                        g - nalgebra::Vector2::new(0.0, 5.0),
                        g + nalgebra::Vector2::new(0.0, 5.0),
                        w,
                        1,
                    );
                }
                tile
            },
        )
        .collect();
    sheet(&tiles, tiles.len().clamp(1, 4))
}

/// Places `b` to the right of `a` (same height).
pub fn beside(a: &RgbImage, b: &RgbImage) -> RgbImage {
    let mut out = RgbImage::from_pixel(
        a.width() + 2 + b.width(),
        a.height().max(b.height()),
        Rgb([255, 255, 255]),
    );
    image::imageops::overlay(&mut out, a, 0, 0);
    image::imageops::overlay(&mut out, b, i64::from(a.width() + 2), 0);
    out
}

/// Tiles equally sized images into a sheet `columns` wide.
pub fn sheet(tiles: &[RgbImage], columns: usize) -> RgbImage {
    let Some(first) = tiles.first() else {
        return RgbImage::new(1, 1);
    };
    let (tw, th) = (first.width(), first.height());
    let rows = tiles.len().div_ceil(columns);
    let mut out = RgbImage::from_pixel(
        tw * columns as u32 + 4 * (columns as u32 - 1),
        th * rows as u32 + 4 * (rows as u32 - 1),
        Rgb([255, 255, 255]),
    );
    for (i, tile) in tiles.iter().enumerate() {
        let (c, r) = ((i % columns) as u32, (i / columns) as u32);
        image::imageops::overlay(
            &mut out,
            tile,
            i64::from(c * (tw + 4)),
            i64::from(r * (th + 4)),
        );
    }
    out
}
