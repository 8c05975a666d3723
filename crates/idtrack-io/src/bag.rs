//! Reading ROS1 bags (format 2.0) with the `rosbag` crate: topic listing, `sensor_msgs/LaserScan`,
//! `geometry_msgs/PoseArray`, `sensor_msgs/Image` and `sensor_msgs/CameraInfo`.
//!
//! Messages come in file order (the order `rosbag record` received them), one chunk decompressed at
//! a time, so a long bag is never held in memory beyond its memory map. A bag that was not closed
//! cleanly (no index, or an index past the end of the file) is refused with a message that says so
//! (`rosbag reindex` repairs it); a corrupt record stops iteration with an error, never a panic.

use crate::error::{DecodeError, IoError};
use crate::limits::MAX_CHUNK_BYTES;
use crate::ros1::{self, Positions, Ros1Header};
use idtrack_core::{CameraInfo, DepthImage, LaserScan, Pose2D, RgbImage, Stamp, Twist};
use rosbag::{ChunkRecord, ChunkRecordsIterator, IndexRecord, MessageRecord, RosBag};
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::{Path, PathBuf};

/// ROS type names this module decodes.
pub const LASER_SCAN: &str = "sensor_msgs/LaserScan";
pub const POSE_ARRAY: &str = "geometry_msgs/PoseArray";
pub const IMAGE: &str = "sensor_msgs/Image";
pub const CAMERA_INFO: &str = "sensor_msgs/CameraInfo";
pub const ODOMETRY: &str = "nav_msgs/Odometry";

/// A topic of a bag (or MCAP file): its name, message type and number of messages.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    pub topic: String,
    /// ROS type name, e.g. `sensor_msgs/LaserScan`.
    pub msg_type: String,
    pub count: u64,
}

/// What the streaming readers yield.
pub type BagItem<T> = Result<BagMessage<T>, IoError>;

/// One decoded message with where it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage<T> {
    /// 0-based index of the message on its topic, in file order.
    pub index: u64,
    /// Time the recorder received the message (bag record time).
    pub record_time: Stamp,
    /// The message's `std_msgs/Header` (seq, stamp, frame_id).
    pub header: Ros1Header,
    pub value: T,
}

#[derive(Debug, Clone)]
struct Connection {
    topic: String,
    msg_type: String,
    definition: String,
}

/// An open ROS1 bag (memory-mapped).
pub struct Bag {
    path: PathBuf,
    bag: RosBag,
    /// Connection id -> topic and type. Several connections may share a topic.
    connections: HashMap<u32, Connection>,
    /// Message count per connection, from the index.
    counts: HashMap<u32, u64>,
}

/// Reads `index_pos` from the bag header so that the `rosbag` crate is never asked to slice past
/// the end of a truncated file (it would panic).
fn check_header(path: &Path) -> Result<(), IoError> {
    use std::io::Read;
    let mut f = std::fs::File::open(path).map_err(|e| IoError::os(path, e))?;
    let file_len = f.metadata().map_err(|e| IoError::os(path, e))?.len();
    let mut head = Vec::with_capacity(4096);
    f.by_ref()
        .take(4096)
        .read_to_end(&mut head)
        .map_err(|e| IoError::os(path, e))?;
    const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
    if !head.starts_with(MAGIC) {
        let what = if head.starts_with(b"#ROSBAG V1") {
            "a ROS bag of format 1.x (only 2.0 is supported; `rosbag fix` converts it)"
        } else if head.starts_with(b"\x89MCAP") {
            "an MCAP file, not a ROS1 bag"
        } else {
            "not a ROS1 bag (no `#ROSBAG V2.0` magic)"
        };
        return Err(IoError::container(path, what));
    }
    let rest = &head[MAGIC.len()..];
    let bad = || IoError::container(path, "corrupt bag header record");
    let hlen = u32::from_le_bytes(rest.get(..4).ok_or_else(bad)?.try_into().unwrap()) as usize;
    let mut fields = rest.get(4..4 + hlen).ok_or_else(bad)?;
    let mut index_pos = None;
    while fields.len() >= 4 {
        let n = u32::from_le_bytes(fields[..4].try_into().unwrap()) as usize;
        let f = fields.get(4..4 + n).ok_or_else(bad)?;
        if let Some(v) = f.strip_prefix(b"index_pos=") {
            index_pos = Some(u64::from_le_bytes(v.try_into().map_err(|_| bad())?));
        }
        fields = &fields[4 + n..];
    }
    let index_pos = index_pos.ok_or_else(bad)?;
    // The header record's data is padding; the chunk section starts after it.
    let pad_len = rest.get(4 + hlen..8 + hlen).ok_or_else(bad)?;
    let pad_len = u32::from_le_bytes(pad_len.try_into().unwrap()) as u64;
    let data_start = (MAGIC.len() + 8 + hlen) as u64 + pad_len;
    if index_pos == 0 || index_pos < data_start {
        return Err(IoError::container(
            path,
            "bag has no index (recording was not closed cleanly); run `rosbag reindex` on it",
        ));
    }
    if index_pos > file_len {
        return Err(IoError::container(
            path,
            format!(
                "truncated bag: index expected at byte {index_pos} but the file has {file_len} bytes"
            ),
        ));
    }
    Ok(())
}

