//! One reader for every recording: the messages of its sensor topics as one stream in stamp order.
//!
//! * An idtrack run (an MCAP file [`crate::RunWriter`] wrote) is read whole, in log-time order:
//!   besides the sensor messages it holds what only a simulator knows (ground truth) and the
//!   commands sent.
//! * A ROS1 bag, or any other MCAP file with ROS1-encoded or CDR-encoded (rosbag2) channels:
//!   each requested topic is decoded on its own and the topics are merged by header stamp
//!   (a zero stamp, which some drivers leave, takes the record time). Of one stamp, the topic
//!   listed first comes first, so camera info listed before images precedes the images it
//!   describes.
//!
//! Every message comes as a [`RunMessage`]; those of a bag or a foreign MCAP file are all
//! [`RunMessage::Sensor`]. `tf2_msgs/TFMessage` topics ([`StreamKind::Tf`],
//! [`StreamKind::TfStatic`]) come as [`SensorMessage::Transforms`], a zero transform stamp taking
//! the record time; an idtrack run's own `/tf` (the true pose, for viewing) is never read.

use crate::bag::{Bag, BagItem, BagMessage};
use crate::error::IoError;
use crate::mcap_file::McapFile;
use crate::ros1::{Ros1Header, Ros1Image};
use crate::run::RunReader;
use crate::{cdr, cdr_msgs, file_kind, ros1, tf_msgs, FileKind};
use idtrack_core::{Odometry, RunMessage, SensorMessage, Stamp};
use std::path::Path;

/// A sensor stream of a recording.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamKind {
    /// `sensor_msgs/LaserScan`.
    Scan,
    /// `sensor_msgs/Image`, `rgb8` or `bgr8`.
    Rgb,
    /// `sensor_msgs/Image`, `16UC1` millimetres or `32FC1` metres.
    Depth,
    /// `sensor_msgs/CameraInfo`.
    CameraInfo,
    /// `nav_msgs/Odometry`.
    Odometry,
    /// `tf2_msgs/TFMessage` on `/tf`: stamped transforms. Not read from an idtrack run, whose
    /// `/tf` is the true robot pose, for viewing.
    Tf,
    /// `tf2_msgs/TFMessage` on `/tf_static`: fixed transforms (sensor mounts).
    TfStatic,
}

impl StreamKind {
    /// The ROS 2 message type (the ROS1 name drops the `msg/`).
    fn ros2_type(self) -> &'static str {
        match self {
            StreamKind::Scan => "sensor_msgs/msg/LaserScan",
            StreamKind::Rgb | StreamKind::Depth => "sensor_msgs/msg/Image",
            StreamKind::CameraInfo => "sensor_msgs/msg/CameraInfo",
            StreamKind::Odometry => "nav_msgs/msg/Odometry",
            StreamKind::Tf | StreamKind::TfStatic => "tf2_msgs/msg/TFMessage",
        }
    }
    fn ros1_type(self) -> String {
        self.ros2_type().replace("/msg/", "/")
    }
}

/// One stream to read: what it is, on which topic, and whether the recording must have it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StreamSpec {
    pub kind: StreamKind,
    pub topic: String,
    pub required: bool,
}

impl StreamSpec {
    pub fn required(kind: StreamKind, topic: &str) -> Self {
        StreamSpec {
            kind,
            topic: topic.to_string(),
            required: true,
        }
    }
    pub fn optional(kind: StreamKind, topic: &str) -> Self {
        StreamSpec {
            required: false,
            ..StreamSpec::required(kind, topic)
        }
    }
}

/// What a read found besides the messages.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ReadSummary {
    /// Whether the file is an idtrack run (every message read, in log-time order).
    pub idtrack_run: bool,
    /// Optional streams whose topic the recording does not have.
    pub missing: Vec<StreamSpec>,
    /// Messages handed to the callback.
    pub messages: u64,
    /// Messages that could not be decoded (a malformed image, a truncated scan), skipped; the
    /// container around them was sound, so reading went on.
    pub skipped: u64,
    /// The first skipped message's error, naming the file, topic, index and field.
    pub first_skipped: Option<String>,
}

