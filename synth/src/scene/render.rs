//! Rendering a scene: the exact z-buffer of its meshes, the sensor's image of it, and the same
//! scene with its hand turned to another orientation (a hypothesis to compare with the depth).

use nalgebra::Rotation3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use super::{object, Scene};
use crate::raster::{DepthBuffer, Viewport};
use crate::sensors::SensorNoise;
use crate::shapes::Mesh;
use estimator_core::{DepthData, DepthImage, PinholeCamera};

/// The exact z-buffer of `meshes` (with their object ids) in `viewport`.
pub fn rasterize_meshes(
    camera: &PinholeCamera,
    meshes: &[(Mesh, u8)],
    viewport: Viewport,
) -> DepthBuffer {
    let mut buffer = DepthBuffer::new(*camera, viewport);
    for (mesh, id) in meshes {
        buffer.mesh(&mesh.vertices, &mesh.triangles, *id);
    }
    buffer
}

/// The sensor's image of `meshes` in `viewport`, as a full-size 32FC1 image (`NaN` outside the
/// viewport and where the sensor measures nothing), and the exact z-buffer it came from.
pub fn render_meshes(
    camera: &PinholeCamera,
    noise: &SensorNoise,
    meshes: &[(Mesh, u8)],
    noise_seed: u64,
    viewport: Viewport,
) -> (DepthImage, DepthBuffer) {
    let buffer = rasterize_meshes(camera, meshes, viewport);
    let mut rng = ChaCha8Rng::seed_from_u64(noise_seed);
    let noisy = noise.apply(&buffer, &mut rng);
    let (w, h) = (camera.width as usize, camera.height as usize);
    let mut metres = vec![f32::NAN; w * h];
    let vw = viewport.width();
    for (row, chunk) in noisy.chunks_exact(vw.max(1)).enumerate() {
        let start = (viewport.y0 as usize + row) * w + viewport.x0 as usize;
        metres[start..start + vw].copy_from_slice(chunk);
    }
    let image = DepthImage::new(camera.width, camera.height, DepthData::Metres(metres))
        .unwrap_or_else(|_| unreachable!("the buffer has the camera's size"));
    (image, buffer)
}

impl Scene {
    /// The sensor's image of `viewport` as a full-size 32FC1 image (`NaN` outside the viewport
    /// and where the sensor measures nothing), and the exact z-buffer it came from.
    pub fn render(&self, viewport: Viewport) -> (DepthImage, DepthBuffer) {
        render_meshes(
            &self.camera,
            &self.noise,
            &self.meshes,
            self.noise_seed,
            viewport,
        )
    }

    /// The whole frame.
    pub fn render_frame(&self) -> (DepthImage, DepthBuffer) {
        self.render(Viewport::full(self.camera))
    }

    /// The exact z-buffer of `viewport` with the hand turned about its centre to
    /// `camera_from_hand` (the rest of the scene as it is): what the camera would see were the
    /// hand at that orientation, its articulation kept.
    pub fn rasterize_with_hand_at(
        &self,
        camera_from_hand: &Rotation3<f64>,
        viewport: Viewport,
    ) -> DepthBuffer {
        let turn = camera_from_hand * self.hand.camera_from_hand.inverse();
        let c = self.hand.center;
        let mut hand = self
            .meshes
            .iter()
            .find(|(_, id)| *id == object::HAND)
            .map(|(m, _)| m.clone())
            .unwrap_or_default();
        for v in &mut hand.vertices {
            *v = c + turn * (*v - c);
        }
        self.rasterize_with_hand(&hand, viewport)
    }

    /// The exact z-buffer of `viewport` with `hand` in place of the scene's hand.
    pub fn rasterize_with_hand(&self, hand: &Mesh, viewport: Viewport) -> DepthBuffer {
        let mut meshes: Vec<(Mesh, u8)> = self
            .meshes
            .iter()
            .filter(|(_, id)| *id != object::HAND)
            .cloned()
            .collect();
        meshes.push((hand.clone(), object::HAND));
        rasterize_meshes(&self.camera, &meshes, viewport)
    }
}
