//! Export of an idtrack run as a robot's recording: a ROS1 bag ([`BagWriter`]) and/or a
//! rosbag2-style MCAP file with CDR messages ([`Ros2McapWriter`]), with the topics a real robot
//! records (see `docs/export.md`):
//!
//! | topic | type | from the run |
//! |---|---|---|
//! | `/scan` | `sensor_msgs/LaserScan` | `/scan`, frame as recorded (`laser`) |
//! | `/odom` | `nav_msgs/Odometry` | `/robot_state` (the odometry, drift included): frame `odom`, child `base_link` |
//! | `/tf` | `tf2_msgs/TFMessage` | `odom` -> `base_link` of the same odometry, as a base driver publishes it |
//! | `/tf_static` | `tf2_msgs/TFMessage` | the run's mounts: `base_link` -> `laser`, -> `camera_color_optical_frame` (latched) |
//! | `/ground_truth` | `std_msgs/String` | the run's `/ground_truth` JSON, byte for byte |
//! | camera topics | `sensor_msgs/Image`, `CameraInfo` | only with [`ExportOptions::images`] |
//!
//! Every message is stamped with its sensor stamp, which is also its bag record time and MCAP
//! log time. The run's own `/tf` (the true pose in `world`) and `/cmd_vel` are not exported.

use crate::bag_writer::BagWriter;
use crate::cdr_write::{self, ros2_time};
use crate::encode::Transform;
use crate::error::IoError;
use crate::mcap_file::McapFile;
use crate::reader::{mcap_stream, StreamKind, StreamSpec};
use crate::ros1;
use crate::ros2_mcap::Ros2McapWriter;
use crate::run::{topics, RunReader};
use idtrack_core::{Frame, FrameTransform, RunMessage, SensorMessage, Stamp};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What to write.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExportOptions {
    /// A ROS1 bag.
    pub bag: Option<PathBuf>,
    /// A rosbag2-style MCAP file (CDR).
    pub ros2_mcap: Option<PathBuf>,
    /// Also the camera topics (colour, aligned depth, camera info): large.
    pub images: bool,
}

/// One exported topic.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ExportedTopic {
    pub topic: String,
    /// ROS1 type name (the ROS 2 one has `/msg/` after the package).
    pub msg_type: String,
    pub messages: u64,
}

/// What an export wrote.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct ExportSummary {
    /// Topics in the order of [`Topic`]; each output has all of them.
    pub topics: Vec<ExportedTopic>,
    /// Size of each output written, bytes, in the order bag, MCAP.
    pub bytes: Vec<(PathBuf, u64)>,
    /// Run messages that did not decode, skipped; the first's error.
    pub skipped: u64,
    pub first_skipped: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Topic {
    TfStatic,
    Scan,
    Odom,
    Tf,
    GroundTruth,
    CameraInfo,
    Rgb,
    Depth,
}

impl Topic {
    const ALL: [Topic; 8] = [
        Topic::TfStatic,
        Topic::Scan,
        Topic::Odom,
        Topic::Tf,
        Topic::GroundTruth,
        Topic::CameraInfo,
        Topic::Rgb,
        Topic::Depth,
    ];
    fn name(self) -> &'static str {
        match self {
            Topic::TfStatic => topics::TF_STATIC,
            Topic::Scan => topics::SCAN,
            Topic::Odom => topics::ODOM,
            Topic::Tf => topics::TF,
            Topic::GroundTruth => topics::GROUND_TRUTH,
            Topic::CameraInfo => topics::CAMERA_INFO,
            Topic::Rgb => topics::RGB,
            Topic::Depth => topics::DEPTH,
        }
    }
    fn ros1_type(self) -> &'static str {
        match self {
            Topic::TfStatic | Topic::Tf => "tf2_msgs/TFMessage",
            Topic::Scan => "sensor_msgs/LaserScan",
            Topic::Odom => "nav_msgs/Odometry",
            Topic::GroundTruth => "std_msgs/String",
            Topic::CameraInfo => "sensor_msgs/CameraInfo",
            Topic::Rgb | Topic::Depth => "sensor_msgs/Image",
        }
    }
    fn is_camera(self) -> bool {
        matches!(self, Topic::CameraInfo | Topic::Rgb | Topic::Depth)
    }
}

/// The open outputs and their channel ids.
struct Outputs {
    bag: Option<(BagWriter, BTreeMap<Topic, u32>)>,
    mcap: Option<(Ros2McapWriter, BTreeMap<Topic, u16>)>,
    counts: BTreeMap<Topic, u64>,
    /// ROS1 `seq` per topic.
    seq: BTreeMap<Topic, u32>,
}

