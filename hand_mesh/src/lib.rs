//! # hand_mesh
//!
//! The skinned WebXR hand mesh, posed by linear-blend skinning ([`model`]), and an exact
//! z-buffer rasteriser ([`raster`]). The simulator (`hand_synth`) renders its hands with them;
//! the estimator (`estimator_core`) renders its hypotheses with them to check each answer
//! against the depth it came from. Neither knows about cameras beyond a pinhole's intrinsics
//! ([`raster::Intrinsics`]), so this crate depends on no other of the product's.

pub mod assets;
pub mod model;
pub mod raster;

pub use model::{HandModel, JointAngles, MeshError, PosedHand, FINGERS, JOINT_NAMES};
pub use raster::{DepthBuffer, Intrinsics, Viewport};

use nalgebra::Point3;

/// An indexed triangle mesh in the camera frame.
#[derive(Debug, Clone, Default)]
pub struct Mesh {
    pub vertices: Vec<Point3<f64>>,
    pub triangles: Vec<[u32; 3]>,
}
