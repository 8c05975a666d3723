//! [`Ros2McapWriter`]: an MCAP file as rosbag2's MCAP storage writes it: profile `ros2`, one
//! `ros2msg` schema per type (named `pkg/msg/Type`, the concatenated ROS 2 definition from
//! [`crate::definitions::ros2_definition`]), channels with message encoding `cdr`, zstd chunks
//! of 768 KiB (rosbag2's default chunk size), log and publish time both the message stamp.
//! Written beside its path and renamed onto it by [`Ros2McapWriter::finish`], as every idtrack
//! output.

use crate::definitions::ros2_definition;
use crate::error::IoError;
use crate::run::mcap_err;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

const CHUNK_BYTES: u64 = 768 << 10;

/// Writes a rosbag2-style MCAP file; see the module docs.
pub struct Ros2McapWriter {
    path: PathBuf,
    partial: Option<tempfile::TempPath>,
    /// `None` once failed: the `mcap` writer panics when dropped after an error, so it is leaked.
    mcap: Option<mcap::Writer<BufWriter<File>>>,
    schemas: BTreeMap<String, u16>,
    sequence: BTreeMap<u16, u32>,
    messages: u64,
}

impl Ros2McapWriter {
    pub fn create(path: impl AsRef<Path>) -> Result<Ros2McapWriter, IoError> {
        let path = path.as_ref().to_path_buf();
        let (file, partial) = crate::partial::create(&path)?;
        let mcap = mcap::WriteOptions::new()
            .profile("ros2")
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_BYTES))
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| mcap_err(&path, e))?;
        Ok(Ros2McapWriter {
            path,
            partial: Some(partial),
            mcap: Some(mcap),
            schemas: BTreeMap::new(),
            sequence: BTreeMap::new(),
            messages: 0,
        })
    }

    /// Runs `f` on the writer; after an error the writer is leaked (see `mcap`) and every later
    /// call fails.
    fn with<T>(
        &mut self,
        f: impl FnOnce(&mut mcap::Writer<BufWriter<File>>) -> Result<T, mcap::McapError>,
    ) -> Result<T, IoError> {
        let Some(w) = self.mcap.as_mut() else {
            return Err(IoError::container(
                &self.path,
                "writing already stopped after an error",
            ));
        };
        match f(w) {
            Ok(v) => Ok(v),
            Err(e) => {
                std::mem::forget(self.mcap.take());
                Err(mcap_err(&self.path, e))
            }
        }
    }

    /// Adds a channel on `topic` for `ros1_type` (e.g. `sensor_msgs/LaserScan`, which becomes
    /// `sensor_msgs/msg/LaserScan`) and returns its id.
    pub fn add_channel(&mut self, topic: &str, ros1_type: &str) -> Result<u16, IoError> {
        let (name, def) = ros2_definition(ros1_type).ok_or_else(|| {
            IoError::container(&self.path, format!("no ROS 2 definition of `{ros1_type}`"))
        })?;
        let schema = match self.schemas.get(&name) {
            Some(id) => *id,
            None => {
                let id = self.with(|w| w.add_schema(&name, "ros2msg", def.as_bytes()))?;
                self.schemas.insert(name, id);
                id
            }
        };
        self.with(|w| w.add_channel(schema, topic, "cdr", &BTreeMap::new()))
    }

    /// Appends one CDR message of `channel` at `stamp_ns`.
    pub fn write(&mut self, channel: u16, stamp_ns: u64, data: &[u8]) -> Result<(), IoError> {
        let seq = self.sequence.entry(channel).or_insert(0);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: *seq,
            log_time: stamp_ns,
            publish_time: stamp_ns,
        };
        *seq = seq.wrapping_add(1);
        self.with(|w| w.write_to_known_channel(&header, data))?;
        self.messages += 1;
        Ok(())
    }

    /// Writes the summary and footer and renames the file onto its path. Returns the number of
    /// messages and the file size.
    pub fn finish(mut self) -> Result<(u64, u64), IoError> {
        self.with(|w| w.finish().map(|_| ()))?;
        let w = self.mcap.take().expect("present after a successful finish");
        let file = w
            .into_inner()
            .into_inner()
            .map_err(|e| IoError::os(&self.path, e.into_error()))?;
        let bytes = file
            .metadata()
            .map_err(|e| IoError::os(&self.path, e))?
            .len();
        drop(file);
        if let Some(p) = self.partial.take() {
            crate::partial::persist(p, &self.path)?;
        }
        Ok((self.messages, bytes))
    }
}
