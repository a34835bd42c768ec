//! Depth images from the fields of a `sensor_msgs/Image`: the encoding string, rows of `step`
//! bytes, either endianness; read in place where the layout is the host's.

use estimator_core::{DepthData, DepthImage, DepthView, Encoding};

/// What can be wrong with the depth of a `sensor_msgs/Image`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ImageError {
    #[error("unsupported depth encoding {0:?} (expected 16UC1 / mono16 in mm, or 32FC1 in m)")]
    UnknownEncoding(String),
    #[error("{encoding} image row step {step} bytes is shorter than {width} pixels × {bytes_per_pixel} bytes")]
    BadStep {
        encoding: &'static str,
        step: usize,
        width: u32,
        bytes_per_pixel: usize,
    },
    /// The pixels' count or the image's size.
    #[error(transparent)]
    Depth(#[from] estimator_core::Error),
}

impl ImageError {
    /// The problem's name, for grouping errors (logs are throttled per kind of problem).
    pub fn kind(&self) -> &'static str {
        match self {
            Self::UnknownEncoding(_) => "unknown_encoding",
            Self::BadStep { .. } => "bad_step",
            Self::Depth(e) => e.kind(),
        }
    }
}

type Result<T, E = ImageError> = std::result::Result<T, E>;

/// The encoding a `sensor_msgs/Image` names: `16UC1` (or `mono16`) millimetres, `32FC1` metres.
pub fn encoding(encoding: &str) -> Result<Encoding> {
    match encoding {
        "16UC1" | "mono16" => Ok(Encoding::Millimetres16),
        "32FC1" => Ok(Encoding::Metres32),
        other => Err(ImageError::UnknownEncoding(other.to_owned())),
    }
}

/// The `sensor_msgs/Image` encoding string of `encoding`.
pub fn encoding_name(encoding: Encoding) -> &'static str {
    match encoding {
        Encoding::Millimetres16 => "16UC1",
        Encoding::Metres32 => "32FC1",
    }
}

/// From the fields of a `sensor_msgs/Image`: rows of `step` bytes, little- or big-endian.
pub fn image_from_bytes(
    encoding: &str,
    width: u32,
    height: u32,
    step: usize,
    is_bigendian: bool,
    bytes: &[u8],
) -> Result<DepthImage> {
    let encoding = self::encoding(encoding)?;
    if width == 0 || height == 0 {
        return Err(estimator_core::Error::ZeroSize { width, height }.into());
    }
    let bpp = encoding.bytes_per_pixel();
    let row_bytes = width as usize * bpp;
    if step < row_bytes {
        return Err(ImageError::BadStep {
            encoding: encoding_name(encoding),
            step,
            width,
            bytes_per_pixel: bpp,
        });
    }
    let needed = step * (height as usize - 1) + row_bytes;
    if bytes.len() < needed || bytes.len() > step * height as usize {
        return Err(estimator_core::Error::WrongLength {
            width,
            height,
            expected: step * height as usize / bpp,
            actual: bytes.len() / bpp,
        }
        .into());
    }
    let rows = (0..height as usize).map(|r| &bytes[r * step..r * step + row_bytes]);
    let data = match encoding {
        Encoding::Millimetres16 => DepthData::Millimetres(
            rows.flat_map(|row| row.chunks_exact(2))
                .map(|b| {
                    let b = [b[0], b[1]];
                    if is_bigendian {
                        u16::from_be_bytes(b)
                    } else {
                        u16::from_le_bytes(b)
                    }
                })
                .collect(),
        ),
        Encoding::Metres32 => DepthData::Metres(
            rows.flat_map(|row| row.chunks_exact(4))
                .map(|b| {
                    let b = [b[0], b[1], b[2], b[3]];
                    if is_bigendian {
                        f32::from_be_bytes(b)
                    } else {
                        f32::from_le_bytes(b)
                    }
                })
                .collect(),
        ),
    };
    Ok(DepthImage::new(width, height, data)?)
}

/// A depth image read from ROS bytes: borrowed where their layout is the host's (little-endian
/// pixels, rows without padding, aligned buffer — what depth drivers send), so a 640×480 frame
/// is not copied; an owned conversion otherwise.
#[derive(Debug, Clone)]
pub enum RosDepth<'a> {
    Borrowed(DepthView<'a>),
    Owned(DepthImage),
}

impl<'a> RosDepth<'a> {
    /// Like [`image_from_bytes`], with the same checks and errors.
    pub fn from_bytes(
        encoding: &str,
        width: u32,
        height: u32,
        step: usize,
        is_bigendian: bool,
        bytes: &'a [u8],
    ) -> Result<Self> {
        let enc = self::encoding(encoding)?;
        let row_bytes = width as usize * enc.bytes_per_pixel();
        let plain = cfg!(target_endian = "little")
            && !is_bigendian
            && step == row_bytes
            && bytes.len() == row_bytes * height as usize;
        if plain && width > 0 && height > 0 {
            let view = match enc {
                Encoding::Millimetres16 => bytemuck::try_cast_slice(bytes)
                    .ok()
                    .map(|p| DepthView::millimetres(width, height, p)),
                Encoding::Metres32 => bytemuck::try_cast_slice(bytes)
                    .ok()
                    .map(|p| DepthView::metres(width, height, p)),
            };
            if let Some(view) = view {
                return Ok(Self::Borrowed(view.map_err(ImageError::Depth)?));
            }
        }
        image_from_bytes(encoding, width, height, step, is_bigendian, bytes).map(Self::Owned)
    }

