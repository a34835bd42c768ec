//! The node's parameters: read with a default, and per camera (`~<ns>/<name>` over `~<name>`).

/// A parameter, or `default` when it is not set; a value of the wrong type is reported and
/// replaced by the default (for the binaries, after `rosrust::init`).
pub fn param<T: serde::de::DeserializeOwned>(name: &str, default: T) -> T {
    let Some(p) = rosrust::param(name) else {
        return default;
    };
    if !p.exists().unwrap_or(false) {
        return default;
    }
    match p.get::<T>() {
        Ok(v) => v,
        Err(e) => {
            rosrust::ros_warn!("parameter {name} has the wrong type ({e}); using the default");
            default
        }
    }
}

/// A `~swap_sides` that is not `true`, `false` or `auto` (the parameter's name).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0} must be true, false or auto")]
pub struct SwapSidesError(pub String);

/// `topic` under the namespace `ns` (`""`: `topic` itself).
pub fn join(ns: &str, topic: &str) -> String {
    if ns.is_empty() {
        topic.to_string()
    } else {
        format!("{}/{topic}", ns.trim_end_matches('/'))
    }
}

/// The private name `~<ns>/<topic>` (`""`: `~<topic>`).
pub fn private(ns: &str, topic: &str) -> String {
    if ns.is_empty() {
        format!("~{topic}")
    } else {
        format!("~{}/{topic}", ns.trim_matches('/'))
    }
}

/// `~swap_sides` of the camera in `ns`: `true` / `false`, or `"auto"` (`None`): the detector
/// decides.
pub fn swap_sides_param(ns: &str) -> Result<Option<bool>, SwapSidesError> {
    let read = |name: &str| -> Option<Result<Option<bool>, SwapSidesError>> {
        let p = rosrust::param(name)?;
        if !p.exists().unwrap_or(false) {
            return None;
        }
        if let Ok(b) = p.get::<bool>() {
            return Some(Ok(Some(b)));
        }
        Some(match p.get::<String>().as_deref() {
            Ok("auto") => Ok(None),
            Ok("true") => Ok(Some(true)),
            Ok("false") => Ok(Some(false)),
            _ => Err(SwapSidesError(name.to_string())),
        })
    };
    let own = (!ns.is_empty())
        .then(|| read(&private(ns, "swap_sides")))
        .flatten();
    own.or_else(|| read("~swap_sides"))
        .unwrap_or(Ok(Some(false)))
}

/// The setting `name` of the camera in namespace `ns`: `~<ns>/<name>` where set, else `~<name>`,
/// else `default` (a second camera may see another tracker, or the same tracker's frames through
/// its own extrinsics, and then needs a `frame_suffix` of its own).
pub fn camera_param<T: serde::de::DeserializeOwned>(ns: &str, name: &str, default: T) -> T {
    let shared = param(&format!("~{name}"), default);
    if ns.is_empty() {
        shared
    } else {
        param(&private(ns, name), shared)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cameras_names_sit_under_its_namespace() {
        assert_eq!(join("", "depth/image_raw"), "depth/image_raw");
        assert_eq!(join("cam_b/", "depth/image_raw"), "cam_b/depth/image_raw");
        assert_eq!(private("", "hands"), "~hands");
        assert_eq!(private("/cam_b/", "hands"), "~cam_b/hands");
    }
}
