//! Checks a serialised ROS message against its type's definition before it is decoded.
//!
//! rosrust's decoders trust the lengths they read: an array's element count sizes its buffer
//! before a byte of the array is read, so four bytes saying 0xFFFFFFFF in front of a
//! `float64[]` ask for 34 GB and abort the process. [`check`] walks the bytes by the message
//! definition (the `.msg` text with its dependencies, as rosrust and bags carry it) and refuses
//! any count whose elements cannot fit in the bytes that are left, so that what the decoder
//! then allocates is bounded by the message's own size.

use std::collections::HashMap;

/// How a field is laid out on the wire.
#[derive(Debug, Clone, PartialEq)]
enum Kind {
    /// A fixed-size primitive of this many bytes.
    Primitive(usize),
    /// A `u32` length, then that many bytes.
    String,
    /// A nested message, by its full name.
    Message(String),
}

#[derive(Debug, Clone, PartialEq)]
enum Shape {
    One,
    /// `T[]`: a `u32` count, then the elements.
    Variable,
    /// `T[N]`.
    Fixed(usize),
}

#[derive(Debug, Clone, PartialEq)]
struct Field {
    kind: Kind,
    shape: Shape,
}

/// Nesting deeper than this is refused (no ROS message nests this deep; a definition that
/// includes itself would otherwise recurse without end).
const MAX_DEPTH: usize = 32;

fn primitive(name: &str) -> Option<usize> {
    Some(match name {
        "bool" | "int8" | "uint8" | "byte" | "char" => 1,
        "int16" | "uint16" => 2,
        "int32" | "uint32" | "float32" => 4,
        "int64" | "uint64" | "float64" | "time" | "duration" => 8,
        _ => return None,
    })
}

/// The message types of a full definition: the main type's fields first, then each
/// dependency after a line of `=` and `MSG: package/Type`.
fn parse(definition: &str, msg_type: &str) -> Result<HashMap<String, Vec<Field>>, String> {
    let mut types = HashMap::new();
    let mut name = msg_type.to_string();
    let mut fields = Vec::new();
    for raw in definition.lines() {
        let line = raw.split('#').next().unwrap_or_default().trim();
        if line.starts_with("===") {
            types.insert(std::mem::take(&mut name), std::mem::take(&mut fields));
            continue;
        }
        if let Some(t) = line.strip_prefix("MSG:") {
            name = t.trim().to_string();
            continue;
        }
        let mut words = line.split_whitespace();
        let (Some(tp), Some(field)) = (words.next(), words.next()) else {
            continue;
        };
        if line.contains('=') && !field.contains('[') {
            continue; // a constant
        }
        let (base, shape) = match tp.split_once('[') {
            None => (tp, Shape::One),
            Some((base, "]")) => (base, Shape::Variable),
            Some((base, n)) => {
                let n = n.trim_end_matches(']');
                let n = n
                    .parse()
                    .map_err(|_| format!("bad array size {n:?} in {name}"))?;
                (base, Shape::Fixed(n))
            }
        };
        let package = name.split('/').next().unwrap_or_default();
        let kind = match (primitive(base), base) {
            (Some(size), _) => Kind::Primitive(size),
            (None, "string") => Kind::String,
            (None, "Header") => Kind::Message("std_msgs/Header".into()),
            (None, t) if t.contains('/') => Kind::Message(t.into()),
            (None, t) => Kind::Message(format!("{package}/{t}")),
        };
        fields.push(Field { kind, shape });
    }
    types.insert(name, fields);
    Ok(types)
}

struct Walker<'a> {
    types: HashMap<String, Vec<Field>>,
    data: &'a [u8],
    pos: usize,
    min_sizes: HashMap<String, usize>,
}

