//! Exact z-buffer rasterisation of triangles in the camera frame.
//!
//! Perspective-correct: `1/z` is affine in image coordinates, so it is interpolated with the
//! screen-space barycentrics and inverted per pixel. Triangles crossing the near plane are
//! clipped, so floors and walls may extend behind the camera. Each pixel also keeps the cosine
//! between its surface normal and the viewing ray (for the sensor's grazing-angle dropouts) and
//! the id of the object it shows.

use nalgebra::{Point2, Point3, Vector3};

/// What the rasteriser needs of a camera: a pinhole's intrinsics and its image size (pixels).
/// Pixel `(x, y)` is the ray through `((x - cx) / fx, (y - cy) / fy, 1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

/// Geometry closer than this to the camera is clipped away.
pub const NEAR_M: f64 = 0.05;

/// A pixel rectangle `[x0, x1) × [y0, y1)` of the image.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Viewport {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl Viewport {
    pub fn full(camera: impl Into<Intrinsics>) -> Self {
        let camera = camera.into();
        Self {
            x0: 0,
            y0: 0,
            x1: camera.width,
            y1: camera.height,
        }
    }

    /// The pixels within `margin_px` of a box `[u0, u1] × [v0, v1]`, clipped to the image.
    pub fn around(camera: impl Into<Intrinsics>, u0: f64, v0: f64, u1: f64, v1: f64) -> Self {
        let camera = camera.into();
        let clip = |x: f64, max: u32| x.clamp(0.0, f64::from(max)) as u32;
        Self {
            x0: clip(u0.floor(), camera.width),
            y0: clip(v0.floor(), camera.height),
            x1: clip(u1.ceil() + 1.0, camera.width),
            y1: clip(v1.ceil() + 1.0, camera.height),
        }
    }

    pub fn width(&self) -> usize {
        self.x1.saturating_sub(self.x0) as usize
    }

    pub fn height(&self) -> usize {
        self.y1.saturating_sub(self.y0) as usize
    }
}

/// Object ids of a rendered pixel.
pub const EMPTY: u8 = 0;

/// The rendered surfaces of one viewport.
#[derive(Debug, Clone)]
pub struct DepthBuffer {
    pub camera: Intrinsics,
    pub viewport: Viewport,
    /// Depth along the optical axis in metres, `INFINITY` where nothing was drawn.
    pub depth: Vec<f32>,
    /// |cos| of the angle between the surface normal and the viewing ray.
    pub cos_incidence: Vec<f32>,
    /// Which object each pixel shows (`EMPTY` for none).
    pub object: Vec<u8>,
}

impl DepthBuffer {
    pub fn new(camera: impl Into<Intrinsics>, viewport: Viewport) -> Self {
        let camera = camera.into();
        let n = viewport.width() * viewport.height();
        Self {
            camera,
            viewport,
            depth: vec![f32::INFINITY; n],
            cos_incidence: vec![1.0; n],
            object: vec![EMPTY; n],
        }
    }

    /// Index of image pixel `(x, y)` in the buffers, if inside the viewport.
    #[inline]
    pub fn index(&self, x: i64, y: i64) -> Option<usize> {
        let vp = self.viewport;
        let inside = x >= i64::from(vp.x0)
            && x < i64::from(vp.x1)
            && y >= i64::from(vp.y0)
            && y < i64::from(vp.y1);
        inside
            .then(|| (y - i64::from(vp.y0)) as usize * vp.width() + (x - i64::from(vp.x0)) as usize)
    }

    /// Draws one triangle (camera-frame vertices) of object `id`.
    pub fn triangle(&mut self, a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, id: u8) {
        let normal = (b - a).cross(&(c - a));
        let Some(normal) = normal.try_normalize(1e-15) else {
            return;
        };
        let (za, zb, zc) = (a.z >= NEAR_M, b.z >= NEAR_M, c.z >= NEAR_M);
        match (za as u8) + (zb as u8) + (zc as u8) {
            3 => self.clipped_triangle(a, b, c, &normal, id),
            0 => {}
            _ => {
                // Sutherland–Hodgman against z = NEAR_M, then a fan.
                let verts = [a, b, c];
                let mut poly: Vec<Point3<f64>> = Vec::with_capacity(4);
                for k in 0..3 {
                    let (p, q) = (verts[k], verts[(k + 1) % 3]);
                    let (p_in, q_in) = (p.z >= NEAR_M, q.z >= NEAR_M);
                    if p_in {
                        poly.push(*p);
                    }
                    if p_in != q_in {
                        let t = (NEAR_M - p.z) / (q.z - p.z);
                        poly.push(p + (q - p) * t);
                    }
                }
                for k in 1..poly.len().saturating_sub(1) {
                    self.clipped_triangle(&poly[0], &poly[k], &poly[k + 1], &normal, id);
                }
            }
        }
    }