/// Checks the declared decompressed size of every chunk against [`MAX_CHUNK_BYTES`] before the
/// `rosbag` crate decompresses one: it allocates the declared size up front. Headers that do not
/// parse are left for the chunk reader to report.
fn check_chunk_sizes(path: &Path, chunk_pos: &[u64]) -> Result<(), IoError> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(path).map_err(|e| IoError::os(path, e))?;
    for &pos in chunk_pos {
        let mut len = [0u8; 4];
        if f.seek(SeekFrom::Start(pos)).is_err() || f.read_exact(&mut len).is_err() {
            continue;
        }
        let len = u32::from_le_bytes(len) as usize;
        if len > 4096 {
            continue;
        }
        let mut header = vec![0u8; len];
        if f.read_exact(&mut header).is_err() {
            continue;
        }
        let mut fields = &header[..];
        while fields.len() >= 4 {
            let n = u32::from_le_bytes(fields[..4].try_into().unwrap()) as usize;
            let Some(field) = fields.get(4..4 + n) else {
                break;
            };
            if let Some(v) = field.strip_prefix(b"size=") {
                let size = v.try_into().map(u32::from_le_bytes).unwrap_or(0) as u64;
                if size > MAX_CHUNK_BYTES {
                    return Err(IoError::container(
                        path,
                        format!(
                            "chunk at byte {pos} declares {size} bytes uncompressed, over the limit of {MAX_CHUNK_BYTES}"
                        ),
                    ));
                }
            }
            fields = &fields[4 + n..];
        }
    }
    Ok(())
}

fn bag_err(path: &Path, what: &str, e: rosbag::Error) -> IoError {
    let msg = match e {
        rosbag::Error::OutOfBounds => {
            format!("truncated or corrupt bag ({what}): a record runs past the end of its section")
        }
        e => format!("corrupt bag ({what}): {e}"),
    };
    IoError::container(path, msg)
}

