//! Where the shipped models are found.

use std::path::{Path, PathBuf};

/// The file every model folder holds.
const MARKER: &str = "localization.json";

/// The shipped models: `$HAND_ORIENTATION_MODELS` if set, else the first folder found beside
/// the executable (see [`find_shipped_models`]), else `models` in the working directory (whose
/// absence the loader then reports). The ROS adapters also search the package path
/// ([`shipped_models_dir_with`]).
pub fn shipped_models_dir() -> PathBuf {
    shipped_models_dir_with(None)
}

/// [`shipped_models_dir`], also searching `package_path`, a search path of package folders (a
/// ROS package path, which the ROS adapters pass).
pub fn shipped_models_dir_with(package_path: Option<&std::ffi::OsStr>) -> PathBuf {
    match std::env::var_os("HAND_ORIENTATION_MODELS") {
        Some(dir) => dir.into(),
        None => find_shipped_models(std::env::current_exe().ok().as_deref(), package_path)
            .unwrap_or_else(|| PathBuf::from("models")),
    }
}

/// The first model folder among, in this order: `models/` or `share/hand_orientation/models/`
/// beside the executable or in a folder above it (a checkout's `target/release/`, an install
/// prefix's `bin/`); then, for the `hand_orientation` package on `package_path` (a search path
/// of package folders), its `models/` or the `models/` of the checkout it sits in
/// (`<checkout>/ros/hand_orientation`).
/// Never the folder the binary was built in: a moved or installed binary finds its own.
pub fn find_shipped_models(
    exe: Option<&Path>,
    package_path: Option<&std::ffi::OsStr>,
) -> Option<PathBuf> {
    let is_models = |dir: &Path| dir.join(MARKER).is_file();
    let beside_exe = exe
        .map(|e| e.canonicalize().unwrap_or_else(|_| e.to_path_buf()))
        .into_iter()
        .flat_map(|e| {
            e.ancestors()
                .skip(1)
                .flat_map(|d| [d.join("models"), d.join("share/hand_orientation/models")])
                .collect::<Vec<_>>()
        });
    let in_packages = package_path
        .into_iter()
        .flat_map(std::env::split_paths)
        .flat_map(|entry| {
            [entry.join("hand_orientation"), entry]
                .into_iter()
                .filter(|p| is_hand_orientation_package(p))
                .flat_map(|p| [p.join("models"), p.join("../../models")])
                .collect::<Vec<_>>()
        });
    beside_exe.chain(in_packages).find(|d| is_models(d))
}

/// Whether `dir` holds the `package.xml` of the `hand_orientation` package.
fn is_hand_orientation_package(dir: &Path) -> bool {
    crate::files::read_bounded(&dir.join("package.xml"), 1 << 20)
        .ok()
        .and_then(|b| String::from_utf8(b).ok())
        .is_some_and(|xml| xml.contains("<name>hand_orientation</name>"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn checkout() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("..")
            .canonicalize()
            .unwrap()
    }

    #[test]
    fn a_binary_in_a_checkouts_target_folder_finds_its_models() {
        let exe = checkout().join("target/release/hand_orientation_node");
        assert_eq!(
            find_shipped_models(Some(&exe), None),
            Some(checkout().join("models"))
        );
    }

    #[test]
    fn an_installed_binary_finds_the_models_of_its_prefix_and_nothing_else() {
        let prefix = std::env::temp_dir().join(format!("ho_prefix_{}", std::process::id()));
        let models = prefix.join("share/hand_orientation/models");
        std::fs::create_dir_all(&models).unwrap();
        std::fs::create_dir_all(prefix.join("bin")).unwrap();
        let exe = prefix.join("bin/hand_orientation_node");
        // no models yet: not the build checkout's
        assert_eq!(find_shipped_models(Some(&exe), None), None);
        std::fs::write(models.join(MARKER), "{}").unwrap();
        assert_eq!(
            find_shipped_models(Some(&exe), None),
            Some(
                prefix
                    .canonicalize()
                    .unwrap()
                    .join("share/hand_orientation/models")
            )
        );
        std::fs::remove_dir_all(&prefix).unwrap();
    }

    #[test]
    fn the_ros_package_path_finds_the_checkout_the_package_sits_in() {
        let elsewhere = std::env::temp_dir().join("bin/node");
        let path = std::env::join_paths(["/nonexistent".into(), checkout().join("ros")]).unwrap();
        let found = find_shipped_models(Some(&elsewhere), Some(&path)).unwrap();
        assert_eq!(found.canonicalize().unwrap(), checkout().join("models"));
        // a package path without the package finds nothing
        let other = std::env::join_paths([checkout().join("msg")]).unwrap();
        assert_eq!(find_shipped_models(Some(&elsewhere), Some(&other)), None);
    }
}