impl ReadSummary {
    /// What was skipped, for a warning line: the count and the first error (which names the
    /// file, topic and message); `None` when nothing was.
    pub fn skipped_warning(&self) -> Option<String> {
        self.first_skipped.as_ref().map(|e| {
            format!(
                "{} messages could not be decoded and were skipped; the first: {e}",
                self.skipped
            )
        })
    }

    /// Counts an undecodable message, or hands back any other error (which stops the read).
    fn skip_or_stop(&mut self, e: IoError) -> Result<(), IoError> {
        match e {
            IoError::Decode { .. } => {
                self.skipped += 1;
                self.first_skipped.get_or_insert_with(|| e.to_string());
                Ok(())
            }
            e => Err(e),
        }
    }
}

pub(crate) type Stream<'b> =
    std::iter::Peekable<Box<dyn Iterator<Item = Result<SensorMessage, IoError>> + 'b>>;

/// Calls `f` with every message of the streams `specs` of the recording at `path`, in stamp
/// order (see the module docs), and stops at the first error, `f`'s or the file's; a single
/// message that does not decode is skipped and counted in [`ReadSummary::skipped`] instead. An
/// idtrack run gives all its messages whatever `specs` say; `f` picks.
pub fn for_each_message<E: From<IoError>>(
    path: &Path,
    specs: &[StreamSpec],
    mut f: impl FnMut(RunMessage) -> Result<(), E>,
) -> Result<ReadSummary, E> {
    let mut summary = ReadSummary::default();
    match file_kind(path)? {
        FileKind::Mcap => {
            let file = McapFile::open(path)?;
            if file.is_idtrack_run() {
                summary.idtrack_run = true;
                for m in RunReader::from_file(file)? {
                    match m {
                        Ok(m) => {
                            summary.messages += 1;
                            f(m)?;
                        }
                        Err(e) => summary.skip_or_stop(e)?,
                    }
                }
                return Ok(summary);
            }
            let mut streams = Vec::new();
            for spec in specs {
                match mcap_stream(&file, spec)? {
                    Some(s) => streams.push(s),
                    None => summary.missing.push(spec.clone()),
                }
            }
            merge(streams, &mut summary, &mut f)?;
        }
        FileKind::RosBag => {
            let bag = Bag::open(path)?;
            let mut streams = Vec::new();
            for spec in specs {
                match bag_stream(&bag, spec)? {
                    Some(s) => streams.push(s),
                    None => summary.missing.push(spec.clone()),
                }
            }
            merge(streams, &mut summary, &mut f)?;
        }
    }
    Ok(summary)
}

/// The earliest stamp next, until every stream is done (an error comes first).
fn merge<E: From<IoError>>(
    mut streams: Vec<Stream<'_>>,
    summary: &mut ReadSummary,
    f: &mut impl FnMut(RunMessage) -> Result<(), E>,
) -> Result<(), E> {
    loop {
        let mut best: Option<(usize, Stamp)> = None;
        for (i, s) in streams.iter_mut().enumerate() {
            let stamp = match s.peek() {
                None => continue,
                Some(Err(_)) => Stamp::from_nanos(i64::MIN),
                Some(Ok(m)) => m.stamp(),
            };
            if best.is_none_or(|(_, b)| stamp < b) {
                best = Some((i, stamp));
            }
        }
        let Some((i, _)) = best else {
            return Ok(());
        };
        match streams[i].next() {
            Some(Ok(m)) => {
                summary.messages += 1;
                f(RunMessage::Sensor(m))?;
            }
            Some(Err(e)) => summary.skip_or_stop(e)?,
            None => {}
        }
    }
}

/// A decoded message's stamp, or the record time when the header's is zero.
fn stamp_or(header: &Ros1Header, record_time: Stamp) -> Stamp {
    if header.stamp == Stamp::ZERO {
        record_time
    } else {
        header.stamp
    }
}