impl Bag {
    /// Opens a bag and reads its connection table and per-connection counts from the index.
    pub fn open(path: impl AsRef<Path>) -> Result<Bag, IoError> {
        let path = path.as_ref();
        check_header(path)?;
        let bag = RosBag::new(path).map_err(|e| IoError::container(path, e.to_string()))?;
        let mut connections = HashMap::new();
        let mut counts: HashMap<u32, u64> = HashMap::new();
        let mut chunk_pos = Vec::new();
        for rec in bag.index_records() {
            match rec.map_err(|e| bag_err(path, "index section", e))? {
                IndexRecord::Connection(c) => {
                    connections.insert(
                        c.id,
                        Connection {
                            topic: c.topic.to_string(),
                            msg_type: c.tp.to_string(),
                            definition: c.message_definition.to_string(),
                        },
                    );
                }
                IndexRecord::ChunkInfo(ci) => {
                    chunk_pos.push(ci.chunk_pos);
                    for e in ci.entries() {
                        *counts.entry(e.conn_id).or_default() += e.count as u64;
                    }
                }
                IndexRecord::IndexData(_) => {}
            }
        }
        check_chunk_sizes(path, &chunk_pos)?;
        Ok(Bag {
            path: path.to_path_buf(),
            bag,
            connections,
            counts,
        })
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Topics sorted by name, with type and message count (from the index, no decompression).
    pub fn topics(&self) -> Vec<TopicInfo> {
        let mut by_topic: BTreeMap<(String, String), u64> = BTreeMap::new();
        for (id, c) in &self.connections {
            *by_topic
                .entry((c.topic.clone(), c.msg_type.clone()))
                .or_default() += self.counts.get(id).copied().unwrap_or(0);
        }
        by_topic
            .into_iter()
            .map(|((topic, msg_type), count)| TopicInfo {
                topic,
                msg_type,
                count,
            })
            .collect()
    }

    /// The message definition text the recorder stored for `topic` (ROS1 `gendeps --cat` form).
    pub fn definition(&self, topic: &str) -> Option<&str> {
        self.connections
            .values()
            .find(|c| c.topic == topic)
            .map(|c| c.definition.as_str())
    }

    /// Connection ids of `topic`, checking that it exists and has type `expected`.
    fn connections_of(&self, topic: &str, expected: &str) -> Result<Vec<u32>, IoError> {
        let ids: Vec<u32> = self
            .connections
            .iter()
            .filter(|(_, c)| c.topic == topic)
            .map(|(id, _)| *id)
            .collect();
        if ids.is_empty() {
            let available = self
                .topics()
                .iter()
                .map(|t| format!("{} [{}]", t.topic, t.msg_type))
                .collect::<Vec<_>>()
                .join(", ");
            return Err(IoError::NoSuchTopic {
                path: self.path.clone(),
                topic: topic.to_string(),
                available,
            });
        }
        for id in &ids {
            let found = &self.connections[id].msg_type;
            if found != expected {
                return Err(IoError::WrongType {
                    path: self.path.clone(),
                    topic: topic.to_string(),
                    found: found.clone(),
                    expected: expected.to_string(),
                });
            }
        }
        Ok(ids)
    }

    /// Streams the messages of `topic` (which must have type `msg_type`), decoded by `decode`.
    pub fn messages<T, F>(
        &self,
        topic: &str,
        msg_type: &str,
        decode: F,
    ) -> Result<BagMessages<'_, T, F>, IoError>
    where
        F: FnMut(&[u8]) -> Result<(Ros1Header, T), DecodeError>,
    {
        let ids = self.connections_of(topic, msg_type)?;
        Ok(BagMessages {
            bag: self,
            topic: topic.to_string(),
            read: vec![0; ids.len()],
            ids,
            chunks: self.bag.chunk_records(),
            pending: VecDeque::new(),
            index: 0,
            decode,
            done: false,
        })
    }

    /// Streams `sensor_msgs/LaserScan` messages of `topic`. A scan whose header stamp is zero (some
    /// drivers leave it unset) gets the bag record time instead.
    pub fn scans(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = BagItem<LaserScan>> + '_, IoError> {
        Ok(self
            .messages(topic, LASER_SCAN, ros1::decode_laser_scan)?
            .map(|r| {
                r.map(|mut m| {
                    if m.value.stamp == Stamp::ZERO {
                        m.value.stamp = m.record_time;
                    }
                    m
                })
            }))
    }

    /// Streams `geometry_msgs/PoseArray` positions of `topic`.
    pub fn pose_arrays(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = BagItem<Positions>> + '_, IoError> {
        self.messages(topic, POSE_ARRAY, ros1::decode_pose_array)
    }

    /// Streams `sensor_msgs/Image` colour frames (`rgb8` or `bgr8`) of `topic`.
    pub fn rgb_images(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = BagItem<RgbImage>> + '_, IoError> {
        self.messages(topic, IMAGE, |b| {
            let img = ros1::decode_image(b)?;
            Ok((img.header.clone(), img.to_rgb()?))
        })
    }

    /// Streams `sensor_msgs/Image` depth frames (`16UC1` mm or `32FC1` m) of `topic`.
    pub fn depth_images(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = BagItem<DepthImage>> + '_, IoError> {
        self.messages(topic, IMAGE, |b| {
            let img = ros1::decode_image(b)?;
            Ok((img.header.clone(), img.to_depth()?))
        })
    }

    /// Streams `nav_msgs/Odometry` of `topic` as (planar pose, twist).
    pub fn odometry(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = BagItem<(Pose2D, Twist)>> + '_, IoError> {
        self.messages(topic, ODOMETRY, |b| {
            ros1::decode_odometry(b).map(|(h, p, t)| (h, (p, t)))
        })
    }

    /// Streams `sensor_msgs/CameraInfo` intrinsics of `topic`.
    pub fn camera_infos(
        &self,
        topic: &str,
    ) -> Result<impl Iterator<Item = BagItem<CameraInfo>> + '_, IoError> {
        self.messages(topic, CAMERA_INFO, ros1::decode_camera_info)
    }
}

