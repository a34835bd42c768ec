//! Depth images in the two forms depth cameras give them: unsigned 16-bit millimetres with 0
//! invalid, or 32-bit float metres with non-finite values invalid.
//!
//! [`DepthView`] borrows the pixels (a ROS message buffer, a numpy array) without copying;
//! [`DepthImage`] owns them. Both read as metres with `None` for invalid pixels.

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// A depth image encoding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Encoding {
    /// Unsigned 16-bit millimetres, 0 = no measurement.
    Millimetres16,
    /// 32-bit float metres, NaN / ±inf = no measurement.
    Metres32,
}

impl Encoding {
    /// What the pixels are, in words.
    pub fn name(self) -> &'static str {
        match self {
            Self::Millimetres16 => "u16 millimetres",
            Self::Metres32 => "f32 metres",
        }
    }

    pub fn bytes_per_pixel(self) -> usize {
        match self {
            Self::Millimetres16 => 2,
            Self::Metres32 => 4,
        }
    }
}

impl std::fmt::Display for Encoding {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Borrowed pixels, row-major, no padding.
#[derive(Debug, Clone, Copy)]
pub enum DepthPixels<'a> {
    Millimetres(&'a [u16]),
    Metres(&'a [f32]),
}

/// A borrowed depth image.
#[derive(Debug, Clone, Copy)]
pub struct DepthView<'a> {
    width: u32,
    height: u32,
    pixels: DepthPixels<'a>,
}

fn check_size(width: u32, height: u32, actual: usize) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(Error::ZeroSize { width, height });
    }
    let expected = width as usize * height as usize;
    if actual != expected {
        return Err(Error::WrongLength {
            width,
            height,
            expected,
            actual,
        });
    }
    Ok(())
}

/// Metres of a millimetre pixel, `None` for 0.
#[inline]
pub(crate) fn mm_to_m(mm: u16) -> Option<f32> {
    (mm != 0).then(|| f32::from(mm) / 1000.0)
}

/// The farthest depth taken as a measurement (m): no depth camera reaches it, so a value beyond
/// is a fault, not data.
pub const MAX_DEPTH_M: f32 = 100.0;

/// Metres of a 32FC1 pixel, `None` for non-finite, non-positive values and values beyond
/// [`MAX_DEPTH_M`].
#[inline]
pub(crate) fn valid_m(m: f32) -> Option<f32> {
    (m.is_finite() && m > 0.0 && m <= MAX_DEPTH_M).then_some(m)
}

impl<'a> DepthView<'a> {
    pub fn new(width: u32, height: u32, pixels: DepthPixels<'a>) -> Result<Self> {
        let len = match pixels {
            DepthPixels::Millimetres(p) => p.len(),
            DepthPixels::Metres(p) => p.len(),
        };
        check_size(width, height, len)?;
        Ok(Self {
            width,
            height,
            pixels,
        })
    }

    pub fn millimetres(width: u32, height: u32, pixels: &'a [u16]) -> Result<Self> {
        Self::new(width, height, DepthPixels::Millimetres(pixels))
    }

    pub fn metres(width: u32, height: u32, pixels: &'a [f32]) -> Result<Self> {
        Self::new(width, height, DepthPixels::Metres(pixels))
    }

    pub fn width(&self) -> u32 {
        self.width
    }

    pub fn height(&self) -> u32 {
        self.height
    }

    pub fn encoding(&self) -> Encoding {
        match self.pixels {
            DepthPixels::Millimetres(_) => Encoding::Millimetres16,
            DepthPixels::Metres(_) => Encoding::Metres32,
        }
    }

