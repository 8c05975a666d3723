//! [`BagWriter`]: writes a ROS1 bag (format 2.0) as `rosbag record` does, streaming.
//!
//! Layout: the `#ROSBAG V2.0` line; the bag header record padded to 4096 bytes (index position,
//! connection and chunk counts, rewritten at the end); chunk records (uncompressed, closed past
//! 768 KiB of messages, `rosbag record`'s default), each holding the connection record of every
//! connection first seen in it and then message data records, and each followed by one index
//! data record per connection in it (record time and offset of each message); then, at the
//! index position, every connection record and one chunk info record per chunk. Connection
//! records carry the type, the ROS MD5 sum computed from the definition
//! ([`crate::definitions::ros1_md5`]) and the definition, so any ROS1 tool can decode the bag
//! without the message packages.

use crate::definitions::{ros1_definition, ros1_md5};
use crate::error::IoError;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
/// The bag header record's size with its padding, as rosbag writes it.
const HEADER_RECORD_LEN: usize = 4096;
/// Uncompressed bytes after which a chunk is closed.
const CHUNK_BYTES: usize = 768 << 10;

const OP_MSG_DATA: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX_DATA: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// A ROS `time`: seconds, nanoseconds.
type RosTime = (u32, u32);

/// A ROS `time` as a bag stores it: `sec`, then `nsec`.
fn time_bytes((sec, nsec): (u32, u32)) -> [u8; 8] {
    let mut t = [0u8; 8];
    t[..4].copy_from_slice(&sec.to_le_bytes());
    t[4..].copy_from_slice(&nsec.to_le_bytes());
    t
}

/// Appends a record: `header_len`, the `name=value` fields, `data_len`, the data.
fn record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let header_len: usize = fields.iter().map(|(k, v)| 4 + k.len() + 1 + v.len()).sum();
    out.extend_from_slice(&(header_len as u32).to_le_bytes());
    fields_into(out, fields);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

fn fields_into(out: &mut Vec<u8>, fields: &[(&str, &[u8])]) {
    for (k, v) in fields {
        out.extend_from_slice(&((k.len() + 1 + v.len()) as u32).to_le_bytes());
        out.extend_from_slice(k.as_bytes());
        out.push(b'=');
        out.extend_from_slice(v);
    }
}

struct Connection {
    topic: String,
    msg_type: String,
    md5sum: String,
    definition: String,
    latching: bool,
    /// Whether its record has been written into a chunk.
    in_chunk: bool,
}

impl Connection {
    fn record(&self, id: u32, out: &mut Vec<u8>) {
        let mut data = Vec::new();
        let mut fields: Vec<(&str, &[u8])> = vec![
            ("topic", self.topic.as_bytes()),
            ("type", self.msg_type.as_bytes()),
            ("md5sum", self.md5sum.as_bytes()),
            ("message_definition", self.definition.as_bytes()),
            ("callerid", b"/idtrack_export"),
        ];
        if self.latching {
            fields.push(("latching", b"1"));
        }
        fields_into(&mut data, &fields);
        let id = id.to_le_bytes();
        record(
            out,
            &[
                ("op", &[OP_CONNECTION]),
                ("conn", &id),
                ("topic", self.topic.as_bytes()),
            ],
            &data,
        );
    }
}

/// A chunk already written, for its chunk info record.
struct ChunkInfo {
    pos: u64,
    start: (u32, u32),
    end: (u32, u32),
    counts: BTreeMap<u32, u32>,
}

/// Writes a ROS1 bag; see the module docs. Messages are given in record-time order (each
/// connection's index lists them as given). Call [`BagWriter::finish`]: only then is the bag
/// renamed onto its path (until then it is a hidden `.<name>.*.partial` file beside it, removed
/// if the writer is dropped).
pub struct BagWriter {
    path: PathBuf,
    partial: Option<tempfile::TempPath>,
    file: BufWriter<File>,
    /// Bytes written to `file`.
    pos: u64,
    connections: Vec<Connection>,
    chunk: Vec<u8>,
    /// Of the open chunk: (time, offset) of each message, by connection.
    chunk_index: BTreeMap<u32, Vec<(RosTime, u32)>>,
    chunk_times: Option<(RosTime, RosTime)>,
    chunks: Vec<ChunkInfo>,
    messages: u64,
}