/// Iterator over the decoded messages of one topic; decompresses one chunk at a time.
/// After the first error it yields nothing more. At the end of the bag it compares the messages
/// read per connection with the counts in the bag's index: a chunk that silently yields fewer
/// messages (a corrupt size field, a short decompression) ends the stream with
/// [`IoError::CountMismatch`] rather than as a shorter stream.
pub struct BagMessages<'a, T, F> {
    bag: &'a Bag,
    topic: String,
    ids: Vec<u32>,
    /// Messages read so far per connection, in the order of `ids`.
    read: Vec<u64>,
    chunks: ChunkRecordsIterator<'a>,
    pending: VecDeque<BagItem<T>>,
    index: u64,
    decode: F,
    done: bool,
}

impl<T, F> BagMessages<'_, T, F>
where
    F: FnMut(&[u8]) -> Result<(Ros1Header, T), DecodeError>,
{
    /// Decodes the wanted messages of the next chunk into `pending`; false at the end.
    fn fill(&mut self) -> bool {
        let path = &self.bag.path;
        loop {
            let Some(rec) = self.chunks.next() else {
                return self.check_counts();
            };
            let chunk = match rec {
                Ok(ChunkRecord::Chunk(c)) => c,
                Ok(ChunkRecord::IndexData(_)) => continue,
                Err(e) => {
                    self.pending
                        .push_back(Err(bag_err(path, "chunk section", e)));
                    return true;
                }
            };
            for m in chunk.messages() {
                match m {
                    Ok(MessageRecord::MessageData(md)) => {
                        let Some(k) = self.ids.iter().position(|id| *id == md.conn_id) else {
                            continue;
                        };
                        self.read[k] += 1;
                        let index = self.index;
                        self.index += 1;
                        let item = match (self.decode)(md.data) {
                            Ok((header, value)) => Ok(BagMessage {
                                index,
                                record_time: Stamp::from_nanos(md.time as i64),
                                header,
                                value,
                            }),
                            Err(e) => Err(IoError::decode(path, &self.topic, index, e)),
                        };
                        // A message that does not decode is one item; the chunk's other
                        // messages are still read.
                        self.pending.push_back(item);
                    }
                    Ok(MessageRecord::Connection(_)) => {}
                    Err(e) => {
                        self.pending
                            .push_back(Err(bag_err(path, "message record in chunk", e)));
                        return true;
                    }
                }
            }
            if !self.pending.is_empty() {
                return true;
            }
        }
    }
}

