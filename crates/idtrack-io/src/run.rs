//! Recording and replay of whole runs as MCAP files that open in Foxglove.
//!
//! One channel per stream. Sensor streams use ROS1 encodings (`ros1msg` schema with the `.msg`
//! text, `ros1` message encoding) so Foxglove and ROS tools display them as they would a real robot's
//! recording; streams that have no ROS type carrying all our fields are JSON with a JSON Schema.
//! See `docs/recording.md` for the per-channel schema.
//!
//! The round trip is lossless for what the core types carry: f32 ranges and f64 poses bit-exact
//! (NaN and inf included; JSON numbers are printed shortest-round-trip and parsed exactly), stamps
//! exact to the nanosecond, message order kept. The same messages give the same bytes.

use crate::bag::TopicInfo;
use crate::error::{DecodeError, IoError};
use crate::ros1;
use idtrack_core::{Frame, GroundTruthFrame, RobotState, SensorMessage, Stamp};
use mcap::sans_io::indexed_reader::{IndexedReadEvent, IndexedReader, IndexedReaderOptions};
use serde_json::json;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Topic names of a recorded run (the RealSense ROS driver's names for the camera streams).
pub mod topics {
    /// `sensor_msgs/LaserScan`.
    pub const SCAN: &str = "/scan";
    /// `sensor_msgs/Image`, `rgb8`.
    pub const RGB: &str = "/camera/color/image_raw";
    /// `sensor_msgs/Image`, `16UC1` (mm) or `32FC1` (m), aligned to the colour image.
    pub const DEPTH: &str = "/camera/aligned_depth_to_color/image_raw";
    /// `sensor_msgs/CameraInfo` of the colour (and aligned depth) image.
    pub const CAMERA_INFO: &str = "/camera/color/camera_info";
    /// JSON `idtrack/RobotState`: true pose, odometry pose and twist (authoritative).
    pub const ROBOT_STATE: &str = "/robot_state";
    /// `nav_msgs/Odometry` copy of the odometry pose and twist, for viewing only (not read back).
    pub const ODOM: &str = "/odom";
    /// `tf2_msgs/TFMessage`: `world` -> `base_link` from the true robot pose, for viewing only.
    pub const TF: &str = "/tf";
    /// `tf2_msgs/TFMessage`: sensor mounts (`base_link` -> `laser`, -> `camera_color_optical_frame`),
    /// written by [`super::RunWriter::write_mounts`], for viewing only.
    pub const TF_STATIC: &str = "/tf_static";
    /// `geometry_msgs/Twist`, velocity commands; the stamp is the MCAP log time.
    pub const CMD_VEL: &str = "/cmd_vel";
    /// JSON `idtrack/GroundTruthFrame`: robot pose and all people.
    pub const GROUND_TRUTH: &str = "/ground_truth";
}

/// MCAP metadata record that marks a file as an idtrack run.
const METADATA_NAME: &str = "idtrack";
const FORMAT_VERSION: &str = "1";

/// How chunks are compressed. All are standard MCAP compressions that Foxglove reads. Zstd levels
/// below 1 are zstd's fast modes (`--fast=N` is level `-N`): less compression, much more speed.
/// See `benches/run_io.rs` for speed and size of each on camera-rate data.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChunkCompression {
    None,
    Lz4,
    Zstd { level: i32 },
}

/// Options of [`RunWriter`]; `Default` is what `idtrack sim --out` uses.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunWriterOptions {
    pub compression: ChunkCompression,
    /// Uncompressed bytes after which a chunk is closed. Larger chunks compress better; a reader
    /// holds about one chunk in memory.
    pub chunk_size: u64,
    /// Extra zstd worker threads. 0 (the default) compresses on the recorder's own writer
    /// thread, which already runs beside the caller. The bytes written do not depend on the
    /// number of threads (for values >= 1), so recordings stay identical across machines.
    pub compression_threads: u32,
    /// Also write the viewer topics `/odom` (`nav_msgs/Odometry`) and `/tf` (robot pose) so
    /// Foxglove can plot the odometry and place scans and the robot in the world frame.
    pub viewer_topics: bool,
}

impl Default for RunWriterOptions {
    fn default() -> Self {
        RunWriterOptions {
            compression: ChunkCompression::Zstd { level: 1 },
            chunk_size: 4 << 20,
            compression_threads: 0,
            viewer_topics: true,
        }
    }
}

/// The streams of a run, one MCAP channel each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Stream {
    Scan,
    Rgb,
    Depth,
    CameraInfo,
    RobotState,
    Odom,
    CmdVel,
    GroundTruth,
    Tf,
    TfStatic,
}

const STREAMS: [Stream; 10] = [
    Stream::Scan,
    Stream::Rgb,
    Stream::Depth,
    Stream::CameraInfo,
    Stream::RobotState,
    Stream::Odom,
    Stream::CmdVel,
    Stream::GroundTruth,
    Stream::Tf,
    Stream::TfStatic,
];

