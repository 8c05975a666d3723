//! Laser scans from either container: ROS1 bags and MCAP files (ours, or any whose channel holds
//! `sensor_msgs/LaserScan` in ROS1 encoding, or ROS2 `sensor_msgs/msg/LaserScan` in CDR as rosbag2
//! writes). The format is told by the file's magic bytes, not its name.

use crate::bag::{Bag, BagMessage, TopicInfo};
use crate::error::IoError;
use crate::mcap_file::McapFile;
use crate::{cdr, ros1};
use idtrack_core::{LaserScan, Stamp};
use std::io::Read;
use std::ops::ControlFlow;
use std::path::Path;

/// Container formats this crate reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FileKind {
    RosBag,
    Mcap,
}

/// Tells a ROS1 bag from an MCAP file by its first bytes.
pub fn file_kind(path: impl AsRef<Path>) -> Result<FileKind, IoError> {
    let path = path.as_ref();
    let mut head = [0u8; 13];
    let mut f = std::fs::File::open(path).map_err(|e| IoError::os(path, e))?;
    let n = f.read(&mut head).map_err(|e| IoError::os(path, e))?;
    let head = &head[..n];
    if head.starts_with(b"#ROSBAG") {
        Ok(FileKind::RosBag)
    } else if head.starts_with(mcap::MAGIC) {
        Ok(FileKind::Mcap)
    } else {
        Err(IoError::container(
            path,
            "neither a ROS1 bag nor an MCAP file (unknown magic bytes)",
        ))
    }
}

/// Topics of a bag or MCAP file with type (schema name) and message count.
pub fn list_topics_any(path: impl AsRef<Path>) -> Result<Vec<TopicInfo>, IoError> {
    let path = path.as_ref();
    match file_kind(path)? {
        FileKind::RosBag => Ok(Bag::open(path)?.topics()),
        FileKind::Mcap => Ok(McapFile::open(path)?.topics()),
    }
}

#[derive(Clone, Copy)]
enum ScanEncoding {
    Ros1,
    Cdr,
}

fn scan_encoding(ch: &mcap::Channel<'_>) -> Option<ScanEncoding> {
    let schema = ch.schema.as_ref().map(|s| s.name.as_str()).unwrap_or("");
    let is_scan = schema == "sensor_msgs/LaserScan" || schema == "sensor_msgs/msg/LaserScan";
    match ch.message_encoding.as_str() {
        "ros1" if is_scan => Some(ScanEncoding::Ros1),
        "cdr" if is_scan => Some(ScanEncoding::Cdr),
        _ => None,
    }
}

/// Calls `f` with every scan of `topic`, in file order for bags and log-time order for MCAP, without
/// holding the file in memory; `f` returns `ControlFlow::Break` to stop early. Returns how many
/// scans were passed to `f`. A scan whose header stamp is zero gets the record (log) time.
pub fn for_each_scan(
    path: impl AsRef<Path>,
    topic: &str,
    f: impl FnMut(BagMessage<LaserScan>) -> ControlFlow<()>,
) -> Result<u64, IoError> {
    for_each_scan_inner(path.as_ref(), topic, &mut || {}, f)
}

/// [`for_each_scan`], calling `opened` once the file is open and the topic found.
fn for_each_scan_inner(
    path: &Path,
    topic: &str,
    opened: &mut dyn FnMut(),
    mut f: impl FnMut(BagMessage<LaserScan>) -> ControlFlow<()>,
) -> Result<u64, IoError> {
    let mut n = 0;
    match file_kind(path)? {
        FileKind::RosBag => {
            let bag = Bag::open(path)?;
            let scans = bag.scans(topic)?;
            opened();
            for m in scans {
                n += 1;
                if f(m?).is_break() {
                    break;
                }
            }
        }
        FileKind::Mcap => {
            let file = McapFile::open(path)?;
            let mut wanted = Vec::new();
            let mut others = Vec::new();
            for (id, ch) in &file.summary.channels {
                if ch.topic == topic {
                    match scan_encoding(ch) {
                        Some(enc) => wanted.push((*id, enc)),
                        None => others.push(format!(
                            "{} ({})",
                            ch.schema
                                .as_ref()
                                .map(|s| s.name.as_str())
                                .unwrap_or("no schema"),
                            ch.message_encoding
                        )),
                    }
                }
            }
            if wanted.is_empty() {
                return Err(if others.is_empty() {
                    IoError::NoSuchTopic {
                        path: path.to_path_buf(),
                        topic: topic.to_string(),
                        available: file
                            .topics()
                            .iter()
                            .map(|t| format!("{} [{}]", t.topic, t.msg_type))
                            .collect::<Vec<_>>()
                            .join(", "),
                    }
                } else {
                    IoError::WrongType {
                        path: path.to_path_buf(),
                        topic: topic.to_string(),
                        found: others.join(", "),
                        expected: "sensor_msgs/LaserScan (ros1) or sensor_msgs/msg/LaserScan (cdr)"
                            .into(),
                    }
                });
            }
            let ids: Vec<u16> = wanted.iter().map(|(id, _)| *id).collect();
            let mut reader = file.reader(&ids)?;
            opened();
            loop {
                let index = n;
                // The reader filters by topic: skip other channels on the same topic.
                let item = file.next_message(&mut reader, |h, data| {
                    let enc = wanted.iter().find(|(id, _)| *id == h.channel_id)?.1;
                    let decoded = match enc {
                        ScanEncoding::Ros1 => ros1::decode_laser_scan(data),
                        ScanEncoding::Cdr => cdr::decode_laser_scan(data),
                    };
                    Some(
                        decoded
                            .map(|(header, mut value)| {
                                let record_time = Stamp::from_nanos(h.log_time as i64);
                                if value.stamp == Stamp::ZERO {
                                    value.stamp = record_time;
                                }
                                BagMessage {
                                    index,
                                    record_time,
                                    header,
                                    value,
                                }
                            })
                            .map_err(|e| IoError::decode(path, topic, index, e)),
                    )
                });
                let item = match item {
                    None => break,
                    Some(Ok(None)) => continue,
                    Some(Ok(Some(m))) => m?,
                    Some(Err(e)) => return Err(e),
                };
                n += 1;
                if f(item).is_break() {
                    break;
                }
            }
        }
    }
    Ok(n)
}

