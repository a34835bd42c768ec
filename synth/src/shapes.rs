//! Triangle meshes of the scene's simple shapes: limbs, boxes, spheres, planes.

use nalgebra::{Point3, Rotation3, Vector3};

pub use hand_mesh::Mesh;

/// How the shapes below are built, vertex by vertex and quad by quad.
trait Build {
    fn push_vertex(&mut self, p: Point3<f64>) -> u32;
    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32);
}

impl Build for Mesh {
    fn push_vertex(&mut self, p: Point3<f64>) -> u32 {
        self.vertices.push(p);
        (self.vertices.len() - 1) as u32
    }

    fn quad(&mut self, a: u32, b: u32, c: u32, d: u32) {
        self.triangles.push([a, b, c]);
        self.triangles.push([a, c, d]);
    }
}

/// Segments around a limb's circumference.
const RING: usize = 14;

/// A limb from `start` to `end`: an elliptic truncated cone with semi-axes `start_radii` at
/// `start` and `end_radii` at `end`, the first axis along `across`, closed by a dome at each end.
pub fn limb(
    start: Point3<f64>,
    end: Point3<f64>,
    across: Vector3<f64>,
    start_radii: (f64, f64),
    end_radii: (f64, f64),
) -> Mesh {
    let axis = end - start;
    let length = axis.norm();
    let mut mesh = Mesh::default();
    if length < 1e-9 {
        return mesh;
    }
    let along = axis / length;
    let u = (across - along * across.dot(&along))
        .try_normalize(1e-9)
        .unwrap_or_else(|| any_orthogonal(&along));
    let v = along.cross(&u);
    // Rings: start dome (2 rings), body start, body end, end dome (2 rings); caps at the poles.
    let dome = |r: (f64, f64), t: f64| (r.0 * t, r.1 * t);
    let rings: [(f64, (f64, f64)); 6] = [
        (-0.6 * start_radii.1, dome(start_radii, 0.55)),
        (-0.25 * start_radii.1, dome(start_radii, 0.9)),
        (0.0, start_radii),
        (length, end_radii),
        (length + 0.25 * end_radii.1, dome(end_radii, 0.9)),
        (length + 0.6 * end_radii.1, dome(end_radii, 0.55)),
    ];
    let mut ring_start = Vec::new();
    for (s, (ra, rb)) in rings {
        ring_start.push(mesh.vertices.len() as u32);
        for k in 0..RING {
            let phi = k as f64 / RING as f64 * std::f64::consts::TAU;
            let p = start + along * s + u * (ra * phi.cos()) + v * (rb * phi.sin());
            mesh.push_vertex(p);
        }
    }
    for r in 0..rings.len() - 1 {
        for k in 0..RING as u32 {
            let (a, b) = (ring_start[r] + k, ring_start[r] + (k + 1) % RING as u32);
            let (c, d) = (
                ring_start[r + 1] + (k + 1) % RING as u32,
                ring_start[r + 1] + k,
            );
            mesh.quad(a, b, c, d);
        }
    }
    let pole_start = mesh.push_vertex(start - along * (0.8 * start_radii.1));
    let pole_end = mesh.push_vertex(start + along * (length + 0.8 * end_radii.1));
    let last = ring_start[rings.len() - 1];
    for k in 0..RING as u32 {
        mesh.triangles.push([
            pole_start,
            ring_start[0] + (k + 1) % RING as u32,
            ring_start[0] + k,
        ]);
        mesh.triangles
            .push([pole_end, last + k, last + (k + 1) % RING as u32]);
    }
    mesh
}

/// A box of half-extents `half` centred at `center`, axes rotated by `rotation`.
pub fn cuboid(center: Point3<f64>, half: Vector3<f64>, rotation: &Rotation3<f64>) -> Mesh {
    let mut mesh = Mesh::default();
    for k in 0..8 {
        let sign = |bit: usize| if k & bit == 0 { -1.0 } else { 1.0 };
        let local = Vector3::new(sign(1) * half.x, sign(2) * half.y, sign(4) * half.z);
        mesh.push_vertex(center + rotation * local);
    }
    for [a, b, c, d] in [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ] {
        mesh.quad(a, b, c, d);
    }
    mesh
}

/// A UV sphere.
pub fn sphere(center: Point3<f64>, radius: f64) -> Mesh {
    let (stacks, slices) = (10usize, 16usize);
    let mut mesh = Mesh::default();
    for i in 0..=stacks {
        let theta = i as f64 / stacks as f64 * std::f64::consts::PI;
        for j in 0..slices {
            let phi = j as f64 / slices as f64 * std::f64::consts::TAU;
            let d = Vector3::new(
                theta.sin() * phi.cos(),
                theta.cos(),
                theta.sin() * phi.sin(),
            );
            mesh.push_vertex(center + d * radius);
        }
    }
    for i in 0..stacks as u32 {
        for j in 0..slices as u32 {
            let s = slices as u32;
            let (a, b) = (i * s + j, i * s + (j + 1) % s);
            mesh.quad(a, b, b + s, a + s);
        }
    }
    mesh
}

/// A square of side `2·half` through `center` with normal `normal` (a wall, a floor).
pub fn plane(center: Point3<f64>, normal: Vector3<f64>, half: f64) -> Mesh {
    let n = normal.normalize();
    let u = any_orthogonal(&n);
    let v = n.cross(&u);
    let mut mesh = Mesh::default();
    for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        mesh.push_vertex(center + u * (a * half) + v * (b * half));
    }
    mesh.quad(0, 1, 2, 3);
    mesh
}

fn any_orthogonal(n: &Vector3<f64>) -> Vector3<f64> {
    let helper = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    n.cross(&helper).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_limb_reaches_from_start_to_end_within_its_radii() {
        let (s, e) = (Point3::new(0.0, 0.0, 1.0), Point3::new(0.0, 0.3, 1.0));
        let m = limb(s, e, Vector3::x(), (0.03, 0.02), (0.04, 0.035));
        for p in &m.vertices {
            let t = (p - s).dot(&Vector3::y());
            assert!((-0.03..=0.33).contains(&t), "{t}");
            assert!((p - s - Vector3::y() * t).norm() <= 0.04 + 1e-9);
        }
        assert!(m
            .triangles
            .iter()
            .flatten()
            .all(|&i| (i as usize) < m.vertices.len()));
    }

    #[test]
    fn boxes_spheres_and_planes_are_closed_where_they_should_be() {
        let b = cuboid(
            Point3::origin(),
            Vector3::new(1.0, 2.0, 3.0),
            &Rotation3::identity(),
        );
        assert_eq!((b.vertices.len(), b.triangles.len()), (8, 12));
        let s = sphere(Point3::new(0.0, 0.0, 2.0), 0.1);
        assert!(s
            .vertices
            .iter()
            .all(|p| ((p - Point3::new(0.0, 0.0, 2.0)).norm() - 0.1).abs() < 1e-12));
        let p = plane(Point3::new(0.0, 0.0, 3.0), Vector3::z(), 2.0);
        assert!(p.vertices.iter().all(|v| (v.z - 3.0).abs() < 1e-12));
    }
}