impl Stream {
    fn topic(self) -> &'static str {
        match self {
            Stream::Scan => topics::SCAN,
            Stream::Rgb => topics::RGB,
            Stream::Depth => topics::DEPTH,
            Stream::CameraInfo => topics::CAMERA_INFO,
            Stream::RobotState => topics::ROBOT_STATE,
            Stream::Odom => topics::ODOM,
            Stream::CmdVel => topics::CMD_VEL,
            Stream::GroundTruth => topics::GROUND_TRUTH,
            Stream::Tf => topics::TF,
            Stream::TfStatic => topics::TF_STATIC,
        }
    }
    /// (schema name, schema encoding, schema text, message encoding)
    fn schema(self) -> (&'static str, &'static str, String, &'static str) {
        let ros = |name, def: String| (name, "ros1msg", def, "ros1");
        let js = |name, schema: serde_json::Value| {
            (
                name,
                "jsonschema",
                serde_json::to_string_pretty(&schema).expect("static schema"),
                "json",
            )
        };
        match self {
            Stream::Scan => ros("sensor_msgs/LaserScan", ros1::laser_scan_definition()),
            Stream::Rgb | Stream::Depth => ros("sensor_msgs/Image", ros1::image_definition()),
            Stream::CameraInfo => ros("sensor_msgs/CameraInfo", ros1::camera_info_definition()),
            Stream::Odom => ros("nav_msgs/Odometry", ros1::odometry_definition()),
            Stream::CmdVel => ros("geometry_msgs/Twist", ros1::twist_definition()),
            Stream::Tf | Stream::TfStatic => {
                ros("tf2_msgs/TFMessage", ros1::tf_message_definition())
            }
            Stream::RobotState => js("idtrack/RobotState", robot_state_schema()),
            Stream::GroundTruth => js("idtrack/GroundTruthFrame", ground_truth_schema()),
        }
    }
}

fn pose2d_schema(what: &str) -> serde_json::Value {
    json!({
        "type": "object",
        "description": what,
        "properties": {
            "x": {"type": "number", "description": "metres"},
            "y": {"type": "number", "description": "metres"},
            "theta": {"type": "number", "description": "yaw, radians, counter-clockwise from +x"}
        },
        "required": ["x", "y", "theta"]
    })
}

/// JSON Schema of `/robot_state` (serde form of `idtrack_core::RobotState`).
pub fn robot_state_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "idtrack/RobotState",
        "type": "object",
        "properties": {
            "stamp": {"type": "integer", "description": "nanoseconds since the run's epoch"},
            "pose": pose2d_schema("true pose in the world frame"),
            "odom": pose2d_schema("odometry pose (may drift from the true pose)"),
            "twist": {
                "type": "object",
                "description": "current velocity",
                "properties": {
                    "linear": {"type": "number", "description": "forward speed, m/s"},
                    "angular": {"type": "number", "description": "yaw rate, rad/s, counter-clockwise"}
                },
                "required": ["linear", "angular"]
            }
        },
        "required": ["stamp", "pose", "odom", "twist"]
    })
}

/// JSON Schema of `/ground_truth` (serde form of `idtrack_core::GroundTruthFrame`).
pub fn ground_truth_schema() -> serde_json::Value {
    json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": "idtrack/GroundTruthFrame",
        "type": "object",
        "properties": {
            "stamp": {"type": "integer", "description": "nanoseconds since the run's epoch"},
            "robot": pose2d_schema("true robot pose in the world frame"),
            "people": {
                "type": "array",
                "items": {
                    "type": "object",
                    "properties": {
                        "id": {"type": "integer", "description": "stable id (index in the scenario)"},
                        "name": {"type": "string", "description": "identity, as in the face gallery"},
                        "x": {"type": "number", "description": "body centre, world frame, metres"},
                        "y": {"type": "number", "description": "body centre, world frame, metres"},
                        "z": {"type": "number", "description": "head centre height above ground, metres"},
                        "body_yaw": {"type": "number", "description": "torso yaw, world frame, radians"},
                        "head_yaw": {"type": "number", "description": "head (face) yaw, world frame, radians"},
                        "visible_to_laser": {"type": "boolean"},
                        "visible_to_camera": {"type": "boolean"},
                        "face_visible": {"type": "boolean", "description": "face pasted into the RGB image"}
                    },
                    "required": ["id", "name", "x", "y", "z", "body_yaw", "head_yaw",
                                 "visible_to_laser", "visible_to_camera", "face_visible"]
                }
            }
        },
        "required": ["stamp", "robot", "people"]
    })
}

/// What [`RunWriter::finish`] reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunSummary {
    pub messages: u64,
    /// Size of the finished file, bytes.
    pub bytes: u64,
}