impl Walker<'_> {
    fn left(&self) -> usize {
        self.data.len() - self.pos
    }

    fn skip(&mut self, n: usize, what: &str) -> Result<(), String> {
        if n > self.left() {
            return Err(format!(
                "{what}: {n} bytes at byte {} of a {}-byte message",
                self.pos,
                self.data.len()
            ));
        }
        self.pos += n;
        Ok(())
    }

    fn count(&mut self, what: &str) -> Result<usize, String> {
        let bytes = self
            .data
            .get(self.pos..self.pos + 4)
            .ok_or_else(|| format!("{what}: the message ends inside a length"))?;
        self.pos += 4;
        Ok(u32::from_le_bytes([bytes[0], bytes[1], bytes[2], bytes[3]]) as usize)
    }

    /// The fields of message type `t`, met at nesting `depth`.
    fn fields(&self, t: &str, depth: usize) -> Result<Vec<Field>, String> {
        if depth > MAX_DEPTH {
            return Err(format!("{t}: nested deeper than {MAX_DEPTH}"));
        }
        self.types
            .get(t)
            .cloned()
            .ok_or_else(|| format!("no definition of {t}"))
    }

    /// The fewest bytes a value of `kind` takes on the wire.
    fn min_size(&mut self, kind: &Kind, depth: usize) -> Result<usize, String> {
        Ok(match kind {
            Kind::Primitive(s) => *s,
            Kind::String => 4,
            Kind::Message(t) => {
                if let Some(s) = self.min_sizes.get(t) {
                    return Ok(*s);
                }
                let fields = self.fields(t, depth)?;
                let mut total = 0usize;
                for f in &fields {
                    total = total.saturating_add(match f.shape {
                        Shape::Variable => 4,
                        Shape::One => self.min_size(&f.kind, depth + 1)?,
                        Shape::Fixed(n) => n.saturating_mul(self.min_size(&f.kind, depth + 1)?),
                    });
                }
                self.min_sizes.insert(t.clone(), total);
                total
            }
        })
    }

    fn value(&mut self, kind: &Kind, depth: usize) -> Result<(), String> {
        match kind {
            Kind::Primitive(s) => self.skip(*s, "a value"),
            Kind::String => {
                let n = self.count("a string")?;
                self.skip(n, "a string")
            }
            Kind::Message(t) => {
                let fields = self.fields(t, depth)?;
                for f in &fields {
                    let n = match f.shape {
                        Shape::One => 1,
                        Shape::Fixed(n) => n,
                        Shape::Variable => self.count(t)?,
                    };
                    // elements that cannot fit are refused before any is walked (or allocated)
                    let each = self.min_size(&f.kind, depth + 1)?.max(1);
                    if n.saturating_mul(each) > self.left() {
                        return Err(format!(
                            "{t}: an array of {n} elements of at least {each} bytes, {} bytes left",
                            self.left()
                        ));
                    }
                    if let (Kind::Primitive(s), true) = (&f.kind, n > 1) {
                        self.skip(n * s, t)?;
                        continue;
                    }
                    for _ in 0..n {
                        self.value(&f.kind, depth + 1)?;
                    }
                }
                Ok(())
            }
        }
    }
}

/// Whether `data` is a well-formed serialisation of `msg_type` as `definition` (the full text,
/// with dependencies) describes it: every length and count fits in the bytes.
pub fn check(definition: &str, msg_type: &str, data: &[u8]) -> Result<(), String> {
    let types = parse(definition, msg_type)?;
    let mut walker = Walker {
        types,
        data,
        pos: 0,
        min_sizes: HashMap::new(),
    };
    walker.value(&Kind::Message(msg_type.to_string()), 0)
}

/// `bytes` (a bare serialisation) as a `T`, after [`check`].
pub fn decode_checked<T: rosrust::Message>(bytes: &[u8]) -> Result<T, String> {
    check(&T::msg_definition(), &T::msg_type(), bytes)?;
    T::decode(std::io::Cursor::new(bytes)).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::hand_orientation_msgs::{HandOrientation, HandOrientationArray};
    use crate::msg::sensor_msgs::{CameraInfo, Image};
    use rosrust::{Message, RosMsg};

    fn bytes<T: RosMsg>(m: &T) -> Vec<u8> {
        let mut v = Vec::new();
        m.encode(&mut v).unwrap();
        v
    }

    fn check_as<T: Message>(data: &[u8]) -> Result<(), String> {
        check(&T::msg_definition(), &T::msg_type(), data)
    }

    #[test]
    fn well_formed_messages_pass_and_their_truncations_do_not() {
        let info = CameraInfo {
            D: vec![0.1; 5],
            distortion_model: "plumb_bob".into(),
            ..Default::default()
        };
        let image = Image {
            encoding: "16UC1".into(),
            data: vec![7; 32],
            ..Default::default()
        };
        let hands = HandOrientationArray {
            hands: vec![
                HandOrientation {
                    joints: vec![Default::default(); 25],
                    joint_spread: vec![0.01; 25],
                    ..Default::default()
                };
                3
            ],
            ..Default::default()
        };
        for (name, data, ok) in [
            (
                "info",
                bytes(&info),
                check_as::<CameraInfo> as fn(&[u8]) -> _,
            ),
            ("image", bytes(&image), check_as::<Image>),
            ("hands", bytes(&hands), check_as::<HandOrientationArray>),
        ] {
            assert_eq!(ok(&data), Ok(()), "{name}");
            for cut in [1, 5, data.len() / 2] {
                assert!(ok(&data[..data.len() - cut]).is_err(), "{name} less {cut}");
            }
        }
    }

    #[test]
    fn counts_that_cannot_fit_are_refused_before_decoding() {
        // CameraInfo's D (float64[]) claiming 2^32 - 1 values: rosrust would ask for 34 GB
        let info = CameraInfo {
            D: vec![0.0; 5],
            ..Default::default()
        };
        let mut data = bytes(&info);
        // find the D count: the 4 bytes equal to 5 right after the distortion model string
        let at = data
            .windows(4)
            .position(|w| w == 5u32.to_le_bytes())
            .unwrap();
        data[at..at + 4].copy_from_slice(&u32::MAX.to_le_bytes());
        let e = check_as::<CameraInfo>(&data).unwrap_err();
        assert!(e.contains("4294967295 elements"), "{e}");
        // an array of messages claiming more elements than bytes
        let mut hands = bytes(&HandOrientationArray::default());
        let n = hands.len();
        hands[n - 12..n - 8].copy_from_slice(&1_000_000u32.to_le_bytes());
        assert!(check_as::<HandOrientationArray>(&hands).is_err());
    }
}
