//! Data compiled into the library, so a binary never looks for files at run time.

/// The WebXR generic left hand (skinned glTF binary), MIT © 2019 Amazon; see
/// `assets/PROVENANCE.md` for where it comes from and its checksum.
pub const HAND_MESH_GLB: &[u8] = include_bytes!("../assets/left.glb");

/// The glTF binary container's version, if `bytes` starts with a valid glTF header.
pub fn glb_version(bytes: &[u8]) -> Option<u32> {
    let header = bytes.get(..12)?;
    if &header[..4] != b"glTF" {
        return None;
    }
    let version = u32::from_le_bytes([header[4], header[5], header[6], header[7]]);
    let length = u32::from_le_bytes([header[8], header[9], header[10], header[11]]);
    (length as usize == bytes.len()).then_some(version)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vendored_hand_mesh_is_a_complete_gltf_2_binary() {
        assert_eq!(glb_version(HAND_MESH_GLB), Some(2));
        assert_eq!(
            glb_version(&HAND_MESH_GLB[..HAND_MESH_GLB.len() - 1]),
            None,
            "truncated"
        );
        assert_eq!(glb_version(b"not a mesh"), None);
    }
}