/// Writes a run to an MCAP file.
///
/// `write` serialises the message on the caller's thread and hands the bytes to a writer thread
/// that compresses and writes them, so recording overlaps with the simulation (the queue is
/// bounded: a writer that falls behind slows `write` down rather than filling memory). Call
/// [`RunWriter::finish`] to see errors of the last writes; dropping the writer also finishes the
/// file but ignores errors.
pub struct RunWriter {
    path: PathBuf,
    tx: Option<std::sync::mpsc::SyncSender<(mcap::records::MessageHeader, Vec<u8>)>>,
    thread: Option<std::thread::JoinHandle<Result<RunSummary, IoError>>>,
    channels: HashMap<Stream, u16>,
    seq: HashMap<Stream, u32>,
    viewer_topics: bool,
}

/// Messages queued between `write` and the writer thread (about 1 s of camera frames).
const QUEUE: usize = 64;

/// Schemas, channels and the metadata record, written at the start of a recording.
fn register_channels(
    mcap: &mut mcap::Writer<BufWriter<File>>,
    viewer_topics: bool,
) -> Result<HashMap<Stream, u16>, mcap::McapError> {
    let mut channels = HashMap::new();
    let mut schema_ids: BTreeMap<&str, u16> = BTreeMap::new();
    for s in STREAMS {
        if matches!(s, Stream::Odom | Stream::Tf) && !viewer_topics {
            continue;
        }
        let (name, enc, text, msg_enc) = s.schema();
        let schema_id = match schema_ids.get(name) {
            Some(id) => *id,
            None => {
                let id = mcap.add_schema(name, enc, text.as_bytes())?;
                schema_ids.insert(name, id);
                id
            }
        };
        let mut meta = BTreeMap::new();
        if matches!(s, Stream::Rgb | Stream::Depth | Stream::CameraInfo) {
            meta.insert(
                "frame_id".to_string(),
                Frame::CameraOptical.ros_name().to_string(),
            );
        }
        let id = mcap.add_channel(schema_id, s.topic(), msg_enc, &meta)?;
        channels.insert(s, id);
    }
    let meta = mcap::records::Metadata {
        name: METADATA_NAME.to_string(),
        metadata: BTreeMap::from([
            ("format".to_string(), "idtrack-run".to_string()),
            ("version".to_string(), FORMAT_VERSION.to_string()),
        ]),
    };
    mcap.write_metadata(&meta)?;
    Ok(channels)
}

/// The writer thread: writes queued messages, then (when the queue closes) the summary.
fn writer_thread(
    path: PathBuf,
    mut mcap: mcap::Writer<BufWriter<File>>,
    rx: std::sync::mpsc::Receiver<(mcap::records::MessageHeader, Vec<u8>)>,
) -> Result<RunSummary, IoError> {
    let mut messages = 0;
    let mut result = Ok(());
    for (header, data) in rx {
        result = mcap.write_to_known_channel(&header, &data);
        if result.is_err() {
            break;
        }
        messages += 1;
    }
    if result.is_ok() {
        result = mcap.finish().map(|_| ());
    }
    if let Err(e) = result {
        // After a failed write the `mcap` writer panics in its destructor (it tries to finish a
        // chunk it no longer has), so it is leaked instead: a one-off after an I/O error.
        std::mem::forget(mcap);
        return Err(mcap_err(&path, e));
    }
    let mut file = mcap
        .into_inner()
        .into_inner()
        .map_err(|e| IoError::os(&path, e.into_error()))?;
    canonicalize_summary(&mut file).map_err(|e| IoError::os(&path, e))?;
    let bytes = file.metadata().map_err(|e| IoError::os(&path, e))?.len();
    Ok(RunSummary { messages, bytes })
}

fn mcap_err(path: &Path, e: mcap::McapError) -> IoError {
    match e {
        mcap::McapError::Io(e) => IoError::os(path, e),
        e => IoError::container(path, format!("MCAP: {e}")),
    }
}

impl RunWriter {
    /// Creates (or truncates) `path` with the default options.
    pub fn create(path: impl AsRef<Path>) -> Result<RunWriter, IoError> {
        Self::create_with(path, RunWriterOptions::default())
    }

