//! libgomp's wait policy for the processes that run the networks (the node and the CLI; the
//! library leaves the process alone).
//!
//! After each parallel region libgomp keeps its idle OpenMP workers spinning for a while, unless
//! `OMP_WAIT_POLICY=PASSIVE` puts them to sleep at once; it reads the variable once, when it is
//! loaded before `main`. Spinning workers take the core another thread needs: the data
//! generator's in training, the other group of hands' in inference (docs/performance.md measures
//! both). So the binaries restart themselves once with the variable set, unless the caller chose
//! a policy; an empty value keeps libgomp's default.

use std::os::unix::process::CommandExt;

/// Restarts this process with `OMP_WAIT_POLICY=PASSIVE` (the same executable, arguments and
/// environment otherwise) unless the variable is set; returns only if it was set, or with the
/// error that kept the restart from happening.
pub fn restart_with_passive_openmp() -> std::io::Result<()> {
    if std::env::var_os("OMP_WAIT_POLICY").is_some() {
        return Ok(());
    }
    let mut args = std::env::args_os();
    let arg0 = args.next().unwrap_or_default();
    let exe = std::env::current_exe()?;
    Err(std::process::Command::new(exe)
        .arg0(arg0)
        .args(args)
        .env("OMP_WAIT_POLICY", "PASSIVE")
        .exec())
}