    pub fn pixels(&self) -> DepthPixels<'a> {
        self.pixels
    }

    /// Depth in metres at integer pixel `(x, y)`; `None` outside the image or where invalid.
    #[inline]
    pub fn depth_m(&self, x: i64, y: i64) -> Option<f32> {
        if x < 0 || y < 0 || x >= i64::from(self.width) || y >= i64::from(self.height) {
            return None;
        }
        let index = y as usize * self.width as usize + x as usize;
        match self.pixels {
            DepthPixels::Millimetres(p) => mm_to_m(p[index]),
            DepthPixels::Metres(p) => valid_m(p[index]),
        }
    }

    /// Whether any pixel is valid (stops at the first).
    pub fn any_valid(&self) -> bool {
        match self.pixels {
            DepthPixels::Millimetres(p) => p.iter().any(|&mm| mm != 0),
            DepthPixels::Metres(p) => p.iter().any(|&m| valid_m(m).is_some()),
        }
    }

    /// Number of valid pixels.
    pub fn valid_count(&self) -> usize {
        match self.pixels {
            DepthPixels::Millimetres(p) => p.iter().filter(|&&mm| mm != 0).count(),
            DepthPixels::Metres(p) => p.iter().filter(|&&m| valid_m(m).is_some()).count(),
        }
    }

    /// The `q`-quantile (0 = nearest, 0.5 = median) of the valid depths in the `(2r+1)²`
    /// window around pixel `(x, y)`, if at least `min_valid` of them are valid. Robust to the
    /// holes and flying pixels at hand edges; a low quantile prefers the foreground.
    pub fn quantile_depth_m(
        &self,
        x: i64,
        y: i64,
        radius_px: i64,
        min_valid: usize,
        q: f64,
    ) -> Option<f32> {
        self.quantile_depth_within_m(
            x,
            y,
            radius_px,
            min_valid,
            q,
            f32::NEG_INFINITY..=f32::INFINITY,
        )
    }

    /// Like [`Self::quantile_depth_m`], of the valid depths within `band` only.
    pub fn quantile_depth_within_m(
        &self,
        x: i64,
        y: i64,
        radius_px: i64,
        min_valid: usize,
        q: f64,
        band: std::ops::RangeInclusive<f32>,
    ) -> Option<f32> {
        // the window clipped to the image: its size, and so the work and the allocation, are
        // bounded by the image's whatever the radius (a huge focal length asks for a huge one)
        let r = radius_px.max(0);
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        let (x0, x1) = (x.saturating_sub(r).max(0), x.saturating_add(r).min(w - 1));
        let (y0, y1) = (y.saturating_sub(r).max(0), y.saturating_add(r).min(h - 1));
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let mut values = Vec::with_capacity(((x1 - x0 + 1) * (y1 - y0 + 1)) as usize);
        for yy in y0..=y1 {
            for xx in x0..=x1 {
                values.extend(self.depth_m(xx, yy).filter(|d| band.contains(d)));
            }
        }
        if values.len() < min_valid.max(1) {
            return None;
        }
        let k = ((values.len() - 1) as f64 * q.clamp(0.0, 1.0)).round() as usize;
        let (_, value, _) = values.select_nth_unstable_by(k, f32::total_cmp);
        Some(*value)
    }
}

/// Owned pixels.
#[derive(Debug, Clone, PartialEq)]
pub enum DepthData {
    Millimetres(Vec<u16>),
    Metres(Vec<f32>),
}

/// An owned depth image.
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    width: u32,
    height: u32,
    data: DepthData,
}

impl DepthImage {
    pub fn new(width: u32, height: u32, data: DepthData) -> Result<Self> {
        let len = match &data {
            DepthData::Millimetres(p) => p.len(),
            DepthData::Metres(p) => p.len(),
        };
        check_size(width, height, len)?;
        Ok(Self {
            width,
            height,
            data,
        })
    }