    pub fn create_with(
        path: impl AsRef<Path>,
        options: RunWriterOptions,
    ) -> Result<RunWriter, IoError> {
        let path = path.as_ref().to_path_buf();
        // Read access too: `finish` rewrites the summary in place.
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .open(&path)
            .map_err(|e| IoError::os(&path, e))?;
        let (compression, level) = match options.compression {
            ChunkCompression::None => (None, 0),
            ChunkCompression::Lz4 => (Some(mcap::Compression::Lz4), 0),
            // `mcap` passes the level on to zstd as `level as i32`, so a negative level (zstd's
            // fast modes) survives the round trip through its `u32` parameter.
            ChunkCompression::Zstd { level } => (Some(mcap::Compression::Zstd), level as u32),
        };
        let mut mcap = mcap::WriteOptions::new()
            .profile("ros1")
            .compression(compression)
            .compression_level(level)
            .compression_threads(options.compression_threads)
            .chunk_size(Some(options.chunk_size))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| mcap_err(&path, e))?;
        let channels = match register_channels(&mut mcap, options.viewer_topics) {
            Ok(c) => c,
            Err(e) => {
                // See `writer_thread`: a failed `mcap` writer must not be dropped.
                std::mem::forget(mcap);
                return Err(mcap_err(&path, e));
            }
        };
        let (tx, rx) = std::sync::mpsc::sync_channel(QUEUE);
        let thread_path = path.clone();
        let thread = std::thread::Builder::new()
            .name("idtrack-mcap-writer".into())
            .spawn(move || writer_thread(thread_path, mcap, rx))
            .map_err(|e| IoError::os(&path, e))?;
        Ok(RunWriter {
            path,
            tx: Some(tx),
            thread: Some(thread),
            channels,
            seq: HashMap::new(),
            viewer_topics: options.viewer_topics,
        })
    }

    fn unrecordable(&self, what: &'static str, stamp: Stamp, message: String) -> IoError {
        IoError::Unrecordable {
            path: self.path.clone(),
            what,
            stamp_ns: stamp.nanos(),
            message,
        }
    }

    fn put(&mut self, s: Stream, stamp: Stamp, data: Vec<u8>) -> Result<(), IoError> {
        let seq = self.seq.entry(s).or_insert(0);
        let header = mcap::records::MessageHeader {
            channel_id: self.channels[&s],
            sequence: *seq,
            log_time: stamp.nanos() as u64,
            publish_time: stamp.nanos() as u64,
        };
        *seq = seq.wrapping_add(1);
        let sent = self.tx.as_ref().map(|tx| tx.send((header, data)).is_ok());
        if sent == Some(true) {
            return Ok(());
        }
        // The writer thread stopped on an error (or an earlier call already reported it).
        Err(self.join().err().unwrap_or_else(|| {
            IoError::container(&self.path, "recording already stopped after an error")
        }))
    }

    /// Closes the queue and waits for the writer thread.
    fn join(&mut self) -> Result<RunSummary, IoError> {
        self.tx = None;
        match self.thread.take() {
            Some(t) => t.join().unwrap_or_else(|_| {
                Err(IoError::container(
                    &self.path,
                    "MCAP writer thread panicked",
                ))
            }),
            None => Err(IoError::container(
                &self.path,
                "recording already stopped after an error",
            )),
        }
    }

    fn next_seq(&self, s: Stream) -> u32 {
        self.seq.get(&s).copied().unwrap_or(0)
    }

    /// Records one message. Refuses (with an error naming the message) what could not be read back
    /// exactly: stamps outside ROS time (negative, or after 2106), images whose buffer does not
    /// match their size, non-finite poses or ground truth (JSON has no NaN).
    pub fn write(&mut self, msg: &SensorMessage) -> Result<(), IoError> {
        let stamp = msg.stamp();
        let what = kind_name(msg);
        let Some(time) = ros1::ros_time(stamp) else {
            return Err(self.unrecordable(
                what,
                stamp,
                "stamp outside ROS time (0 ..= 2^32 s)".into(),
            ));
        };
        let cam = Frame::CameraOptical.ros_name();
        match msg {
            SensorMessage::Scan(s) => {
                if !s.intensities.is_empty() && s.intensities.len() != s.ranges.len() {
                    return Err(self.unrecordable(
                        what,
                        stamp,
                        format!(
                            "{} intensities for {} ranges",
                            s.intensities.len(),
                            s.ranges.len()
                        ),
                    ));
                }
                let b = ros1::encode_laser_scan(s, self.next_seq(Stream::Scan), time);
                self.put(Stream::Scan, stamp, b)
            }
            SensorMessage::Rgb(img) => {
                img.validate("rgb image")
                    .map_err(|e| self.unrecordable(what, stamp, e.to_string()))?;
                let b = ros1::encode_rgb(img, self.next_seq(Stream::Rgb), time, cam);
                self.put(Stream::Rgb, stamp, b)
            }
            SensorMessage::Depth(img) => {
                img.validate("depth image")
                    .map_err(|e| self.unrecordable(what, stamp, e.to_string()))?;
                let b = ros1::encode_depth(img, self.next_seq(Stream::Depth), time, cam);
                self.put(Stream::Depth, stamp, b)
            }
            SensorMessage::CameraInfo { info, .. } => {
                let b =
                    ros1::encode_camera_info(info, self.next_seq(Stream::CameraInfo), time, cam);
                self.put(Stream::CameraInfo, stamp, b)
            }
            SensorMessage::Robot(r) => {
                let vals = r.values();
                if vals.iter().any(|v| !v.is_finite()) {
                    return Err(self.unrecordable(
                        what,
                        stamp,
                        format!("non-finite value in {r:?}"),
                    ));
                }
                let b = serde_json::to_vec(r).expect("RobotState serialises");
                self.put(Stream::RobotState, stamp, b)?;
                if self.viewer_topics {
                    let b =
                        ros1::encode_odometry(&r.odom, &r.twist, self.next_seq(Stream::Odom), time);
                    self.put(Stream::Odom, stamp, b)?;
                    let tf = ros1::Transform {
                        parent: Frame::World.ros_name(),
                        child: Frame::Base.ros_name(),
                        iso: r.pose.iso3(),
                    };
                    self.put(Stream::Tf, stamp, ros1::encode_tf(&[tf], time))?;
                }
                Ok(())
            }
            SensorMessage::GroundTruth(g) => {
                if let Some(field) = non_finite_ground_truth(g) {
                    return Err(self.unrecordable(what, stamp, format!("`{field}` is not finite")));
                }
                let b = serde_json::to_vec(g).expect("GroundTruthFrame serialises");
                self.put(Stream::GroundTruth, stamp, b)
            }
            SensorMessage::Command { twist, .. } => {
                let b = ros1::encode_twist(twist);
                self.put(Stream::CmdVel, stamp, b)
            }
        }
    }

    /// Records where the sensors sit on the robot as `/tf_static` (`base_link` -> `laser` and ->
    /// `camera_color_optical_frame`), so Foxglove's 3D panel can place scans and images. Call once,
    /// at the start of the run. For viewing only: [`RunReader`] does not read it back.
    pub fn write_mounts(
        &mut self,
        stamp: Stamp,
        laser: &idtrack_core::SensorMount,
        camera: &idtrack_core::SensorMount,
    ) -> Result<(), IoError> {
        let Some(time) = ros1::ros_time(stamp) else {
            return Err(self.unrecordable("mounts", stamp, "stamp outside ROS time".into()));
        };
        let base = Frame::Base.ros_name();
        let tfs = [
            ros1::Transform {
                parent: base,
                child: Frame::Laser.ros_name(),
                iso: laser.body_to_base(),
            },
            ros1::Transform {
                parent: base,
                child: Frame::CameraOptical.ros_name(),
                iso: camera.optical_to_base(),
            },
        ];
        self.put(Stream::TfStatic, stamp, ros1::encode_tf(&tfs, time))
    }

    /// Writes the queued messages, the index, summary and footer. Errors here (disk full) name
    /// the file.
    pub fn finish(mut self) -> Result<RunSummary, IoError> {
        self.join()
    }
}