impl BagWriter {
    pub fn create(path: impl AsRef<Path>) -> Result<BagWriter, IoError> {
        let path = path.as_ref().to_path_buf();
        let (file, partial) = crate::partial::create(&path)?;
        let mut w = BagWriter {
            path,
            partial: Some(partial),
            file: BufWriter::with_capacity(1 << 20, file),
            pos: 0,
            connections: Vec::new(),
            chunk: Vec::with_capacity(CHUNK_BYTES + (1 << 16)),
            chunk_index: BTreeMap::new(),
            chunk_times: None,
            chunks: Vec::new(),
            messages: 0,
        };
        let header = w.header_record(0);
        w.put(MAGIC)?;
        w.put(&header)?;
        Ok(w)
    }

    fn os(&self, e: std::io::Error) -> IoError {
        IoError::os(&self.path, e)
    }

    fn put(&mut self, b: &[u8]) -> Result<(), IoError> {
        self.file
            .write_all(b)
            .map_err(|e| IoError::os(&self.path, e))?;
        self.pos += b.len() as u64;
        Ok(())
    }

    /// The bag header record, padded to [`HEADER_RECORD_LEN`].
    fn header_record(&self, index_pos: u64) -> Vec<u8> {
        let index_pos = index_pos.to_le_bytes();
        let conns = (self.connections.len() as u32).to_le_bytes();
        let chunks = (self.chunks.len() as u32).to_le_bytes();
        let fields: [(&str, &[u8]); 4] = [
            ("op", &[OP_BAG_HEADER]),
            ("index_pos", &index_pos),
            ("conn_count", &conns),
            ("chunk_count", &chunks),
        ];
        let header_len: usize = fields.iter().map(|(k, v)| 4 + k.len() + 1 + v.len()).sum();
        let mut out = Vec::with_capacity(HEADER_RECORD_LEN);
        record(
            &mut out,
            &fields,
            &vec![b' '; HEADER_RECORD_LEN - 8 - header_len],
        );
        out
    }

    /// Adds a connection (a topic of type `msg_type`, one of the types idtrack writes, e.g.
    /// `sensor_msgs/LaserScan`) and returns its id. `latching` marks a latched topic
    /// (`/tf_static`).
    pub fn add_connection(
        &mut self,
        topic: &str,
        msg_type: &str,
        latching: bool,
    ) -> Result<u32, IoError> {
        let definition = ros1_definition(msg_type).ok_or_else(|| {
            IoError::container(&self.path, format!("no ROS1 definition of `{msg_type}`"))
        })?;
        let md5sum = ros1_md5(msg_type, &definition)
            .ok_or_else(|| IoError::container(&self.path, format!("no MD5 sum of `{msg_type}`")))?;
        self.connections.push(Connection {
            topic: topic.to_string(),
            msg_type: msg_type.to_string(),
            md5sum,
            definition,
            latching,
            in_chunk: false,
        });
        Ok(self.connections.len() as u32 - 1)
    }