    pub fn view(&self) -> DepthView<'_> {
        let pixels = match &self.data {
            DepthData::Millimetres(p) => DepthPixels::Millimetres(p),
            DepthData::Metres(p) => DepthPixels::Metres(p),
        };
        DepthView {
            width: self.width,
            height: self.height,
            pixels,
        }
    }

    pub fn data(&self) -> &DepthData {
        &self.data
    }

    pub fn into_data(self) -> DepthData {
        self.data
    }

    /// As u16 millimetres (rounded; invalid and out-of-range → 0), as a Kinect driver sends.
    pub fn to_millimetres(&self) -> Vec<u16> {
        match &self.data {
            DepthData::Millimetres(p) => p.clone(),
            DepthData::Metres(p) => p
                .iter()
                .map(|&m| match valid_m(m) {
                    Some(m) if m * 1000.0 < 65535.5 => (m * 1000.0).round() as u16,
                    _ => 0,
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sixteen_bit_is_millimetres_with_zero_invalid() {
        let px = [0u16, 1000, 3500, 65535];
        let view = DepthView::millimetres(2, 2, &px).unwrap();
        assert_eq!(view.depth_m(0, 0), None);
        assert_eq!(view.depth_m(1, 0), Some(1.0));
        assert_eq!(view.depth_m(0, 1), Some(3.5));
        assert_eq!(view.valid_count(), 3);
        assert_eq!(view.encoding(), Encoding::Millimetres16);
    }

    #[test]
    fn float_is_metres_with_non_finite_invalid() {
        let px = [f32::NAN, 1.25, f32::INFINITY, f32::NEG_INFINITY, 0.0, 2.0];
        let view = DepthView::metres(3, 2, &px).unwrap();
        assert_eq!(view.depth_m(0, 0), None);
        assert_eq!(view.depth_m(1, 0), Some(1.25));
        assert_eq!(view.depth_m(2, 0), None);
        assert_eq!(view.depth_m(0, 1), None);
        assert_eq!(view.depth_m(1, 1), None, "zero depth is no measurement");
        assert_eq!(view.valid_count(), 2);
    }

    #[test]
    fn outside_the_image_is_invalid() {
        let px = [1000u16; 4];
        let view = DepthView::millimetres(2, 2, &px).unwrap();
        for (x, y) in [(-1, 0), (0, -1), (2, 0), (0, 2)] {
            assert_eq!(view.depth_m(x, y), None);
        }
    }

    #[test]
    fn wrong_length_and_zero_size_are_errors() {
        let px = [0u16; 5];
        assert_eq!(
            DepthView::millimetres(2, 2, &px).unwrap_err(),
            Error::WrongLength {
                width: 2,
                height: 2,
                expected: 4,
                actual: 5
            }
        );
        assert_eq!(
            DepthView::metres(0, 2, &[]).unwrap_err(),
            Error::ZeroSize {
                width: 0,
                height: 2
            }
        );
        assert!(DepthImage::new(3, 3, DepthData::Metres(vec![0.0; 8])).is_err());
    }

    #[test]
    fn metres_convert_to_millimetres_with_invalid_as_zero() {
        let img =
            DepthImage::new(4, 1, DepthData::Metres(vec![1.2344, f32::NAN, 70.0, 0.8])).unwrap();
        assert_eq!(img.to_millimetres(), vec![1234, 0, 0, 800]);
    }

    #[test]
    fn median_depth_ignores_holes_and_outliers() {
        #[rustfmt::skip]
        let px = [
            0,    1000, 1002,
            998,  5000, 1001,
            0,    999,  0,
        ];
        let view = DepthView::millimetres(3, 3, &px).unwrap();
        let m = view.quantile_depth_m(1, 1, 1, 3, 0.5).unwrap();
        assert!((m - 1.001).abs() < 1e-6, "{m}");
        assert_eq!(
            view.quantile_depth_m(1, 1, 1, 7, 0.5),
            None,
            "too few valid pixels"
        );
        assert_eq!(
            view.quantile_depth_m(1, 1, 1, 1, 0.0),
            Some(0.998),
            "nearest"
        );
        // a window far larger than the image is clipped to it (no allocation or loop beyond the
        // image), and one wholly outside it has no depth
        let started = std::time::Instant::now();
        assert_eq!(
            view.quantile_depth_m(1, 1, i64::MAX / 2, 1, 0.0),
            view.quantile_depth_m(1, 1, 100, 1, 0.0)
        );
        assert_eq!(view.quantile_depth_m(i64::MIN / 2, 0, 3, 1, 0.0), None);
        assert_eq!(
            view.quantile_depth_m(0, i64::MAX, i64::MAX, 1, 0.0)
                .is_some(),
            view.any_valid()
        );
        assert!(started.elapsed().as_secs_f64() < 1.0);
    }
}