impl Drop for RunWriter {
    fn drop(&mut self) {
        if self.thread.is_some() {
            let _ = self.join();
        }
    }
}

/// Footer record plus end magic: opcode, length, summary_start, summary_offset_start,
/// summary_crc, magic.
const FOOTER_LEN: usize = 1 + 8 + 8 + 8 + 4 + 8;

/// The `mcap` writer emits the summary's schema and channel records in hash-map order, which
/// differs from run to run. Sort each group by id in place (same bytes, same group offsets) and
/// refresh the summary CRC, so that equal messages give equal files.
fn canonicalize_summary(file: &mut File) -> std::io::Result<()> {
    use std::io::{Read, Seek, SeekFrom, Write};
    let len = file.seek(SeekFrom::End(0))?;
    if len < (FOOTER_LEN + 8) as u64 {
        return Ok(());
    }
    let mut footer = [0u8; FOOTER_LEN];
    file.seek(SeekFrom::Start(len - FOOTER_LEN as u64))?;
    file.read_exact(&mut footer)?;
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap());
    let summary_crc = u32::from_le_bytes(footer[25..29].try_into().unwrap());
    if summary_start == 0 || summary_start >= len {
        return Ok(());
    }
    let mut buf = vec![0u8; (len - summary_start) as usize];
    file.seek(SeekFrom::Start(summary_start))?;
    file.read_exact(&mut buf)?;
    let end = buf.len() - FOOTER_LEN;
    // Split into records, then sort each run of schema (0x03) or channel (0x04) records by id.
    let mut records: Vec<(u8, std::ops::Range<usize>)> = Vec::new();
    let mut at = 0;
    while at + 9 <= end {
        let op = buf[at];
        let n = u64::from_le_bytes(buf[at + 1..at + 9].try_into().unwrap()) as usize;
        let next = at + 9 + n;
        if next > end {
            return Ok(()); // not what we expect: leave the file as the library wrote it
        }
        records.push((op, at..next));
        at = next;
    }
    let id = |r: &std::ops::Range<usize>| u16::from_le_bytes([buf[r.start + 9], buf[r.start + 10]]);
    let mut out = buf.clone();
    let mut i = 0;
    while i < records.len() {
        let op = records[i].0;
        let mut j = i;
        while j < records.len() && records[j].0 == op {
            j += 1;
        }
        if op == 0x03 || op == 0x04 {
            let mut group: Vec<_> = records[i..j].iter().map(|(_, r)| r.clone()).collect();
            group.sort_by_key(&id);
            let mut w = records[i].1.start;
            for r in group {
                out[w..w + r.len()].copy_from_slice(&buf[r.clone()]);
                w += r.len();
            }
        }
        i = j;
    }
    debug_assert!(
        summary_crc == 0 || crc32fast::hash(&buf[..end + 25]) == summary_crc,
        "summary CRC computed over the wrong range"
    );
    if summary_crc != 0 {
        // The summary CRC covers the summary section and the footer up to the CRC field.
        let crc = crc32fast::hash(&out[..end + 25]);
        out[end + 25..end + 29].copy_from_slice(&crc.to_le_bytes());
    }
    if out != buf {
        file.seek(SeekFrom::Start(summary_start))?;
        file.write_all(&out)?;
    }
    Ok(())
}