impl Outputs {
    fn open(opts: &ExportOptions) -> Result<Outputs, IoError> {
        let wanted: Vec<Topic> = Topic::ALL
            .into_iter()
            .filter(|t| opts.images || !t.is_camera())
            .collect();
        let bag = match &opts.bag {
            Some(p) => {
                let mut w = BagWriter::create(p)?;
                let mut ids = BTreeMap::new();
                for t in &wanted {
                    let latched = *t == Topic::TfStatic;
                    ids.insert(*t, w.add_connection(t.name(), t.ros1_type(), latched)?);
                }
                Some((w, ids))
            }
            None => None,
        };
        let mcap = match &opts.ros2_mcap {
            Some(p) => {
                let mut w = Ros2McapWriter::create(p)?;
                let mut ids = BTreeMap::new();
                for t in &wanted {
                    ids.insert(*t, w.add_channel(t.name(), t.ros1_type())?);
                }
                Some((w, ids))
            }
            None => None,
        };
        Ok(Outputs {
            bag,
            mcap,
            counts: wanted.into_iter().map(|t| (t, 0)).collect(),
            seq: BTreeMap::new(),
        })
    }

    /// Writes one message on `topic` at `stamp`, serialised by `ros1` (given the `seq`) and
    /// `cdr` for each output there is.
    fn put(
        &mut self,
        topic: Topic,
        stamp: Stamp,
        time: (u32, u32),
        ros1: impl FnOnce(u32) -> Vec<u8>,
        cdr: impl FnOnce() -> Vec<u8>,
    ) -> Result<(), IoError> {
        let seq = self.seq.entry(topic).or_insert(0);
        if let Some((w, ids)) = self.bag.as_mut() {
            w.write(ids[&topic], time, &ros1(*seq))?;
        }
        *seq = seq.wrapping_add(1);
        if let Some((w, ids)) = self.mcap.as_mut() {
            w.write(ids[&topic], stamp.nanos() as u64, &cdr())?;
        }
        *self.counts.entry(topic).or_default() += 1;
        Ok(())
    }

