//! [`RunWriter`]: records a run as an MCAP file on a writer thread.

use super::{Stream, FORMAT_VERSION, METADATA_NAME, STREAMS};
use crate::error::IoError;
use crate::mcap_file::FOOTER_LEN;
use crate::ros1;
use idtrack_core::{Frame, GroundTruthFrame, RunMessage, SensorMessage, Stamp};
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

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
///
/// The recording is written to a hidden temporary file beside `path` and renamed onto `path`
/// only once complete: an interrupted or failed run leaves the previous file at `path` as it was
/// (and a `.<name>.*.partial` file, removed unless the process was killed). A `path` that exists
/// and is not a regular file (a device, a pipe) is written in place.
pub struct RunWriter {
    path: PathBuf,
    /// The file being written, moved onto `path` when the recording is complete.
    partial: Option<tempfile::TempPath>,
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

pub(crate) fn mcap_err(path: &Path, e: mcap::McapError) -> IoError {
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
        let special = std::fs::metadata(&path).is_ok_and(|m| !m.is_file());
        // Read access too: `finish` rewrites the summary in place.
        let (file, partial) = if special {
            let f = std::fs::OpenOptions::new()
                .read(true)
                .write(true)
                .open(&path)
                .map_err(|e| IoError::os(&path, e))?;
            (f, None)
        } else {
            let (f, p) = crate::partial::create(&path)?;
            (f, Some(p))
        };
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
            partial,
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
    pub fn write(&mut self, msg: &RunMessage) -> Result<(), IoError> {
        let stamp = msg.stamp();
        match msg {
            RunMessage::Sensor(m) => self.write_sensor(m),
            RunMessage::GroundTruth(g) => {
                let what = "ground truth";
                let time = self.ros_time(what, stamp)?;
                if let Some(field) = non_finite_ground_truth(g) {
                    return Err(self.unrecordable(what, stamp, format!("`{field}` is not finite")));
                }
                let b = serde_json::to_vec(g).expect("GroundTruthFrame serialises");
                self.put(Stream::GroundTruth, stamp, b)?;
                if self.viewer_topics {
                    let tf = ros1::Transform {
                        parent: Frame::World.ros_name(),
                        child: Frame::Base.ros_name(),
                        iso: g.robot.iso3(),
                    };
                    self.put(Stream::Tf, stamp, ros1::encode_tf(&[tf], time))?;
                }
                Ok(())
            }
            RunMessage::Command { twist, .. } => {
                self.ros_time("command", stamp)?;
                let b = ros1::encode_twist(twist);
                self.put(Stream::CmdVel, stamp, b)
            }
        }
    }

    /// The ROS time of `stamp`, or the error naming the message whose stamp ROS cannot hold.
    fn ros_time(&self, what: &'static str, stamp: Stamp) -> Result<(u32, u32), IoError> {
        ros1::ros_time(stamp).ok_or_else(|| {
            self.unrecordable(what, stamp, "stamp outside ROS time (0 ..= 2^32 s)".into())
        })
    }

    /// Records one sensor message; see [`RunWriter::write`].
    pub fn write_sensor(&mut self, msg: &SensorMessage) -> Result<(), IoError> {
        let stamp = msg.stamp();
        let what = kind_name(msg);
        let time = self.ros_time(what, stamp)?;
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
            SensorMessage::Odometry(r) => {
                if r.values().iter().any(|v| !v.is_finite()) {
                    return Err(self.unrecordable(
                        what,
                        stamp,
                        format!("non-finite value in {r:?}"),
                    ));
                }
                let b = serde_json::to_vec(r).expect("Odometry serialises");
                self.put(Stream::RobotState, stamp, b)?;
                if self.viewer_topics {
                    let b =
                        ros1::encode_odometry(&r.odom, &r.twist, self.next_seq(Stream::Odom), time);
                    self.put(Stream::Odom, stamp, b)?;
                }
                Ok(())
            }
            // A run's frames are its mounts (`write_mounts`) and its odometry; a transform tree
            // from elsewhere would not be read back, so it is refused rather than lost.
            SensorMessage::Transforms { .. } => Err(self.unrecordable(
                what,
                stamp,
                "idtrack runs record mounts and odometry, not transform trees".into(),
            )),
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
        let summary = self.join()?;
        self.put_in_place()?;
        Ok(summary)
    }

    /// Moves the complete recording onto its path (a no-op when written in place).
    fn put_in_place(&mut self) -> Result<(), IoError> {
        match self.partial.take() {
            Some(p) => crate::partial::persist(p, &self.path),
            None => Ok(()),
        }
    }
}

impl Drop for RunWriter {
    fn drop(&mut self) {
        if self.thread.is_some() && self.join().is_ok() {
            let _ = self.put_in_place();
        }
        // An unfinished recording's temporary file is removed with `partial`.
    }
}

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
        SensorMessage::Odometry(_) => "odometry",
        SensorMessage::Transforms { .. } => "transforms",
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