impl<T, F> BagMessages<'_, T, F> {
    /// At the end of the chunks: queues an error when the messages read differ from the index's
    /// counts; true when it did.
    fn check_counts(&mut self) -> bool {
        let indexed: Vec<u64> = self
            .ids
            .iter()
            .map(|id| self.bag.counts.get(id).copied().unwrap_or(0))
            .collect();
        if indexed == self.read {
            return false;
        }
        self.pending.push_back(Err(IoError::CountMismatch {
            path: self.bag.path.clone(),
            topic: self.topic.clone(),
            indexed: indexed.iter().sum(),
            read: self.read.iter().sum(),
        }));
        true
    }
}

impl<T, F> Iterator for BagMessages<'_, T, F>
where
    F: FnMut(&[u8]) -> Result<(Ros1Header, T), DecodeError>,
{
    type Item = BagItem<T>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        if self.pending.is_empty() && !self.fill() {
            self.done = true;
            return None;
        }
        let item = self.pending.pop_front()?;
        // A broken container ends the stream; one undecodable message does not.
        if matches!(&item, Err(e) if !matches!(e, IoError::Decode { .. })) {
            self.done = true;
            self.pending.clear();
        }
        Some(item)
    }
}

/// Topics of a ROS1 bag with type and message count.
pub fn list_topics(path: impl AsRef<Path>) -> Result<Vec<TopicInfo>, IoError> {
    Ok(Bag::open(path)?.topics())
}

/// All `sensor_msgs/LaserScan` messages of `topic`, in file order. Use [`Bag::scans`] to stream.
pub fn read_laser_scans(path: impl AsRef<Path>, topic: &str) -> Result<Vec<LaserScan>, IoError> {
    let bag = Bag::open(path)?;
    let out = bag.scans(topic)?.map(|m| m.map(|m| m.value)).collect();
    out
}