    fn transforms(
        &mut self,
        topic: Topic,
        stamp: Stamp,
        time: (u32, u32),
        tfs: &[Transform<'_>],
    ) -> Result<(), IoError> {
        self.put(
            topic,
            stamp,
            time,
            |_| ros1::encode_tf(tfs, time),
            || cdr_write::encode_tf(tfs, time),
        )
    }
}

/// The number of run messages an export reads (for a progress bar): every message of the run
/// but its viewer topics.
pub fn run_message_count(input: &Path) -> Result<u64, IoError> {
    let file = McapFile::open(input)?;
    Ok(file
        .topics()
        .iter()
        .filter(|t| ![topics::ODOM, topics::TF, topics::TF_STATIC].contains(&t.topic.as_str()))
        .map(|t| t.count)
        .sum())
}

/// Exports the idtrack run `input` (see the module docs); `progress` is called with the number
/// of run messages read so far. Outputs appear only when complete.
pub fn export_run(
    input: &Path,
    opts: &ExportOptions,
    mut progress: impl FnMut(u64),
) -> Result<ExportSummary, IoError> {
    let file = McapFile::open(input)?;
    if !file.is_idtrack_run() {
        return Err(IoError::container(
            input,
            "not an idtrack run (`idtrack sim --out` writes one); only runs are exported",
        ));
    }
    let mounts = read_mounts(&file)?;
    let mut out = Outputs::open(opts)?;
    let mut summary = ExportSummary::default();
    // The stamp a ROS time cannot hold is refused naming the output (and the message).
    let out_path = opts
        .bag
        .clone()
        .or(opts.ros2_mcap.clone())
        .unwrap_or_default();
    let time_of = |what: &'static str, stamp: Stamp| {
        ros2_time(stamp).ok_or_else(|| IoError::Unrecordable {
            path: out_path.clone(),
            what,
            stamp_ns: stamp.nanos(),
            message: "stamp outside ROS time (0 ..= 2^31 s)".into(),
        })
    };
    if let Some((stamp, tfs)) = &mounts {
        let time = time_of("mounts", *stamp)?;
        let tfs: Vec<Transform> = tfs
            .iter()
            .map(|t| Transform {
                parent: &t.parent,
                child: &t.child,
                iso: t.transform,
            })
            .collect();
        out.transforms(Topic::TfStatic, *stamp, time, &tfs)?;
    }
    let cam = Frame::CameraOptical.ros_name();
    let mut read = 0u64;
    for m in RunReader::from_file(file)? {
        read += 1;
        progress(read);
        let m = match m {
            Ok(m) => m,
            Err(e @ IoError::Decode { .. }) => {
                summary.skipped += 1;
                summary.first_skipped.get_or_insert_with(|| e.to_string());
                continue;
            }
            Err(e) => return Err(e),
        };
        let stamp = m.stamp();
        match &m {
            RunMessage::Sensor(SensorMessage::Scan(s)) => {
                let t = time_of("laser scan", stamp)?;
                out.put(
                    Topic::Scan,
                    stamp,
                    t,
                    |seq| ros1::encode_laser_scan(s, seq, t),
                    || cdr_write::encode_laser_scan(s, t),
                )?;
            }
            RunMessage::Sensor(SensorMessage::Odometry(o)) => {
                let t = time_of("odometry", stamp)?;
                out.put(
                    Topic::Odom,
                    stamp,
                    t,
                    |seq| ros1::encode_odometry(&o.odom, &o.twist, seq, t),
                    || cdr_write::encode_odometry(&o.odom, &o.twist, t),
                )?;
                let tf = [Transform {
                    parent: "odom",
                    child: Frame::Base.ros_name(),
                    iso: o.odom.iso3(),
                }];
                out.transforms(Topic::Tf, stamp, t, &tf)?;
            }
            RunMessage::GroundTruth(g) => {
                let t = time_of("ground truth", stamp)?;
                let json = serde_json::to_string(g).expect("GroundTruthFrame serialises");
                out.put(
                    Topic::GroundTruth,
                    stamp,
                    t,
                    |_| {
                        let mut w = ros1::Writer::default();
                        crate::encode::string(&mut w, &json);
                        w.buf
                    },
                    || cdr_write::encode_string(&json),
                )?;
            }
            RunMessage::Sensor(SensorMessage::CameraInfo { info, .. }) if opts.images => {
                let t = time_of("camera info", stamp)?;
                out.put(
                    Topic::CameraInfo,
                    stamp,
                    t,
                    |seq| ros1::encode_camera_info(info, seq, t, cam),
                    || cdr_write::encode_camera_info(info, t, cam),
                )?;
            }
            RunMessage::Sensor(SensorMessage::Rgb(img)) if opts.images => {
                let t = time_of("rgb image", stamp)?;
                out.put(
                    Topic::Rgb,
                    stamp,
                    t,
                    |seq| ros1::encode_rgb(img, seq, t, cam),
                    || cdr_write::encode_rgb(img, t, cam),
                )?;
            }
            RunMessage::Sensor(SensorMessage::Depth(img)) if opts.images => {
                let t = time_of("depth image", stamp)?;
                out.put(
                    Topic::Depth,
                    stamp,
                    t,
                    |seq| ros1::encode_depth(img, seq, t, cam),
                    || cdr_write::encode_depth(img, t, cam),
                )?;
            }
            _ => {}
        }
    }
    summary.topics = out
        .counts
        .iter()
        .map(|(t, n)| ExportedTopic {
            topic: t.name().to_string(),
            msg_type: t.ros1_type().to_string(),
            messages: *n,
        })
        .collect();
    if let Some((w, _)) = out.bag.take() {
        let (_, bytes) = w.finish()?;
        summary
            .bytes
            .push((opts.bag.clone().unwrap_or_default(), bytes));
    }
    if let Some((w, _)) = out.mcap.take() {
        let (_, bytes) = w.finish()?;
        summary
            .bytes
            .push((opts.ros2_mcap.clone().unwrap_or_default(), bytes));
    }
    Ok(summary)
}

/// The run's sensor mounts: its first `/tf_static` message, when it has one.
fn read_mounts(file: &McapFile) -> Result<Option<(Stamp, Vec<FrameTransform>)>, IoError> {
    let spec = StreamSpec::optional(StreamKind::TfStatic, topics::TF_STATIC);
    let Some(mut stream) = mcap_stream(file, &spec)? else {
        return Ok(None);
    };
    match stream.next() {
        Some(Ok(SensorMessage::Transforms {
            stamp, transforms, ..
        })) => Ok(Some((stamp, transforms))),
        Some(Err(e)) => Err(e),
        _ => Ok(None),
    }
}