/// The error for a missing required topic, listing what the file has.
fn no_topic(path: &Path, topic: &str, available: Vec<String>) -> IoError {
    IoError::NoSuchTopic {
        path: path.to_path_buf(),
        topic: topic.to_string(),
        available: available.join(", "),
    }
}

fn bag_stream<'b>(bag: &'b Bag, spec: &StreamSpec) -> Result<Option<Stream<'b>>, IoError> {
    let topics: Vec<String> = bag.topics().into_iter().map(|t| t.topic).collect();
    if !topics.contains(&spec.topic) {
        return if spec.required {
            Err(no_topic(bag.path(), &spec.topic, topics))
        } else {
            Ok(None)
        };
    }
    fn boxed<'b, T: 'b>(
        it: impl Iterator<Item = BagItem<T>> + 'b,
        to_msg: impl Fn(BagMessage<T>) -> SensorMessage + 'b,
    ) -> Stream<'b> {
        let b: Box<dyn Iterator<Item = Result<SensorMessage, IoError>> + 'b> =
            Box::new(it.map(move |m| m.map(&to_msg)));
        b.peekable()
    }
    let t = spec.topic.as_str();
    Ok(Some(match spec.kind {
        StreamKind::Scan => boxed(bag.scans(t)?, |m| SensorMessage::Scan(m.value)),
        StreamKind::Rgb => boxed(bag.rgb_images(t)?, |mut m| {
            m.value.stamp = stamp_or(&m.header, m.record_time);
            SensorMessage::Rgb(m.value)
        }),
        StreamKind::Depth => boxed(bag.depth_images(t)?, |mut m| {
            m.value.stamp = stamp_or(&m.header, m.record_time);
            SensorMessage::Depth(m.value)
        }),
        StreamKind::CameraInfo => boxed(bag.camera_infos(t)?, |m| SensorMessage::CameraInfo {
            stamp: stamp_or(&m.header, m.record_time),
            info: m.value,
        }),
        StreamKind::Odometry => boxed(bag.odometry(t)?, |m| {
            let (odom, twist) = m.value;
            SensorMessage::Odometry(Odometry {
                stamp: stamp_or(&m.header, m.record_time),
                odom,
                twist,
            })
        }),
        StreamKind::Tf | StreamKind::TfStatic => {
            let is_static = spec.kind == StreamKind::TfStatic;
            let it = bag.messages(t, "tf2_msgs/TFMessage", |b| {
                let ts = tf_msgs::decode_tf_ros1(b)?;
                let h = Ros1Header {
                    seq: 0,
                    stamp: Stamp::ZERO,
                    frame_id: String::new(),
                };
                Ok((h, ts))
            })?;
            boxed(it, move |mut m| SensorMessage::Transforms {
                stamp: tf_msgs::stamp_transforms(&mut m.value, m.record_time),
                transforms: m.value,
                is_static,
            })
        }
    }))
}

/// How one MCAP channel's messages are decoded.
#[derive(Clone, Copy)]
enum Encoding {
    Ros1,
    Cdr,
}