/// All `geometry_msgs/PoseArray` messages of `topic` as `(stamp, positions)`, in file order. The
/// stamp is the header stamp, or the bag record time when the header stamp is zero.
///
/// In the leg_tracker training bags the `/leg_cluster_positions` headers are unstamped and each
/// message was recorded just before its `/training_scan`: pair them by order (the counts are equal),
/// not by stamp.
pub fn read_pose_arrays(
    path: impl AsRef<Path>,
    topic: &str,
) -> Result<Vec<(Stamp, Positions)>, IoError> {
    let bag = Bag::open(path)?;
    let out = bag
        .pose_arrays(topic)?
        .map(|m| {
            m.map(|m| {
                let stamp = if m.header.stamp == Stamp::ZERO {
                    m.record_time
                } else {
                    m.header.stamp
                };
                (stamp, m.value)
            })
        })
        .collect();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros1::{encode_camera_info, encode_depth, encode_rgb};
    use idtrack_core::DepthData;

    fn record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
        let mut h = Vec::new();
        for (k, v) in fields {
            h.extend_from_slice(&((k.len() + 1 + v.len()) as u32).to_le_bytes());
            h.extend_from_slice(k.as_bytes());
            h.push(b'=');
            h.extend_from_slice(v);
        }
        out.extend_from_slice(&(h.len() as u32).to_le_bytes());
        out.extend_from_slice(&h);
        out.extend_from_slice(&(data.len() as u32).to_le_bytes());
        out.extend_from_slice(data);
    }

    fn time(ns: u64) -> [u8; 8] {
        let mut t = [0u8; 8];
        t[..4].copy_from_slice(&((ns / 1_000_000_000) as u32).to_le_bytes());
        t[4..].copy_from_slice(&((ns % 1_000_000_000) as u32).to_le_bytes());
        t
    }

    fn connection(out: &mut Vec<u8>, id: u32, topic: &str, ty: &str) {
        let mut d = Vec::new();
        for (k, v) in [
            ("topic", topic),
            ("type", ty),
            ("md5sum", "0123456789abcdef0123456789abcdef"),
            ("message_definition", "# test\n"),
        ] {
            d.extend_from_slice(&((k.len() + 1 + v.len()) as u32).to_le_bytes());
            d.extend_from_slice(k.as_bytes());
            d.push(b'=');
            d.extend_from_slice(v.as_bytes());
        }
        record(
            out,
            &[
                ("op", &[7]),
                ("conn", &id.to_le_bytes()),
                ("topic", topic.as_bytes()),
            ],
            &d,
        );
    }

    /// How the one chunk of a test bag is stored.
    #[derive(Clone, Copy)]
    enum TestChunk {
        None,
        /// bz2, with the header's `size` field as given (`None`: the true size).
        Bz2 {
            declared_size: Option<u32>,
        },
    }

    /// Writes a minimal uncompressed ROS1 bag (format 2.0, one chunk) so that camera topics, which
    /// the shared bags do not have, can be tested end to end through the `rosbag` crate.
    fn write_bag(topics: &[(&str, &str)], msgs: &[(u32, u64, Vec<u8>)], indexed: bool) -> Vec<u8> {
        write_bag_with(topics, msgs, indexed, TestChunk::None)
    }

    fn write_bag_with(
        topics: &[(&str, &str)],
        msgs: &[(u32, u64, Vec<u8>)],
        indexed: bool,
        storage: TestChunk,
    ) -> Vec<u8> {
        let mut chunk = Vec::new();
        for (i, (t, ty)) in topics.iter().enumerate() {
            connection(&mut chunk, i as u32, t, ty);
        }
        let mut offsets = vec![Vec::new(); topics.len()];
        for (conn, t, data) in msgs {
            offsets[*conn as usize].push((*t, chunk.len() as u32));
            record(
                &mut chunk,
                &[
                    ("op", &[2]),
                    ("conn", &conn.to_le_bytes()),
                    ("time", &time(*t)),
                ],
                data,
            );
        }
        let mut body = Vec::new();
        let chunk_pos = 4096 + 13;
        let (compression, size, stored): (&[u8], u32, Vec<u8>) = match storage {
            TestChunk::None => (b"none", chunk.len() as u32, chunk.clone()),
            TestChunk::Bz2 { declared_size } => {
                use std::io::Write;
                let mut z = bzip2::write::BzEncoder::new(Vec::new(), bzip2::Compression::best());
                z.write_all(&chunk).unwrap();
                let size = declared_size.unwrap_or(chunk.len() as u32);
                (b"bz2", size, z.finish().unwrap())
            }
        };
        record(
            &mut body,
            &[
                ("op", &[5]),
                ("compression", compression),
                ("size", &size.to_le_bytes()),
            ],
            &stored,
        );
        for (conn, offs) in offsets.iter().enumerate() {
            let mut d = Vec::new();
            for (t, o) in offs {
                d.extend_from_slice(&time(*t));
                d.extend_from_slice(&o.to_le_bytes());
            }
            record(
                &mut body,
                &[
                    ("op", &[4]),
                    ("ver", &1u32.to_le_bytes()),
                    ("conn", &(conn as u32).to_le_bytes()),
                    ("count", &(offs.len() as u32).to_le_bytes()),
                ],
                &d,
            );
        }
        let index_pos = (chunk_pos + body.len()) as u64;
        for (i, (t, ty)) in topics.iter().enumerate() {
            connection(&mut body, i as u32, t, ty);
        }
        let mut entries = Vec::new();
        for (conn, offs) in offsets.iter().enumerate() {
            entries.extend_from_slice(&(conn as u32).to_le_bytes());
            entries.extend_from_slice(&(offs.len() as u32).to_le_bytes());
        }
        let t0 = msgs.iter().map(|m| m.1).min().unwrap_or(0);
        let t1 = msgs.iter().map(|m| m.1).max().unwrap_or(0);
        record(
            &mut body,
            &[
                ("op", &[6]),
                ("ver", &1u32.to_le_bytes()),
                ("chunk_pos", &(chunk_pos as u64).to_le_bytes()),
                ("start_time", &time(t0)),
                ("end_time", &time(t1)),
                ("count", &(topics.len() as u32).to_le_bytes()),
            ],
            &entries,
        );
        let mut out = b"#ROSBAG V2.0\n".to_vec();
        let mut header = Vec::new();
        let ip = if indexed { index_pos } else { 0 };
        record(
            &mut header,
            &[
                ("op", &[3]),
                ("index_pos", &ip.to_le_bytes()),
                ("conn_count", &(topics.len() as u32).to_le_bytes()),
                ("chunk_count", &1u32.to_le_bytes()),
            ],
            &[],
        );
        // Pad the bag header record to 4096 bytes, as rosbag does.
        let pad = 4096 - header.len();
        header.truncate(header.len() - 4);
        header.extend_from_slice(&(pad as u32).to_le_bytes());
        header.extend(std::iter::repeat_n(b' ', pad));
        out.extend_from_slice(&header);
        assert_eq!(out.len(), chunk_pos);
        out.extend_from_slice(&body);
        out
    }

    fn camera_bag(indexed: bool) -> (Vec<u8>, RgbImage, [DepthImage; 2], CameraInfo) {
        let s = Stamp::from_nanos(1_600_000_000_250_000_000);
        let rgb = RgbImage {
            stamp: s,
            width: 4,
            height: 2,
            data: (0..24).collect(),
        };
        let d16 = DepthImage {
            stamp: s,
            width: 4,
            height: 2,
            data: DepthData::U16Mm(vec![0, 500, 1000, 65535, 1, 2, 3, 4]),
        };
        let d32 = DepthImage {
            data: DepthData::F32(vec![0.0, 0.5, 1.0, 7.5, f32::INFINITY, 2.0, 3.0, 4.0]),
            ..d16.clone()
        };
        let info = CameraInfo::d435_640x480();
        let t = ros1::ros_time(s).unwrap();
        let cam = "camera_color_optical_frame";
        let bag = write_bag(
            &[
                ("/camera/color/image_raw", IMAGE),
                ("/camera/depth/image_rect_raw", IMAGE),
                ("/camera/color/camera_info", CAMERA_INFO),
            ],
            &[
                (2, s.nanos() as u64, encode_camera_info(&info, 0, t, cam)),
                (0, s.nanos() as u64, encode_rgb(&rgb, 0, t, cam)),
                (1, s.nanos() as u64, encode_depth(&d16, 0, t, cam)),
                (1, s.nanos() as u64 + 1, encode_depth(&d32, 1, t, cam)),
            ],
            indexed,
        );
        (bag, rgb, [d16, d32], info)
    }

    #[test]
    fn odometry_from_a_bag() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("odom.bag");
        let poses = [Pose2D::new(0.0, 0.0, 0.0), Pose2D::new(0.5, -0.1, 2.0)];
        let msgs: Vec<(u32, u64, Vec<u8>)> = poses
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let ns = 1_000_000_000 + 100_000_000 * i as u64;
                let t = ros1::ros_time(Stamp::from_nanos(ns as i64)).unwrap();
                let twist = Twist::new(0.3, 0.1 * i as f64);
                (0, ns, ros1::encode_odometry(q, &twist, i as u32, t))
            })
            .collect();
        std::fs::write(&p, write_bag(&[("/odom", ODOMETRY)], &msgs, true)).unwrap();
        let bag = Bag::open(&p).unwrap();
        let got: Vec<_> = bag.odometry("/odom").unwrap().map(|m| m.unwrap()).collect();
        assert_eq!(got.len(), 2);
        assert_eq!(got[1].header.stamp, Stamp::from_nanos(1_100_000_000));
        let (pose, twist) = got[1].value;
        assert_eq!((pose.x, pose.y), (0.5, -0.1));
        assert!((pose.theta - 2.0).abs() < 1e-12);
        assert_eq!((twist.linear, twist.angular), (0.3, 0.1));
        // A topic the bag does not have is an error.
        assert!(bag.odometry("/nothing").is_err());
    }

    #[test]
    fn camera_topics_from_a_bag() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("camera.bag");
        let (bytes, rgb, depths, info) = camera_bag(true);
        std::fs::write(&p, bytes).unwrap();
        let bag = Bag::open(&p).unwrap();
        let topics = bag.topics();
        assert_eq!(topics.len(), 3);
        assert_eq!(topics[1].topic, "/camera/color/image_raw");
        assert_eq!(topics[2].count, 2);
        let got: Vec<_> = bag.rgb_images("/camera/color/image_raw").unwrap().collect();
        assert_eq!(got.len(), 1);
        assert_eq!(got[0].as_ref().unwrap().value, rgb);
        let got: Vec<DepthImage> = bag
            .depth_images("/camera/depth/image_rect_raw")
            .unwrap()
            .map(|m| m.unwrap().value)
            .collect();
        assert_eq!(got, depths.to_vec());
        assert_eq!(got[0].metres(1, 0), Some(0.5));
        let ci: Vec<_> = bag
            .camera_infos("/camera/color/camera_info")
            .unwrap()
            .collect();
        assert_eq!(ci[0].as_ref().unwrap().value, info);
        // A colour topic is not depth: the error names the message and the field.
        let e = bag
            .depth_images("/camera/color/image_raw")
            .unwrap()
            .next()
            .unwrap()
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("camera.bag") && e.contains("message 0") && e.contains("encoding"),
            "{e}"
        );
    }

    #[test]
    fn unindexed_bag_is_refused_with_hint() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("active.bag");
        std::fs::write(&p, camera_bag(false).0).unwrap();
        let e = Bag::open(&p).err().unwrap().to_string();
        assert!(e.contains("active.bag") && e.contains("reindex"), "{e}");
    }

    fn scan_msgs(n: usize) -> Vec<(u32, u64, Vec<u8>)> {
        (0..n)
            .map(|i| {
                let ns = 1_000_000_000 + 100_000_000 * i as u64;
                let stamp = Stamp::from_nanos(ns as i64);
                let s = LaserScan {
                    stamp,
                    frame: idtrack_core::Frame::Laser,
                    frame_id: String::new(),
                    angle_min: -1.0,
                    angle_increment: 0.1,
                    time_increment: 0.0,
                    scan_time: 0.1,
                    range_min: 0.1,
                    range_max: 10.0,
                    ranges: vec![1.0; 21],
                    intensities: vec![],
                };
                let t = ros1::ros_time(stamp).unwrap();
                (0, ns, ros1::encode_laser_scan(&s, i as u32, t))
            })
            .collect()
    }

    #[test]
    fn bz2_chunk_is_read_and_a_lying_size_is_an_error_not_a_loss() {
        let dir = tempfile::tempdir().unwrap();
        let topics = [("/scan", LASER_SCAN)];
        let msgs = scan_msgs(12);
        let good = dir.path().join("good.bag");
        let storage = TestChunk::Bz2 {
            declared_size: None,
        };
        std::fs::write(&good, write_bag_with(&topics, &msgs, true, storage)).unwrap();
        assert_eq!(read_laser_scans(&good, "/scan").unwrap().len(), 12);
        // `size=0`: the `rosbag` crate decompresses nothing and reports no error.
        let lying = dir.path().join("lying.bag");
        let storage = TestChunk::Bz2 {
            declared_size: Some(0),
        };
        std::fs::write(&lying, write_bag_with(&topics, &msgs, true, storage)).unwrap();
        let e = read_laser_scans(&lying, "/scan").unwrap_err();
        assert!(
            matches!(
                &e,
                IoError::CountMismatch {
                    indexed: 12,
                    read: 0,
                    ..
                }
            ),
            "{e}"
        );
        let e = e.to_string();
        assert!(e.contains("lying.bag") && e.contains("/scan"), "{e}");
    }

    #[test]
    fn chunk_declaring_more_than_the_budget_is_refused_before_decompression() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("bomb.bag");
        let storage = TestChunk::Bz2 {
            declared_size: Some(u32::MAX),
        };
        let bytes = write_bag_with(&[("/scan", LASER_SCAN)], &scan_msgs(3), true, storage);
        std::fs::write(&p, bytes).unwrap();
        let e = Bag::open(&p).err().unwrap().to_string();
        assert!(
            e.contains("bomb.bag") && e.contains("over the limit"),
            "{e}"
        );
    }
}
