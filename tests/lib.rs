//! Integration tests live in `integration/`; this crate has no library code.
pub mod ros_procs;