fn kind_name(m: &SensorMessage) -> &'static str {
    match m {
        SensorMessage::Scan(_) => "laser scan",
        SensorMessage::Rgb(_) => "rgb image",
        SensorMessage::Depth(_) => "depth image",
        SensorMessage::CameraInfo { .. } => "camera info",
        SensorMessage::Robot(_) => "robot state",
        SensorMessage::GroundTruth(_) => "ground truth",
        SensorMessage::Command { .. } => "command",
    }
}

fn non_finite_ground_truth(g: &GroundTruthFrame) -> Option<String> {
    for (f, v) in [
        ("robot.x", g.robot.x),
        ("robot.y", g.robot.y),
        ("robot.theta", g.robot.theta),
    ] {
        if !v.is_finite() {
            return Some(f.to_string());
        }
    }
    for (i, p) in g.people.iter().enumerate() {
        for (f, v) in [
            ("x", p.x),
            ("y", p.y),
            ("z", p.z),
            ("body_yaw", p.body_yaw),
            ("head_yaw", p.head_yaw),
        ] {
            if !v.is_finite() {
                return Some(format!("people[{i}].{f}"));
            }
        }
    }
    None
}

/// How a channel of an MCAP file is decoded.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Decoder {
    Scan,
    Rgb,
    Depth,
    CameraInfo,
    RobotState,
    CmdVel,
    GroundTruth,
}

/// Picks the decoder for a channel by topic, schema and encoding; `None` for channels a run
/// reader does not turn into messages (e.g. `/odom`, which duplicates `/robot_state`).
fn decoder_for(ch: &mcap::Channel<'_>) -> Option<Decoder> {
    let schema = ch.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
    let ros1 = ch.message_encoding == "ros1";
    let json = ch.message_encoding == "json";
    Some(match (ch.topic.as_str(), schema) {
        (topics::SCAN, "sensor_msgs/LaserScan") if ros1 => Decoder::Scan,
        (topics::RGB, "sensor_msgs/Image") if ros1 => Decoder::Rgb,
        (topics::DEPTH, "sensor_msgs/Image") if ros1 => Decoder::Depth,
        (topics::CAMERA_INFO, "sensor_msgs/CameraInfo") if ros1 => Decoder::CameraInfo,
        (topics::CMD_VEL, "geometry_msgs/Twist") if ros1 => Decoder::CmdVel,
        (topics::ROBOT_STATE, _) if json => Decoder::RobotState,
        (topics::GROUND_TRUTH, _) if json => Decoder::GroundTruth,
        _ => return None,
    })
}

fn json_err(e: serde_json::Error) -> DecodeError {
    DecodeError::new("json", e.to_string())
}

fn decode(d: Decoder, log_time: u64, data: &[u8]) -> Result<SensorMessage, DecodeError> {
    Ok(match d {
        Decoder::Scan => SensorMessage::Scan(ros1::decode_laser_scan(data)?.1),
        Decoder::Rgb => SensorMessage::Rgb(ros1::decode_image(data)?.to_rgb()?),
        Decoder::Depth => SensorMessage::Depth(ros1::decode_image(data)?.to_depth()?),
        Decoder::CameraInfo => {
            let (h, info) = ros1::decode_camera_info(data)?;
            SensorMessage::CameraInfo {
                stamp: h.stamp,
                info,
            }
        }
        Decoder::CmdVel => SensorMessage::Command {
            stamp: Stamp::from_nanos(log_time as i64),
            twist: ros1::decode_twist(data)?,
        },
        Decoder::RobotState => {
            SensorMessage::Robot(serde_json::from_slice::<RobotState>(data).map_err(json_err)?)
        }
        Decoder::GroundTruth => SensorMessage::GroundTruth(
            serde_json::from_slice::<GroundTruthFrame>(data).map_err(json_err)?,
        ),
    })
}