/// Decodes one message of `kind` (`record_time` stands in for a zero header stamp).
fn decode(
    kind: StreamKind,
    enc: Encoding,
    data: &[u8],
    record_time: Stamp,
) -> Result<SensorMessage, crate::DecodeError> {
    let image = |data| -> Result<Ros1Image<'_>, crate::DecodeError> {
        match enc {
            Encoding::Ros1 => ros1::decode_image(data),
            Encoding::Cdr => cdr_msgs::decode_image(data),
        }
    };
    Ok(match kind {
        StreamKind::Scan => {
            let (h, mut s) = match enc {
                Encoding::Ros1 => ros1::decode_laser_scan(data)?,
                Encoding::Cdr => cdr::decode_laser_scan(data)?,
            };
            s.stamp = stamp_or(&h, record_time);
            SensorMessage::Scan(s)
        }
        StreamKind::Rgb => {
            let img = image(data)?;
            let mut rgb = img.to_rgb()?;
            rgb.stamp = stamp_or(&img.header, record_time);
            SensorMessage::Rgb(rgb)
        }
        StreamKind::Depth => {
            let img = image(data)?;
            let mut d = img.to_depth()?;
            d.stamp = stamp_or(&img.header, record_time);
            SensorMessage::Depth(d)
        }
        StreamKind::CameraInfo => {
            let (h, info) = match enc {
                Encoding::Ros1 => ros1::decode_camera_info(data)?,
                Encoding::Cdr => cdr_msgs::decode_camera_info(data)?,
            };
            SensorMessage::CameraInfo {
                stamp: stamp_or(&h, record_time),
                info,
            }
        }
        StreamKind::Odometry => {
            let (h, odom, twist) = match enc {
                Encoding::Ros1 => ros1::decode_odometry(data)?,
                Encoding::Cdr => cdr_msgs::decode_odometry(data)?,
            };
            SensorMessage::Odometry(Odometry {
                stamp: stamp_or(&h, record_time),
                odom,
                twist,
            })
        }
        StreamKind::Tf | StreamKind::TfStatic => {
            let mut transforms = match enc {
                Encoding::Ros1 => tf_msgs::decode_tf_ros1(data)?,
                Encoding::Cdr => tf_msgs::decode_tf_cdr(data)?,
            };
            SensorMessage::Transforms {
                stamp: tf_msgs::stamp_transforms(&mut transforms, record_time),
                transforms,
                is_static: kind == StreamKind::TfStatic,
            }
        }
    })
}

pub(crate) fn mcap_stream<'b>(
    file: &'b McapFile,
    spec: &StreamSpec,
) -> Result<Option<Stream<'b>>, IoError> {
    let mut wanted = Vec::new();
    let mut others = Vec::new();
    for (id, ch) in &file.summary.channels {
        if ch.topic != spec.topic {
            continue;
        }
        let schema = ch.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
        let enc = match ch.message_encoding.as_str() {
            "ros1" if schema == spec.kind.ros1_type() => Some(Encoding::Ros1),
            "cdr" if schema == spec.kind.ros2_type() => Some(Encoding::Cdr),
            _ => None,
        };
        match enc {
            Some(e) => wanted.push((*id, e)),
            None => others.push(format!("{schema} ({})", ch.message_encoding)),
        }
    }
    if wanted.is_empty() {
        if !others.is_empty() {
            return Err(IoError::WrongType {
                path: file.path.clone(),
                topic: spec.topic.clone(),
                found: others.join(", "),
                expected: format!(
                    "{} (ros1) or {} (cdr)",
                    spec.kind.ros1_type(),
                    spec.kind.ros2_type()
                ),
            });
        }
        return if spec.required {
            let topics = file.topics().into_iter().map(|t| t.topic).collect();
            Err(no_topic(&file.path, &spec.topic, topics))
        } else {
            Ok(None)
        };
    }
    let ids: Vec<u16> = wanted.iter().map(|(id, _)| *id).collect();
    let mut reader = file.reader(&ids)?;
    let kind = spec.kind;
    let topic = spec.topic.clone();
    let mut index = 0u64;
    let mut done = false;
    let it = std::iter::from_fn(move || loop {
        if done {
            return None;
        }
        // The reader filters by topic: skip other channels on the same topic.
        let item = file.next_message(&mut reader, |h, data| {
            let enc = wanted.iter().find(|(id, _)| *id == h.channel_id)?.1;
            Some(decode(
                kind,
                enc,
                data,
                Stamp::from_nanos(h.log_time as i64),
            ))
        });
        let r = match item {
            None => {
                done = true;
                return None;
            }
            Some(Ok(None)) => continue,
            Some(Ok(Some(r))) => {
                index += 1;
                // One undecodable message is one item; the stream goes on.
                return Some(r.map_err(|e| IoError::decode(&file.path, &topic, index - 1, e)));
            }
            Some(Err(e)) => Err(e),
        };
        // A broken container ends the stream.
        done = r.is_err();
        return Some(r);
    });
    let b: Box<dyn Iterator<Item = Result<SensorMessage, IoError>> + 'b> = Box::new(it);
    Ok(Some(b.peekable()))
}