    fn clipped_triangle(
        &mut self,
        a: &Point3<f64>,
        b: &Point3<f64>,
        c: &Point3<f64>,
        normal: &Vector3<f64>,
        id: u8,
    ) {
        let cam = self.camera;
        let proj =
            |p: &Point3<f64>| Point2::new(cam.fx * p.x / p.z + cam.cx, cam.fy * p.y / p.z + cam.cy);
        let (pa, pb, pc) = (proj(a), proj(b), proj(c));
        let area = (pb.x - pa.x) * (pc.y - pa.y) - (pb.y - pa.y) * (pc.x - pa.x);
        if area.abs() < 1e-12 {
            return;
        }
        let vp = self.viewport;
        let min_x = pa.x.min(pb.x).min(pc.x).ceil().max(f64::from(vp.x0));
        let max_x = pa.x.max(pb.x).max(pc.x).floor().min(f64::from(vp.x1) - 1.0);
        let min_y = pa.y.min(pb.y).min(pc.y).ceil().max(f64::from(vp.y0));
        let max_y = pa.y.max(pb.y).max(pc.y).floor().min(f64::from(vp.y1) - 1.0);
        if min_x > max_x || min_y > max_y {
            return;
        }
        let (ia, ib, ic) = (1.0 / a.z, 1.0 / b.z, 1.0 / c.z);
        let inv_area = 1.0 / area;
        let width = vp.width();
        for y in min_y as i64..=max_y as i64 {
            let fy = y as f64;
            for x in min_x as i64..=max_x as i64 {
                let fx = x as f64;
                let w0 = ((pb.x - fx) * (pc.y - fy) - (pb.y - fy) * (pc.x - fx)) * inv_area;
                let w1 = ((pc.x - fx) * (pa.y - fy) - (pc.y - fy) * (pa.x - fx)) * inv_area;
                let w2 = 1.0 - w0 - w1;
                if w0 < 0.0 || w1 < 0.0 || w2 < 0.0 {
                    continue;
                }
                let z = (1.0 / (w0 * ia + w1 * ib + w2 * ic)) as f32;
                let i = (y - i64::from(vp.y0)) as usize * width + (x - i64::from(vp.x0)) as usize;
                if z < self.depth[i] {
                    self.depth[i] = z;
                    let ray = Vector3::new((fx - cam.cx) / cam.fx, (fy - cam.cy) / cam.fy, 1.0)
                        .normalize();
                    self.cos_incidence[i] = normal.dot(&ray).abs() as f32;
                    self.object[i] = id;
                }
            }
        }
    }

    /// Draws the triangles of a closed mesh whose outward normals (the winding's
    /// `(b − a) × (c − a)`) face the camera: where the mesh is closed and its winding
    /// consistent, the same picture as [`Self::mesh`] for about half the work (the faces turned
    /// away lie behind the ones turned towards the camera).
    pub fn mesh_front(&mut self, vertices: &[Point3<f64>], triangles: &[[u32; 3]], id: u8) {
        for t in triangles {
            let (a, b, c) = (
                &vertices[t[0] as usize],
                &vertices[t[1] as usize],
                &vertices[t[2] as usize],
            );
            if (b - a).cross(&(c - a)).dot(&a.coords) < 0.0 {
                self.triangle(a, b, c, id);
            }
        }
    }

