//! [`RunReader`]: replays a recorded run as [`RunMessage`]s.

use super::topics;
use crate::bag::TopicInfo;
use crate::error::{DecodeError, IoError};
use crate::mcap_file::McapFile;
use crate::ros1;
use idtrack_core::{GroundTruthFrame, Odometry, RunMessage, SensorMessage, Stamp};
use mcap::sans_io::indexed_reader::IndexedReader;
use std::collections::HashMap;
use std::path::Path;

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

fn decode(d: Decoder, log_time: u64, data: &[u8]) -> Result<RunMessage, DecodeError> {
    let sensor = match d {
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
        // Older runs also stored the true pose here; it is in `/ground_truth` too, and ignored.
        Decoder::RobotState => {
            SensorMessage::Odometry(serde_json::from_slice::<Odometry>(data).map_err(json_err)?)
        }
        Decoder::CmdVel => {
            return Ok(RunMessage::Command {
                stamp: Stamp::from_nanos(log_time as i64),
                twist: ros1::decode_twist(data)?,
            })
        }
        Decoder::GroundTruth => {
            return Ok(RunMessage::GroundTruth(
                serde_json::from_slice::<GroundTruthFrame>(data).map_err(json_err)?,
            ))
        }
    };
    Ok(RunMessage::Sensor(sensor))
}

/// Reads a run back as [`RunMessage`]s in log-time order (ties in recording order), one chunk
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
    pub fn read_all(path: impl AsRef<Path>) -> Result<Vec<RunMessage>, IoError> {
        RunReader::open(path)?.collect()
    }
}

impl Iterator for RunReader {
    type Item = Result<RunMessage, IoError>;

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
        // A message that does not decode is reported and reading goes on; anything else (a
        // corrupt chunk, an I/O error) ends the read.
        if matches!(&r, Err(e) if !matches!(e, IoError::Decode { .. })) {
            self.done = true;
        }
        Some(r)
    }
}
