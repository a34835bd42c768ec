//! # hand_synth
//!
//! Synthetic depth frames of articulated hands with exact labels: the training and test data of
//! hand_orientation. The embedded WebXR hand mesh, posed by linear-blend skinning
//! ([`hand_model`], from the `hand_mesh` crate the estimator's depth check shares); scenes of a hand, its arm and body, a room, occluders and held objects
//! ([`scene`]), rasterised ([`raster`]) through a depth camera's noise model (the Kinect's,
//! [`noise`], or another camera's, [`sensors`]); people moving over time
//! for the simulator ([`people`]); the seeded training sample stream ([`samples`]).
//!
//! The runtime (`estimator_core`) does not depend on this crate.

pub use hand_mesh::{assets, model as hand_model, raster};

pub mod articulation;

pub use articulation::{sample_angles, PoseClass};
pub use hand_model::{HandModel, JointAngles, PosedHand};
pub mod detection;
pub mod noise;
pub mod people;
pub mod scene;
pub mod sensors;
pub mod shapes;

pub use detection::{DetectionFrame, FrameKind, HandTruth, PeopleClip};
pub use noise::KinectNoise;
pub use people::{SimConfig, SimHand, SimWorld, HAND_IDS};
pub use raster::{DepthBuffer, Viewport};
pub use scene::{HandLabel, OrientationSampler, PlacedHand, Scene, SceneConfig};
pub use sensors::{SensorNoise, SensorProfile, StereoNoise, TofNoise};

/// The seed of item `index` of the stream `stream_seed` (SplitMix64: neighbouring indices and
/// neighbouring streams give unrelated seeds).
pub fn item_seed(stream_seed: u64, index: u64) -> u64 {
    let mut z = stream_seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add(index)
        .wrapping_add(0x632B_E59B_D9B4_E019);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
pub mod samples;
pub use samples::{Sample, SampleConfig, SampleMeta, SampleStream, Stage};