    /// Draws an indexed mesh.
    pub fn mesh(&mut self, vertices: &[Point3<f64>], triangles: &[[u32; 3]], id: u8) {
        for t in triangles {
            self.triangle(
                &vertices[t[0] as usize],
                &vertices[t[1] as usize],
                &vertices[t[2] as usize],
                id,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A 640 × 480 camera with the Xtion's focal length.
    fn vga() -> Intrinsics {
        Intrinsics {
            fx: 570.3422,
            fy: 570.3422,
            cx: 319.5,
            cy: 239.5,
            width: 640,
            height: 480,
        }
    }

    fn square(z: f64, half: f64) -> [Point3<f64>; 4] {
        [
            Point3::new(-half, -half, z),
            Point3::new(half, -half, z),
            Point3::new(half, half, z),
            Point3::new(-half, half, z),
        ]
    }

    #[test]
    fn a_fronto_parallel_square_renders_at_its_depth_and_size() {
        let cam = vga();
        let mut buf = DepthBuffer::new(cam, Viewport::full(cam));
        let s = square(2.0, 0.1);
        buf.mesh(&s, &[[0, 1, 2], [0, 2, 3]], 1);
        let drawn: Vec<f32> = buf
            .depth
            .iter()
            .copied()
            .filter(|z| z.is_finite())
            .collect();
        let side_px = cam.fx * 0.2 / 2.0;
        assert!(
            (drawn.len() as f64 - side_px * side_px).abs() < 2.0 * 2.0 * side_px,
            "{}",
            drawn.len()
        );
        assert!(drawn.iter().all(|&z| (z - 2.0).abs() < 1e-5));
        let i = buf.index(320, 240).unwrap();
        assert_relative_eq!(buf.cos_incidence[i], 1.0, epsilon = 1e-3);
    }

    #[test]
    fn a_tilted_plane_has_perspective_correct_depth() {
        let cam = vga();
        let mut buf = DepthBuffer::new(cam, Viewport::full(cam));
        // Plane z = 2 + 0.5·x, seen across the image.
        let quad = [
            Point3::new(-1.0, -1.0, 1.5),
            Point3::new(1.0, -1.0, 2.5),
            Point3::new(1.0, 1.0, 2.5),
            Point3::new(-1.0, 1.0, 1.5),
        ];
        buf.mesh(&quad, &[[0, 1, 2], [0, 2, 3]], 1);
        for (x, y) in [(100, 100), (320, 240), (600, 400)] {
            let z = f64::from(buf.depth[buf.index(x, y).unwrap()]);
            // The ray through the pixel hits the plane at the rendered depth.
            let px = (x as f64 - cam.cx) / cam.fx * z;
            assert_relative_eq!(z, 2.0 + 0.5 * px, epsilon = 1e-5);
        }
    }

    #[test]
    fn the_nearer_surface_wins_and_the_near_plane_clips() {
        let cam = vga();
        let mut buf = DepthBuffer::new(cam, Viewport::full(cam));
        let far = square(3.0, 5.0);
        let near = square(1.0, 0.05);
        buf.mesh(&near, &[[0, 1, 2], [0, 2, 3]], 2);
        buf.mesh(&far, &[[0, 1, 2], [0, 2, 3]], 1);
        let centre = buf.index(320, 240).unwrap();
        assert_eq!((buf.depth[centre], buf.object[centre]), (1.0, 2));
        // A floor running from behind the camera to far away: clipped, no panic, drawn below.
        let floor = [
            Point3::new(-5.0, 1.0, -2.0),
            Point3::new(5.0, 1.0, -2.0),
            Point3::new(5.0, 1.0, 10.0),
            Point3::new(-5.0, 1.0, 10.0),
        ];
        let mut buf = DepthBuffer::new(cam, Viewport::full(cam));
        buf.mesh(&floor, &[[0, 1, 2], [0, 2, 3]], 3);
        let bottom = buf.depth[buf.index(320, 479).unwrap()];
        let expected = cam.fy * 1.0 / (479.0 - cam.cy);
        assert!(
            (f64::from(bottom) - expected).abs() < 1e-3,
            "{bottom} vs {expected}"
        );
        assert!(
            buf.depth[buf.index(320, 100).unwrap()].is_infinite(),
            "nothing above the horizon"
        );
    }

    #[test]
    fn a_viewport_renders_only_its_pixels() {
        let cam = vga();
        let vp = Viewport {
            x0: 300,
            y0: 220,
            x1: 340,
            y1: 260,
        };
        let mut buf = DepthBuffer::new(cam, vp);
        buf.mesh(&square(2.0, 5.0), &[[0, 1, 2], [0, 2, 3]], 1);
        assert_eq!(buf.depth.len(), 40 * 40);
        assert!(buf.depth.iter().all(|&z| (z - 2.0).abs() < 1e-5));
        assert_eq!(buf.index(299, 230), None);
    }
}