/// Checks the data-section and summary CRCs (when the writer stored them): the indexed reader does
/// not, and a flipped bit in a chunk would otherwise come back as silently wrong data. One pass
/// of crc32 over the file, far faster than decompressing it.
fn verify_crcs(map: &[u8]) -> Result<(), String> {
    let len = map.len();
    if len < FOOTER_LEN + 8 {
        return Err("truncated MCAP file: too short for a footer".into());
    }
    let footer = &map[len - FOOTER_LEN..];
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap()) as usize;
    let summary_crc = u32::from_le_bytes(footer[25..29].try_into().unwrap());
    if summary_start != 0 && summary_crc != 0 {
        if summary_start > len - FOOTER_LEN {
            return Err("corrupt MCAP footer: summary start past the end".into());
        }
        if crc32fast::hash(&map[summary_start..len - FOOTER_LEN + 25]) != summary_crc {
            return Err("corrupt MCAP file: summary section CRC mismatch".into());
        }
    }
    // The DataEnd record (opcode 0x0F, length 4, crc) closes the data section.
    let data_end = if summary_start != 0 {
        summary_start
    } else {
        len - FOOTER_LEN
    };
    let Some(rec_start) = data_end.checked_sub(13) else {
        return Err("corrupt MCAP file: no data-end record".into());
    };
    let rec = &map[rec_start..data_end];
    if rec[0] != 0x0F || u64::from_le_bytes(rec[1..9].try_into().unwrap()) != 4 {
        return Err("corrupt MCAP file: no data-end record before the summary".into());
    }
    let data_crc = u32::from_le_bytes(rec[9..13].try_into().unwrap());
    if data_crc != 0 && crc32fast::hash(&map[..rec_start]) != data_crc {
        return Err("corrupt MCAP file: data section CRC mismatch".into());
    }
    Ok(())
}

/// A memory-mapped, indexed MCAP file and its summary.
pub(crate) struct McapFile {
    pub(crate) path: PathBuf,
    map: memmap2::Mmap,
    pub(crate) summary: mcap::Summary,
}

impl McapFile {
    pub(crate) fn open(path: &Path) -> Result<McapFile, IoError> {
        let file = File::open(path).map_err(|e| IoError::os(path, e))?;
        // SAFETY: the file is opened read-only; as with any memory map, it must not be truncated
        // by another process while it is read (recordings are written once and then only read).
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| IoError::os(path, e))?;
        if !map.starts_with(mcap::MAGIC) {
            return Err(IoError::container(path, "not an MCAP file (no MCAP magic)"));
        }
        let summary = match mcap::Summary::read(&map) {
            Ok(Some(s)) => s,
            Ok(None) => {
                return Err(IoError::container(
                    path,
                    "MCAP file has no summary section (unindexed); run `mcap recover` on it",
                ))
            }
            Err(e) => {
                return Err(IoError::container(
                    path,
                    format!("truncated or corrupt MCAP file (was the recording finished?): {e}"),
                ))
            }
        };
        verify_crcs(&map).map_err(|m| IoError::container(path, m))?;
        let messages = summary.stats.as_ref().map(|s| s.message_count).unwrap_or(0);
        if summary.chunk_indexes.is_empty() && messages > 0 {
            // The indexed reader would find no messages at all.
            return Err(IoError::container(
                path,
                format!("MCAP file has {messages} messages but no chunk index (unchunked files are not supported; `mcap recover` writes a chunked, indexed copy)"),
            ));
        }
        Ok(McapFile {
            path: path.to_path_buf(),
            map,
            summary,
        })
    }

    /// Whether the file was written by [`RunWriter`] (has our metadata record).
    pub(crate) fn is_idtrack_run(&self) -> bool {
        self.summary
            .metadata_indexes
            .iter()
            .any(|m| m.name == METADATA_NAME)
    }

    pub(crate) fn topics(&self) -> Vec<TopicInfo> {
        let counts = self
            .summary
            .stats
            .as_ref()
            .map(|s| s.channel_message_counts.clone())
            .unwrap_or_default();
        let mut out: Vec<TopicInfo> = self
            .summary
            .channels
            .values()
            .map(|c| TopicInfo {
                topic: c.topic.clone(),
                msg_type: c
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                count: counts.get(&c.id).copied().unwrap_or(0),
            })
            .collect();
        out.sort_by(|a, b| (&a.topic, &a.msg_type).cmp(&(&b.topic, &b.msg_type)));
        out
    }

    /// Messages of the given channels (all when empty) in log-time order, file order for ties.
    pub(crate) fn reader(&self, channels: &[u16]) -> Result<IndexedReader, IoError> {
        let mut opts = IndexedReaderOptions::new();
        if !channels.is_empty() {
            let topics: Vec<String> = channels
                .iter()
                .filter_map(|id| self.summary.channels.get(id).map(|c| c.topic.clone()))
                .collect();
            opts = opts.include_topics(topics);
        }
        IndexedReader::new_with_options(&self.summary, opts)
            .map_err(|e| IoError::container(&self.path, format!("corrupt MCAP index: {e}")))
    }

    /// Drives `reader` to its next message, feeding it chunks from the map, and hands the message
    /// to `f` (the data borrows the reader's chunk buffer).
    pub(crate) fn next_message<T>(
        &self,
        reader: &mut IndexedReader,
        mut f: impl FnMut(&mcap::records::MessageHeader, &[u8]) -> T,
    ) -> Option<Result<T, IoError>> {
        loop {
            let (offset, length) = match reader.next_event()? {
                Ok(IndexedReadEvent::ReadChunkRequest { offset, length }) => (offset, length),
                Ok(IndexedReadEvent::Message { header, data }) => {
                    return Some(Ok(f(&header, data)))
                }
                Err(e) => {
                    return Some(Err(IoError::container(
                        &self.path,
                        format!("corrupt MCAP data: {e}"),
                    )))
                }
            };
            let start = offset as usize;
            let Some(bytes) = start
                .checked_add(length)
                .and_then(|end| self.map.get(start..end))
            else {
                return Some(Err(IoError::container(
                    &self.path,
                    format!(
                        "truncated MCAP file: chunk at byte {offset} (+{length}) is past the end"
                    ),
                )));
            };
            if let Err(e) = reader.insert_chunk_record_data(offset, bytes) {
                return Some(Err(IoError::container(
                    &self.path,
                    format!("corrupt MCAP chunk at byte {offset}: {e}"),
                )));
            }
        }
    }
}

