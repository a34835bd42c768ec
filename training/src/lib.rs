//! # hand_training
//!
//! What only training needs of the networks in [`estimator_core`]: each pose head's targets
//! and loss ([`HeadTraining`], [`Loss`]), the dense network's losses ([`DenseTraining`],
//! [`dense`]), saving and widening model files ([`StageNetTraining`]) and the denormal switch
//! ([`flush_denormals`]); the hand detector's targets, loss and saving ([`detector`]). The runtime — the ROS node, replay, the Python module — links only
//! `estimator_core`; the `train` command links this crate beside it.

mod denormals;
pub mod dense;
pub mod detector;
mod files;
mod heads;

pub use denormals::flush_denormals;
pub use dense::DenseTraining;
pub use files::StageNetTraining;
pub use heads::{HeadTraining, Loss};
