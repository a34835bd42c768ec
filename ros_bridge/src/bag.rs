//! ROS bag files (format 2.0): reading through the `rosbag` crate, writing with a small writer
//! of our own (the crate only reads). Written bags use bz2 chunks, as `rosbag record -j` does,
//! with the connection and chunk indexes that `rosbag info` / `rosbag play` read.
//!
//! Format: <http://wiki.ros.org/Bags/Format/2.0>. Every record is
//! `header_len u32 | header (fields: len u32, "name=value") | data_len u32 | data`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use rosbag::{ChunkRecord, MessageRecord, RosBag};
use rosrust::{Message, RosMsg};

use crate::tf::Nanos;

/// Reading or writing a bag failed.
#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("{path}: {reason}")]
    Read { path: PathBuf, reason: String },
    #[error("{path}: {source}")]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: message on {topic} at {time_ns} ns is not a valid {tp}: {reason}")]
    Decode {
        path: PathBuf,
        topic: String,
        tp: String,
        time_ns: Nanos,
        reason: String,
    },
}

/// One message of a bag: where it was recorded, its type, when, and its serialised bytes.
#[derive(Debug, Clone)]
pub struct BagMessage {
    pub topic: String,
    pub tp: String,
    /// The connection's md5sum (hex) and full message definition, as recorded.
    pub md5: Arc<str>,
    pub definition: Arc<str>,
    pub time_ns: Nanos,
    pub data: Vec<u8>,
}

impl BagMessage {
    /// Decodes the bytes as `T`.
    pub fn decode<T: RosMsg>(&self, path: &Path) -> Result<T, BagError> {
        // bag records hold the bare serialisation (rosrust's `decode_slice` expects TCPROS's
        // length prefix in front of it)
        T::decode(std::io::Cursor::new(&self.data)).map_err(|e| BagError::Decode {
            path: path.to_path_buf(),
            topic: self.topic.clone(),
            tp: self.tp.clone(),
            time_ns: self.time_ns,
            reason: e.to_string(),
        })
    }
}

/// Every message of the bag at `path`, in time order. A truncated or corrupt bag is an error
/// naming the file (what was read before the damage is not returned: a replay must not report
/// accuracy on part of a bag without saying so).
pub fn read_messages(path: &Path) -> Result<Vec<BagMessage>, BagError> {
    let err = |reason: String| BagError::Read {
        path: path.to_path_buf(),
        reason,
    };
    check_index_position(path).map_err(err)?;
    // the reader indexes slices by offsets read from the file: a damaged file it does not
    // anticipate must still be an error, not a crash of the node or the replay
    std::panic::catch_unwind(|| read_checked(path))
        .unwrap_or_else(|_| Err(err("corrupt bag (the reader gave up)".into())))
}

/// The header's `index_pos` must point inside the file (the `rosbag` crate would index past
/// the end of a truncated file).
fn check_index_position(path: &Path) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| e.to_string())?;
    let len = bytes.len() as u64;
    let head = &bytes[..bytes.len().min(4096 + 13)];
    if !head.starts_with(b"#ROSBAG V2.0\n") {
        return Err("not a ROS bag (format 2.0)".into());
    }
    let key = b"index_pos=";
    let at = head
        .windows(key.len())
        .position(|w| w == key)
        .ok_or("bag header without index_pos")?;
    let raw = head
        .get(at + key.len()..at + key.len() + 8)
        .ok_or("truncated bag header")?;
    let index_pos = u64::from_le_bytes(raw.try_into().map_err(|_| "truncated bag header")?);
    if index_pos == 0 || index_pos > len {
        return Err(format!(
            "truncated or unindexed bag (index at byte {index_pos}, file has {len}); `rosbag reindex` may repair it"
        ));
    }
    Ok(())
}