/// Reads a run back as [`SensorMessage`]s in log-time order (ties in recording order), one chunk
/// in memory at a time. Channels it does not know (and `/odom`) are skipped.
pub struct RunReader {
    file: McapFile,
    reader: IndexedReader,
    decoders: HashMap<u16, Decoder>,
    done: bool,
}

impl RunReader {
    /// Opens a recording; a truncated, unfinished or non-MCAP file is an error naming it.
    pub fn open(path: impl AsRef<Path>) -> Result<RunReader, IoError> {
        RunReader::from_file(McapFile::open(path.as_ref())?)
    }

    pub(crate) fn from_file(file: McapFile) -> Result<RunReader, IoError> {
        let decoders: HashMap<u16, Decoder> = file
            .summary
            .channels
            .iter()
            .filter_map(|(id, ch)| decoder_for(ch).map(|d| (*id, d)))
            .collect();
        let mut ids: Vec<u16> = decoders.keys().copied().collect();
        ids.sort_unstable();
        let reader = if ids.is_empty() {
            None
        } else {
            Some(file.reader(&ids)?)
        };
        let done = reader.is_none();
        let reader = match reader {
            Some(r) => r,
            None => file.reader(&[])?,
        };
        Ok(RunReader {
            file,
            reader,
            decoders,
            done,
        })
    }

    /// Topics in the file with schema name and message count.
    pub fn topics(&self) -> Vec<TopicInfo> {
        self.file.topics()
    }

    /// Whether the file was written by [`RunWriter`] (has our metadata record).
    pub fn is_idtrack_run(&self) -> bool {
        self.file.is_idtrack_run()
    }

    /// Reads the whole run into memory.
    pub fn read_all(path: impl AsRef<Path>) -> Result<Vec<SensorMessage>, IoError> {
        RunReader::open(path)?.collect()
    }
}

impl Iterator for RunReader {
    type Item = Result<SensorMessage, IoError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let decoders = &self.decoders;
        let file = &self.file;
        // The reader filters by topic; a foreign file may hold another channel on one of our
        // topics, whose messages are skipped.
        let r = loop {
            let item = file.next_message(&mut self.reader, |header, data| {
                let d = decoders.get(&header.channel_id)?;
                Some(decode(*d, header.log_time, data).map_err(|e| {
                    let topic = file.summary.channels[&header.channel_id].topic.clone();
                    IoError::decode(&file.path, &topic, header.sequence as u64, e)
                }))
            });
            match item {
                None => {
                    self.done = true;
                    return None;
                }
                Some(Ok(None)) => continue,
                Some(Ok(Some(r))) => break r,
                Some(Err(e)) => break Err(e),
            }
        };
        if r.is_err() {
            self.done = true;
        }
        Some(r)
    }
}