    pub fn view(&self) -> DepthView<'_> {
        match self {
            Self::Borrowed(v) => *v,
            Self::Owned(image) => image.view(),
        }
    }

    /// Whether the pixels are read in place.
    pub fn is_borrowed(&self) -> bool {
        matches!(self, Self::Borrowed(_))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unknown_encodings_are_errors() {
        for name in ["rgb8", "16SC1", "32FC3", ""] {
            assert_eq!(
                encoding(name).unwrap_err(),
                ImageError::UnknownEncoding(name.into())
            );
        }
        let err = image_from_bytes("bgr8", 1, 1, 3, false, &[0, 0, 0]).unwrap_err();
        assert!(err.to_string().contains("bgr8"), "{err}");
    }

    #[test]
    fn ros_bytes_respect_step_and_endianness() {
        // 2×2 16UC1 with 2 bytes of row padding, big-endian.
        let bytes = [
            0x03, 0xE8, 0x00, 0x00, 0xAA, 0xAA, 0x07, 0xD0, 0x0B, 0xB8, 0xAA, 0xAA,
        ];
        let img = image_from_bytes("16UC1", 2, 2, 6, true, &bytes).unwrap();
        assert_eq!(
            img.data(),
            &DepthData::Millimetres(vec![1000, 0, 2000, 3000])
        );
        // 32FC1 little-endian, no padding.
        let bytes: Vec<u8> = [1.5f32, f32::NAN]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let img = image_from_bytes("32FC1", 2, 1, 8, false, &bytes).unwrap();
        assert_eq!(img.view().depth_m(0, 0), Some(1.5));
        assert_eq!(img.view().depth_m(1, 0), None);
    }

    #[test]
    fn plain_little_endian_bytes_are_read_in_place_and_the_rest_converted() {
        let mm: Vec<u16> = vec![1000, 0, 2000, 3000, 4000, 5];
        let bytes: Vec<u8> = mm.iter().flat_map(|v| v.to_le_bytes()).collect();
        let depth = RosDepth::from_bytes("16UC1", 3, 2, 6, false, &bytes).unwrap();
        assert!(depth.is_borrowed());
        let owned = image_from_bytes("16UC1", 3, 2, 6, false, &bytes).unwrap();
        for (x, y) in [(0, 0), (1, 0), (2, 1), (0, 1)] {
            assert_eq!(depth.view().depth_m(x, y), owned.view().depth_m(x, y));
        }
        // a misaligned buffer, padded rows or big-endian pixels: converted, same values
        let shifted = [&[0u8][..], &bytes].concat();
        let misaligned = RosDepth::from_bytes("16UC1", 3, 2, 6, false, &shifted[1..]).unwrap();
        assert!(!misaligned.is_borrowed());
        assert_eq!(misaligned.view().depth_m(2, 1), Some(0.005));
        let be: Vec<u8> = mm.iter().flat_map(|v| v.to_be_bytes()).collect();
        let big = RosDepth::from_bytes("16UC1", 3, 2, 6, true, &be).unwrap();
        assert!(!big.is_borrowed());
        assert_eq!(big.view().depth_m(0, 1), Some(3.0));
        // the same errors as the owned path
        assert!(matches!(
            RosDepth::from_bytes("16UC1", 3, 2, 6, false, &bytes[..10]),
            Err(ImageError::Depth(estimator_core::Error::WrongLength { .. }))
        ));
        assert!(matches!(
            RosDepth::from_bytes("rgb8", 3, 2, 9, false, &bytes),
            Err(ImageError::UnknownEncoding(_))
        ));
        let f: Vec<u8> = [1.5f32, f32::NAN]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let metres = RosDepth::from_bytes("32FC1", 2, 1, 8, false, &f).unwrap();
        assert_eq!(
            (metres.view().depth_m(0, 0), metres.view().depth_m(1, 0)),
            (Some(1.5), None)
        );
        assert!(
            !RosDepth::from_bytes("16UC1", 2, 1, 4, false, &[0, 0, 0, 0])
                .unwrap()
                .view()
                .any_valid()
        );
    }

    #[test]
    fn ros_bytes_of_the_wrong_size_are_errors() {
        let short = [0u8; 7];
        assert!(matches!(
            image_from_bytes("16UC1", 2, 2, 4, false, &short),
            Err(ImageError::Depth(estimator_core::Error::WrongLength { .. }))
        ));
        assert!(matches!(
            image_from_bytes("16UC1", 2, 2, 3, false, &[0u8; 8]),
            Err(ImageError::BadStep { .. })
        ));
        assert!(matches!(
            image_from_bytes("32FC1", 0, 2, 0, false, &[]),
            Err(ImageError::Depth(estimator_core::Error::ZeroSize { .. }))
        ));
    }
}
