//! The one integration-test binary of the workspace (`cargo test -p integration_tests`).

mod libtorch;
mod ros;
mod ros_to_crop;