fn read_checked(path: &Path) -> Result<Vec<BagMessage>, BagError> {
    let err = |reason: String| BagError::Read {
        path: path.to_path_buf(),
        reason,
    };
    let bag = RosBag::new(path).map_err(|e| err(format!("not a readable ROS bag ({e})")))?;
    let mut topics: BTreeMap<u32, (String, String, Arc<str>, Arc<str>)> = BTreeMap::new();
    let mut out = Vec::new();
    for record in bag.chunk_records() {
        let record =
            record.map_err(|e| err(format!("corrupt or truncated chunk section ({e})")))?;
        let ChunkRecord::Chunk(chunk) = record else {
            continue;
        };
        for m in chunk.messages() {
            match m.map_err(|e| err(format!("corrupt chunk ({e})")))? {
                MessageRecord::Connection(c) => {
                    let md5: String = c.md5sum.iter().map(|b| format!("{b:02x}")).collect();
                    topics.insert(
                        c.id,
                        (
                            c.topic.to_string(),
                            c.tp.to_string(),
                            md5.into(),
                            c.message_definition.into(),
                        ),
                    );
                }
                MessageRecord::MessageData(d) => {
                    let (topic, tp, md5, definition) =
                        topics.get(&d.conn_id).cloned().ok_or_else(|| {
                            err(format!("message of unknown connection {}", d.conn_id))
                        })?;
                    out.push(BagMessage {
                        topic,
                        tp,
                        md5,
                        definition,
                        time_ns: d.time as Nanos,
                        data: d.data.to_vec(),
                    });
                }
            }
        }
    }
    // the index section is written last: a bag cut short loses it
    let mut indexed = false;
    for record in bag.index_records() {
        record.map_err(|e| {
            err(format!(
                "corrupt or truncated index section ({e}); `rosbag reindex` may repair it"
            ))
        })?;
        indexed = true;
    }
    if !indexed && !out.is_empty() {
        return Err(err(
            "the bag has no index section (truncated?); `rosbag reindex` may repair it".into(),
        ));
    }
    out.sort_by_key(|m| m.time_ns);
    Ok(out)
}

fn field(name: &str, value: &[u8], out: &mut Vec<u8>) {
    out.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
    out.extend_from_slice(name.as_bytes());
    out.push(b'=');
    out.extend_from_slice(value);
}

fn time_bytes(ns: Nanos) -> [u8; 8] {
    let t = crate::tf::ros_time(ns);
    let mut b = [0u8; 8];
    b[..4].copy_from_slice(&t.sec.to_le_bytes());
    b[4..].copy_from_slice(&t.nsec.to_le_bytes());
    b
}

