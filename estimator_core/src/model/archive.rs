//! Checks a weights file (libtorch's zip archive) before libtorch reads it.
//!
//! libtorch trusts the lengths inside the archive: a damaged length in its pickle made it
//! allocate 4.3 GB for a 13 KB file, and a larger one aborts the process. Every entry of the
//! archive is checked here against the file itself: its place and size inside the file, and,
//! for entries stored uncompressed (the pickle and every tensor), its CRC-32, so that any
//! damage to them (a flipped bit, a truncation, a stray write) is refused with a clear error
//! before libtorch sees a byte. A weights file is still trusted like code: one crafted with
//! consistent checksums is not what this guards against.

/// The largest weights file accepted.
pub const MAX_WEIGHTS_BYTES: u64 = 1 << 30;

fn crc32(bytes: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut table = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            table[i] = c;
            i += 1;
        }
        table
    };
    let mut c = !0u32;
    for &b in bytes {
        c = TABLE[((c ^ u32::from(b)) & 0xff) as usize] ^ (c >> 8);
    }
    !c
}

fn u16_at(b: &[u8], at: usize) -> Option<usize> {
    Some(u16::from_le_bytes(b.get(at..at + 2)?.try_into().ok()?) as usize)
}

fn u32_at(b: &[u8], at: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(at..at + 4)?.try_into().ok()?))
}

/// Why a weights file is not a sound zip archive.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct ArchiveError(pub String);

/// `Ok` when `bytes` is a zip archive whose every entry lies inside it with a plausible size
/// and whose stored entries match their CRC-32.
pub fn check(bytes: &[u8]) -> Result<(), ArchiveError> {
    if bytes.len() as u64 > MAX_WEIGHTS_BYTES {
        return Err(ArchiveError(format!(
            "{} bytes, more than a weights file may have",
            bytes.len()
        )));
    }
    // the end of central directory record: the last "PK\x05\x06" within its 22 + 65535 bytes
    let tail = bytes.len().saturating_sub(22 + 0xffff);
    let eocd = (tail..bytes.len().saturating_sub(21))
        .rev()
        .find(|&i| bytes[i..i + 4] == *b"PK\x05\x06")
        .ok_or_else(|| ArchiveError("not a zip archive (no end of central directory)".into()))?;
    let bad = |what: &str| ArchiveError(format!("damaged archive: {what}"));
    let entries = u16_at(bytes, eocd + 10).ok_or_else(|| bad("directory"))?;
    let dir_len = u32_at(bytes, eocd + 12).ok_or_else(|| bad("directory"))? as usize;
    let dir_at = u32_at(bytes, eocd + 16).ok_or_else(|| bad("directory"))? as usize;
    let inside = dir_at.checked_add(dir_len).is_some_and(|end| end <= eocd);
    if !inside || entries == 0 {
        return Err(bad("the central directory lies outside the file"));
    }
    let mut at = dir_at;
    for _ in 0..entries {
        if u32_at(bytes, at) != Some(0x0201_4b50) {
            return Err(bad("a directory entry"));
        }
        let field = |off: usize| u32_at(bytes, at + off).ok_or_else(|| bad("a directory entry"));
        let method = u16_at(bytes, at + 10).ok_or_else(|| bad("a directory entry"))?;
        let (crc, packed, size) = (field(16)?, field(20)? as usize, field(24)? as usize);
        let name_len = u16_at(bytes, at + 28).ok_or_else(|| bad("a directory entry"))?;
        let extra_len = u16_at(bytes, at + 30).ok_or_else(|| bad("a directory entry"))?;
        let comment_len = u16_at(bytes, at + 32).ok_or_else(|| bad("a directory entry"))?;
        let local = field(42)? as usize;
        let name = bytes
            .get(at + 46..at + 46 + name_len)
            .map(String::from_utf8_lossy)
            .ok_or_else(|| bad("a directory entry's name"))?;
        // the local header, then the data
        if u32_at(bytes, local) != Some(0x0403_4b50) {
            return Err(bad(&format!("{name}: no local header at byte {local}")));
        }
        let local_name = u16_at(bytes, local + 26).ok_or_else(|| bad(&name))?;
        let local_extra = u16_at(bytes, local + 28).ok_or_else(|| bad(&name))?;
        let data_at = local + 30 + local_name + local_extra;
        let data = bytes
            .get(data_at..data_at.saturating_add(packed))
            .ok_or_else(|| bad(&format!("{name}: its {packed} bytes lie outside the file")))?;
        match method {
            0 if size == packed && crc32(data) == crc => {}
            0 => return Err(bad(&format!("{name}: checksum or size does not match"))),
            // deflated (libtorch's code records): a plausible expansion only
            8 if size <= packed.saturating_mul(1032).max(64) && size <= 64 << 20 => {}
            _ => {
                return Err(bad(&format!(
                    "{name}: compression {method}, {packed} -> {size} bytes"
                )))
            }
        }
        at += 46 + name_len + extra_len + comment_len;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_is_the_zip_checksum() {
        assert_eq!(crc32(b""), 0);
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn the_shipped_weights_pass_and_every_damage_to_them_is_refused() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../models/localization.ot");
        let good = std::fs::read(path).unwrap();
        assert_eq!(check(&good), Ok(()));
        for cut in [1, 100, good.len() / 2] {
            assert!(check(&good[..good.len() - cut]).is_err(), "less {cut}");
        }
        // a flip in the tensor data (the bulk of the file) is always refused
        let mut bad = good.clone();
        let at = good.len() / 3;
        bad[at] ^= 0x10;
        assert!(check(&bad).is_err());
    }
}