    /// Appends one serialised message of connection `conn` with record time `time`.
    pub fn write(&mut self, conn: u32, time: (u32, u32), data: &[u8]) -> Result<(), IoError> {
        let Some(c) = self.connections.get_mut(conn as usize) else {
            return Err(IoError::container(
                &self.path,
                format!("no connection {conn}"),
            ));
        };
        if data.len() > u32::MAX as usize - 1024 {
            return Err(IoError::container(
                &self.path,
                format!(
                    "a message of {} bytes on {} is too big for a bag",
                    data.len(),
                    c.topic
                ),
            ));
        }
        if !c.in_chunk {
            c.in_chunk = true;
            let c = &self.connections[conn as usize];
            c.record(conn, &mut self.chunk);
        }
        let offset = self.chunk.len() as u32;
        let conn_b = conn.to_le_bytes();
        let t = time_bytes(time);
        record(
            &mut self.chunk,
            &[("op", &[OP_MSG_DATA]), ("conn", &conn_b), ("time", &t)],
            data,
        );
        self.chunk_index
            .entry(conn)
            .or_default()
            .push((time, offset));
        self.chunk_times = Some(match self.chunk_times {
            None => (time, time),
            Some((a, b)) => (a.min(time), b.max(time)),
        });
        self.messages += 1;
        if self.chunk.len() >= CHUNK_BYTES {
            self.close_chunk()?;
        }
        Ok(())
    }

    /// Writes the open chunk and its index data records.
    fn close_chunk(&mut self) -> Result<(), IoError> {
        let Some((start, end)) = self.chunk_times.take() else {
            return Ok(());
        };
        let pos = self.pos;
        let mut out = Vec::with_capacity(self.chunk.len() + 4096);
        let size = (self.chunk.len() as u32).to_le_bytes();
        record(
            &mut out,
            &[
                ("op", &[OP_CHUNK]),
                ("compression", b"none"),
                ("size", &size),
            ],
            &self.chunk,
        );
        let mut counts = BTreeMap::new();
        for (conn, entries) in std::mem::take(&mut self.chunk_index) {
            let mut data = Vec::with_capacity(12 * entries.len());
            for (t, off) in &entries {
                data.extend_from_slice(&time_bytes(*t));
                data.extend_from_slice(&off.to_le_bytes());
            }
            let conn_b = conn.to_le_bytes();
            let count = (entries.len() as u32).to_le_bytes();
            record(
                &mut out,
                &[
                    ("op", &[OP_INDEX_DATA]),
                    ("ver", &1u32.to_le_bytes()),
                    ("conn", &conn_b),
                    ("count", &count),
                ],
                &data,
            );
            counts.insert(conn, entries.len() as u32);
        }
        self.chunk.clear();
        self.put(&out)?;
        self.chunks.push(ChunkInfo {
            pos,
            start,
            end,
            counts,
        });
        Ok(())
    }

    /// Closes the last chunk, writes the index section and the final bag header, and renames
    /// the bag onto its path. Returns the number of messages and the file size.
    pub fn finish(mut self) -> Result<(u64, u64), IoError> {
        self.close_chunk()?;
        let index_pos = self.pos;
        let mut out = Vec::new();
        for (id, c) in self.connections.iter().enumerate() {
            c.record(id as u32, &mut out);
        }
        for ci in &self.chunks {
            let mut data = Vec::with_capacity(8 * ci.counts.len());
            for (conn, n) in &ci.counts {
                data.extend_from_slice(&conn.to_le_bytes());
                data.extend_from_slice(&n.to_le_bytes());
            }
            let pos = ci.pos.to_le_bytes();
            let (start, end) = (time_bytes(ci.start), time_bytes(ci.end));
            let count = (ci.counts.len() as u32).to_le_bytes();
            record(
                &mut out,
                &[
                    ("op", &[OP_CHUNK_INFO]),
                    ("ver", &1u32.to_le_bytes()),
                    ("chunk_pos", &pos),
                    ("start_time", &start),
                    ("end_time", &end),
                    ("count", &count),
                ],
                &data,
            );
        }
        self.put(&out)?;
        let header = self.header_record(index_pos);
        let bytes = self.pos;
        self.file.flush().map_err(|e| self.os(e))?;
        let f = self.file.get_mut();
        f.seek(SeekFrom::Start(MAGIC.len() as u64))
            .and_then(|_| f.write_all(&header))
            .map_err(|e| IoError::os(&self.path, e))?;
        if let Some(p) = self.partial.take() {
            crate::partial::persist(p, &self.path)?;
        }
        Ok((self.messages, bytes))
    }
}