/// A streaming, owning iterator over the scans of one topic of a bag or MCAP file, as returned by
/// [`scans_any`]. A reader thread decodes ahead (a bounded queue of 32 scans); dropping the
/// iterator stops it. The stream ends only when the reader finished the file or reported an
/// error: a reader that died (a panic) ends it with an error, never as a shorter stream.
pub struct ScanStream {
    path: std::path::PathBuf,
    rx: std::sync::mpsc::Receiver<Result<BagMessage<LaserScan>, IoError>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Iterator for ScanStream {
    type Item = Result<BagMessage<LaserScan>, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        if let Ok(m) = self.rx.recv() {
            return Some(m);
        }
        // The queue closed: the reader returned, or panicked.
        let joined = self.thread.take()?.join();
        joined
            .err()
            .map(|p| Err(reader_died(&self.path, p.as_ref())))
    }
}

/// The error for a reader thread that panicked, with the panic message.
fn reader_died(path: &Path, payload: &(dyn std::any::Any + Send)) -> IoError {
    let what = payload
        .downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown cause".into());
    IoError::container(
        path,
        format!("reader stopped part-way ({what}); the messages read so far are incomplete"),
    )
}

impl Drop for ScanStream {
    fn drop(&mut self) {
        // Unblock the reader (its next send fails) and wait for it to close the file.
        let (_tx, rx) = std::sync::mpsc::sync_channel(1);
        drop(std::mem::replace(&mut self.rx, rx));
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Streams the scans of `topic` from a ROS1 bag or an MCAP file (see [`for_each_scan`] for the
/// formats). Errors in opening the file or finding the topic are returned here; errors later in
/// the file come as the last item.
pub fn scans_any(path: impl AsRef<Path>, topic: &str) -> Result<ScanStream, IoError> {
    let path = path.as_ref().to_path_buf();
    let topic = topic.to_string();
    let (tx, rx) = std::sync::mpsc::sync_channel(32);
    let (ready_tx, ready_rx) = std::sync::mpsc::sync_channel::<Result<(), IoError>>(1);
    let thread_path = path.clone();
    let thread = std::thread::Builder::new()
        .name("idtrack-scan-reader".into())
        .spawn(move || {
            let mut ready = Some(ready_tx);
            let r = for_each_scan_inner(
                &thread_path,
                &topic,
                &mut || {
                    if let Some(r) = ready.take() {
                        let _ = r.send(Ok(()));
                    }
                },
                |m| {
                    if tx.send(Ok(m)).is_err() {
                        ControlFlow::Break(())
                    } else {
                        ControlFlow::Continue(())
                    }
                },
            );
            match (r, ready.take()) {
                (Err(e), Some(r)) => {
                    let _ = r.send(Err(e));
                }
                (Err(e), None) => {
                    let _ = tx.send(Err(e));
                }
                (Ok(_), Some(r)) => {
                    let _ = r.send(Ok(()));
                }
                (Ok(_), None) => {}
            }
        })
        .map_err(|e| IoError::os(&path, e))?;
    let mut stream = ScanStream {
        path: path.clone(),
        rx,
        thread: Some(thread),
    };
    match ready_rx.recv() {
        Ok(Ok(())) => Ok(stream),
        Ok(Err(e)) => Err(e),
        Err(_) => Err(match stream.thread.take().map(|t| t.join()) {
            Some(Err(p)) => reader_died(&path, p.as_ref()),
            _ => IoError::container(&path, "scan reader thread stopped"),
        }),
    }
}

/// All scans of `topic` from a ROS1 bag or an MCAP file. See [`for_each_scan`] to stream.
pub fn read_scans_any(path: impl AsRef<Path>, topic: &str) -> Result<Vec<LaserScan>, IoError> {
    let mut out = Vec::new();
    for_each_scan(path, topic, |m| {
        out.push(m.value);
        ControlFlow::Continue(())
    })?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use idtrack_core::Frame;
    use std::collections::BTreeMap;

    fn scan(i: i64) -> LaserScan {
        LaserScan {
            stamp: Stamp::from_nanos(1_700_000_000_000_000_000 + i * 100_000_000),
            frame: Frame::Laser,
            frame_id: String::new(),
            angle_min: -2.0,
            angle_increment: 0.004,
            time_increment: 0.0,
            scan_time: 0.1,
            range_min: 0.1,
            range_max: 20.0,
            ranges: (0..1000)
                .map(|k| {
                    if k == i as usize {
                        f32::NAN
                    } else {
                        k as f32 * 0.01
                    }
                })
                .collect(),
            intensities: vec![],
        }
    }

    /// An MCAP as rosbag2 writes it (ros2msg schema, CDR messages), built with the `mcap` crate.
    #[test]
    fn ros2_cdr_mcap_scans_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("ros2.mcap");
        {
            let f = std::io::BufWriter::new(std::fs::File::create(&p).unwrap());
            let mut w = mcap::Writer::new(f).unwrap();
            let schema = w
                .add_schema(
                    "sensor_msgs/msg/LaserScan",
                    "ros2msg",
                    b"std_msgs/Header header\nfloat32 angle_min\n",
                )
                .unwrap();
            let ch = w
                .add_channel(schema, "/scan", "cdr", &BTreeMap::new())
                .unwrap();
            let other = w
                .add_channel(0, "/chatter", "json", &BTreeMap::new())
                .unwrap();
            // A second, non-scan channel on the same topic must be skipped, not break reading.
            let odd = w.add_channel(0, "/scan", "json", &BTreeMap::new()).unwrap();
            for i in 0..5 {
                let s = scan(i);
                let t = s.stamp.nanos() as u64;
                let hdr = |channel_id| mcap::records::MessageHeader {
                    channel_id,
                    sequence: 0,
                    log_time: t,
                    publish_time: t,
                };
                w.write_to_known_channel(
                    &hdr(ch),
                    &crate::cdr::tests::encode(&s, "base_scan", false),
                )
                .unwrap();
                w.write_to_known_channel(&hdr(other), b"{}").unwrap();
                w.write_to_known_channel(&hdr(odd), b"{}").unwrap();
            }
            w.finish().unwrap();
        }
        assert_eq!(file_kind(&p).unwrap(), FileKind::Mcap);
        let scans = read_scans_any(&p, "/scan").unwrap();
        assert_eq!(scans.len(), 5);
        for (i, s) in scans.iter().enumerate() {
            let want = scan(i as i64);
            assert_eq!(s.stamp, want.stamp);
            assert!(s.ranges[i].is_nan());
            assert_eq!(s.ranges[999], want.ranges[999]);
        }
        let e = read_scans_any(&p, "/chatter").unwrap_err();
        assert!(matches!(e, IoError::WrongType { .. }), "{e}");
        let e = read_scans_any(&p, "/nope").unwrap_err().to_string();
        assert!(
            e.contains("ros2.mcap") && e.contains("/scan [sensor_msgs/msg/LaserScan]"),
            "{e}"
        );
        // Early stop.
        let mut seen = 0;
        let n = for_each_scan(&p, "/scan", |_| {
            seen += 1;
            if seen == 2 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert_eq!((n, seen), (2, 2));
        // The owning stream gives the same scans, and open errors come at once.
        let streamed: Vec<_> = scans_any(&p, "/scan")
            .unwrap()
            .map(|m| m.unwrap().value.stamp)
            .collect();
        assert_eq!(streamed, scans.iter().map(|s| s.stamp).collect::<Vec<_>>());
        assert!(matches!(
            scans_any(&p, "/nope").err().unwrap(),
            IoError::NoSuchTopic { .. }
        ));
        // Dropping a stream early stops its reader.
        let mut st = scans_any(&p, "/scan").unwrap();
        assert!(st.next().unwrap().is_ok());
        drop(st);
    }

    #[test]
    fn unchunked_mcap_is_refused_not_read_as_empty() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("flat.mcap");
        {
            let f = std::io::BufWriter::new(std::fs::File::create(&p).unwrap());
            let mut w = mcap::WriteOptions::new()
                .use_chunks(false)
                .create(f)
                .unwrap();
            let schema = w
                .add_schema("sensor_msgs/LaserScan", "ros1msg", b"")
                .unwrap();
            let ch = w
                .add_channel(schema, "/scan", "ros1", &BTreeMap::new())
                .unwrap();
            let s = scan(0);
            let t = crate::ros1::ros_time(s.stamp).unwrap();
            let hdr = mcap::records::MessageHeader {
                channel_id: ch,
                sequence: 0,
                log_time: 1,
                publish_time: 1,
            };
            w.write_to_known_channel(&hdr, &crate::ros1::encode_laser_scan(&s, 0, t))
                .unwrap();
            w.finish().unwrap();
        }
        let e = read_scans_any(&p, "/scan").unwrap_err().to_string();
        assert!(
            e.contains("flat.mcap") && e.contains("no chunk index"),
            "{e}"
        );
    }
}