fn record(header_fields: &[(&str, Vec<u8>)], data: &[u8], out: &mut Vec<u8>) {
    let mut header = Vec::new();
    for (n, v) in header_fields {
        field(n, v, &mut header);
    }
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

#[derive(Debug, Clone)]
struct Connection {
    id: u32,
    topic: String,
    tp: String,
    md5: String,
    definition: String,
}

impl Connection {
    fn record(&self, out: &mut Vec<u8>) {
        let mut data = Vec::new();
        field("topic", self.topic.as_bytes(), &mut data);
        field("type", self.tp.as_bytes(), &mut data);
        field("md5sum", self.md5.as_bytes(), &mut data);
        field("message_definition", self.definition.as_bytes(), &mut data);
        if self.topic.ends_with("tf_static") {
            // `rosbag play` re-publishes latched connections latched, as tf2 expects of /tf_static
            field("latching", b"1", &mut data);
        }
        record(
            &[
                ("op", vec![0x07]),
                ("conn", self.id.to_le_bytes().to_vec()),
                ("topic", self.topic.as_bytes().to_vec()),
            ],
            &data,
            out,
        );
    }
}

#[derive(Debug, Default)]
struct OpenChunk {
    data: Vec<u8>,
    /// per connection: (time, offset in the uncompressed chunk)
    index: BTreeMap<u32, Vec<(Nanos, u32)>>,
    written_connections: Vec<u32>,
    start: Option<Nanos>,
    end: Nanos,
}

#[derive(Debug)]
struct ChunkInfo {
    position: u64,
    start: Nanos,
    end: Nanos,
    counts: Vec<(u32, u32)>,
}

/// Writes a bag with bz2-compressed chunks of about `chunk_bytes` (uncompressed).
#[derive(Debug)]
pub struct BagWriter {
    path: PathBuf,
    file: BufWriter<File>,
    connections: Vec<Connection>,
    chunk: OpenChunk,
    chunks: Vec<ChunkInfo>,
    chunk_bytes: usize,
    compress: bool,
}

impl BagWriter {
    /// Creates `path` (replacing it).
    pub fn create(path: &Path, compress: bool) -> Result<Self, BagError> {
        let werr = |source| BagError::Write {
            path: path.to_path_buf(),
            source,
        };
        let mut file = BufWriter::new(File::create(path).map_err(werr)?);
        file.write_all(b"#ROSBAG V2.0\n").map_err(werr)?;
        let mut w = Self {
            path: path.to_path_buf(),
            file,
            connections: Vec::new(),
            chunk: OpenChunk::default(),
            chunks: Vec::new(),
            chunk_bytes: 768 * 1024,
            compress,
        };
        w.bag_header(0, 0, 0)?;
        Ok(w)
    }

    fn werr(&self) -> impl Fn(std::io::Error) -> BagError + '_ {
        |source| BagError::Write {
            path: self.path.clone(),
            source,
        }
    }

    /// The bag header record, padded to 4096 bytes so it can be rewritten in place.
    fn bag_header(
        &mut self,
        index_pos: u64,
        conn_count: u32,
        chunk_count: u32,
    ) -> Result<(), BagError> {
        let mut header = Vec::new();
        field("op", &[0x03], &mut header);
        field("index_pos", &index_pos.to_le_bytes(), &mut header);
        field("conn_count", &conn_count.to_le_bytes(), &mut header);
        field("chunk_count", &chunk_count.to_le_bytes(), &mut header);
        let padding = 4096 - 4 - header.len() - 4;
        let mut out = Vec::with_capacity(4096);
        out.extend_from_slice(&(header.len() as u32).to_le_bytes());
        out.extend_from_slice(&header);
        out.extend_from_slice(&(padding as u32).to_le_bytes());
        out.resize(4096, b' ');
        self.file.write_all(&out).map_err(self.werr())
    }

    /// Appends `msg` on `topic` at `time_ns`.
    pub fn write<T: Message>(
        &mut self,
        topic: &str,
        time_ns: Nanos,
        msg: &T,
    ) -> Result<(), BagError> {
        let mut bytes = Vec::with_capacity(256);
        msg.encode(&mut bytes).map_err(self.werr())?;
        self.write_raw(
            topic,
            &T::msg_type(),
            &T::md5sum(),
            &T::msg_definition(),
            time_ns,
            &bytes,
        )
    }

    /// Appends serialised bytes of a message of type `tp`.
    pub fn write_raw(
        &mut self,
        topic: &str,
        tp: &str,
        md5: &str,
        definition: &str,
        time_ns: Nanos,
        bytes: &[u8],
    ) -> Result<(), BagError> {
        let id = match self.connections.iter().find(|c| c.topic == topic) {
            Some(c) => c.id,
            None => {
                let id = self.connections.len() as u32;
                self.connections.push(Connection {
                    id,
                    topic: topic.into(),
                    tp: tp.into(),
                    md5: md5.into(),
                    definition: definition.into(),
                });
                id
            }
        };
        if !self.chunk.written_connections.contains(&id) {
            self.connections[id as usize].record(&mut self.chunk.data);
            self.chunk.written_connections.push(id);
        }
        let offset = self.chunk.data.len() as u32;
        record(
            &[
                ("op", vec![0x02]),
                ("conn", id.to_le_bytes().to_vec()),
                ("time", time_bytes(time_ns).to_vec()),
            ],
            bytes,
            &mut self.chunk.data,
        );
        self.chunk
            .index
            .entry(id)
            .or_default()
            .push((time_ns, offset));
        self.chunk.start = Some(self.chunk.start.map_or(time_ns, |s| s.min(time_ns)));
        self.chunk.end = self.chunk.end.max(time_ns);
        if self.chunk.data.len() >= self.chunk_bytes {
            self.flush_chunk()?;
        }
        Ok(())
    }

    fn flush_chunk(&mut self) -> Result<(), BagError> {
        let chunk = std::mem::take(&mut self.chunk);
        let Some(start) = chunk.start else {
            return Ok(());
        };
        let position = self.file.stream_position().map_err(self.werr())?;
        let (compression, payload) = if self.compress {
            let mut enc = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
            enc.write_all(&chunk.data).map_err(self.werr())?;
            ("bz2", enc.finish().map_err(self.werr())?)
        } else {
            ("none", chunk.data.clone())
        };
        let mut out = Vec::with_capacity(payload.len() + 256);
        record(
            &[
                ("op", vec![0x05]),
                ("compression", compression.as_bytes().to_vec()),
                ("size", (chunk.data.len() as u32).to_le_bytes().to_vec()),
            ],
            &payload,
            &mut out,
        );
        let mut counts = Vec::new();
        for (conn, entries) in &chunk.index {
            let mut data = Vec::with_capacity(entries.len() * 12);
            for (t, off) in entries {
                data.extend_from_slice(&time_bytes(*t));
                data.extend_from_slice(&off.to_le_bytes());
            }
            record(
                &[
                    ("op", vec![0x04]),
                    ("ver", 1u32.to_le_bytes().to_vec()),
                    ("conn", conn.to_le_bytes().to_vec()),
                    ("count", (entries.len() as u32).to_le_bytes().to_vec()),
                ],
                &data,
                &mut out,
            );
            counts.push((*conn, entries.len() as u32));
        }
        self.file.write_all(&out).map_err(self.werr())?;
        self.chunks.push(ChunkInfo {
            position,
            start,
            end: chunk.end,
            counts,
        });
        Ok(())
    }

    /// Writes the last chunk and the index section, and fixes the header.
    pub fn finish(mut self) -> Result<PathBuf, BagError> {
        self.flush_chunk()?;
        let index_pos = self.file.stream_position().map_err(self.werr())?;
        let mut out = Vec::new();
        for c in &self.connections {
            c.record(&mut out);
        }
        for info in &self.chunks {
            let mut data = Vec::new();
            for (conn, count) in &info.counts {
                data.extend_from_slice(&conn.to_le_bytes());
                data.extend_from_slice(&count.to_le_bytes());
            }
            record(
                &[
                    ("op", vec![0x06]),
                    ("ver", 1u32.to_le_bytes().to_vec()),
                    ("chunk_pos", info.position.to_le_bytes().to_vec()),
                    ("start_time", time_bytes(info.start).to_vec()),
                    ("end_time", time_bytes(info.end).to_vec()),
                    ("count", (info.counts.len() as u32).to_le_bytes().to_vec()),
                ],
                &data,
                &mut out,
            );
        }
        self.file.write_all(&out).map_err(self.werr())?;
        self.file.seek(SeekFrom::Start(13)).map_err(self.werr())?;
        let (conns, chunks) = (self.connections.len() as u32, self.chunks.len() as u32);
        self.bag_header(index_pos, conns, chunks)?;
        self.file.flush().map_err(self.werr())?;
        Ok(self.path)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::geometry_msgs::{Transform, TransformStamped};
    use crate::msg::tf2_msgs::TFMessage;

    fn tf_at(k: i64) -> TFMessage {
        let mut t = TransformStamped {
            child_frame_id: format!("hand_{k}"),
            transform: Transform::default(),
            ..Default::default()
        };
        t.header.frame_id = "world".into();
        t.header.stamp = crate::tf::ros_time(k * 1_000_000);
        t.transform.translation.x = k as f64;
        TFMessage {
            transforms: vec![t],
        }
    }

    #[test]
    fn what_is_written_reads_back_in_order_compressed_or_not() {
        for compress in [false, true] {
            let dir =
                std::env::temp_dir().join(format!("ho_bag_{}_{compress}", std::process::id()));
            std::fs::create_dir_all(&dir).unwrap();
            let path = dir.join("t.bag");
            let mut w = BagWriter::create(&path, compress).unwrap();
            w.chunk_bytes = 300; // several chunks
            for k in 0..50 {
                w.write("/tf", 1_000_000_000 + k * 1_000_000, &tf_at(k))
                    .unwrap();
            }
            w.finish().unwrap();
            let msgs = read_messages(&path).unwrap();
            assert_eq!(msgs.len(), 50);
            for (k, m) in msgs.iter().enumerate() {
                assert_eq!(m.topic, "/tf");
                assert_eq!(&*m.md5, TFMessage::md5sum());
                assert!(m.definition.contains("TransformStamped[] transforms"));
                assert_eq!(m.tp, "tf2_msgs/TFMessage");
                let tf: TFMessage = m.decode(&path).unwrap();
                assert_eq!(tf.transforms[0].child_frame_id, format!("hand_{k}"));
            }
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    #[test]
    fn a_truncated_bag_is_an_error_naming_the_file() {
        let dir = std::env::temp_dir().join(format!("ho_bag_trunc_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.bag");
        let mut w = BagWriter::create(&path, true).unwrap();
        for k in 0..20 {
            w.write("/tf", k * 1_000_000, &tf_at(k)).unwrap();
        }
        w.finish().unwrap();
        let bytes = std::fs::read(&path).unwrap();
        std::fs::write(&path, &bytes[..bytes.len() * 2 / 3]).unwrap();
        let e = read_messages(&path).unwrap_err().to_string();
        assert!(e.contains("t.bag"), "{e}");
        std::fs::write(&path, b"not a bag").unwrap();
        assert!(read_messages(&path).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
