//! A memory-mapped, indexed MCAP file: opening with its checks, and message iteration, shared by
//! the run reader and the scan readers.

use crate::bag::TopicInfo;
use crate::error::IoError;
use crate::limits::MAX_CHUNK_BYTES;
use mcap::sans_io::indexed_reader::{IndexedReadEvent, IndexedReader, IndexedReaderOptions};
use std::fs::File;
use std::path::{Path, PathBuf};

/// Footer record plus end magic: opcode, length, summary_start, summary_offset_start,
/// summary_crc, magic.
pub(crate) const FOOTER_LEN: usize = 1 + 8 + 8 + 8 + 4 + 8;

/// Checks the data-section and summary CRCs (when the writer stored them): the indexed reader does
/// not, and a flipped bit in a chunk would otherwise come back as silently wrong data. One pass
/// of crc32 over the file, far faster than decompressing it.
///
/// A CRC field of 0 is accepted without a check: the MCAP specification defines 0 as "CRC not
/// computed" (writers may skip it for speed), so such a file is read unverified, as every MCAP
/// reader does. Files this crate writes always carry both CRCs.
fn verify_crcs(map: &[u8]) -> Result<(), String> {
    let len = map.len();
    if len < FOOTER_LEN + 8 {
        return Err("truncated MCAP file: too short for a footer".into());
    }
    let footer = &map[len - FOOTER_LEN..];
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap());
    let summary_crc = u32::from_le_bytes(footer[25..29].try_into().unwrap());
    if summary_start > (len - FOOTER_LEN) as u64 {
        return Err("corrupt MCAP footer: summary start past the end".into());
    }
    let summary_start = summary_start as usize;
    if summary_start != 0
        && summary_crc != 0
        && crc32fast::hash(&map[summary_start..len - FOOTER_LEN + 25]) != summary_crc
    {
        return Err("corrupt MCAP file: summary section CRC mismatch".into());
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

/// Checks that every record of the summary section fits in it before the `mcap` crate reads
/// it: its reader reserves a record's declared length up front, so one crafted length in a
/// 9 KB file made it allocate gigabytes (found by `idtrack-fuzz`).
fn check_summary_records(map: &[u8]) -> Result<(), String> {
    let len = map.len();
    if len < FOOTER_LEN + 8 || !map.ends_with(mcap::MAGIC) {
        return Err(
            "truncated or corrupt MCAP file (was the recording finished?): no footer at the end"
                .into(),
        );
    }
    let footer = &map[len - FOOTER_LEN..];
    let summary_start = u64::from_le_bytes(footer[9..17].try_into().unwrap());
    let end = (len - FOOTER_LEN) as u64;
    if summary_start == 0 {
        return Ok(());
    }
    if summary_start > end {
        return Err("corrupt MCAP footer: summary start past the end".into());
    }
    let mut at = summary_start;
    while at < end {
        if end - at < 9 {
            return Err(format!(
                "corrupt MCAP summary: a record header cut off at byte {at}"
            ));
        }
        let i = at as usize;
        let rec_len = u64::from_le_bytes(map[i + 1..i + 9].try_into().unwrap());
        if rec_len > end - at - 9 || rec_len > MAX_CHUNK_BYTES {
            return Err(format!(
                "corrupt MCAP summary: record at byte {at} declares {rec_len} bytes, {} are left",
                end - at - 9
            ));
        }
        // The summary holds only these (MCAP specification); a chunk here would be decompressed
        // to whatever size it declares.
        const SUMMARY_OPCODES: [u8; 7] = [0x03, 0x04, 0x08, 0x0A, 0x0B, 0x0D, 0x0E];
        if !SUMMARY_OPCODES.contains(&map[i]) {
            return Err(format!(
                "corrupt MCAP summary: record at byte {at} has opcode {:#04x}, which has no place in a summary",
                map[i]
            ));
        }
        let body = &map[i + 9..i + 9 + rec_len as usize];
        check_record_fields(map[i], body).map_err(|f| {
            format!("corrupt MCAP summary: record at byte {at}: field `{f}` runs past its record")
        })?;
        at += 9 + rec_len;
    }
    Ok(())
}

/// Walks the length-prefixed fields of a summary record (MCAP specification: Schema, Channel,
/// Chunk Index, Attachment Index, Statistics, Metadata Index) and checks that each lies inside
/// the record: the `mcap` crate reserves a field's declared length before reading it (a 3 KB
/// file made it reserve 3.3 GB; found by `idtrack-fuzz`). Returns the first field that does not
/// fit. Other records have no length prefix or are not in a summary.
fn check_record_fields(opcode: u8, body: &[u8]) -> Result<(), &'static str> {
    struct Fields<'a> {
        b: &'a [u8],
        at: usize,
    }
    impl Fields<'_> {
        fn skip(&mut self, n: usize, name: &'static str) -> Result<(), &'static str> {
            if self.b.len() - self.at < n {
                return Err(name);
            }
            self.at += n;
            Ok(())
        }
        fn prefixed(&mut self, name: &'static str) -> Result<(usize, usize), &'static str> {
            if self.b.len() - self.at < 4 {
                return Err(name);
            }
            let n = u32::from_le_bytes(self.b[self.at..self.at + 4].try_into().unwrap()) as usize;
            self.at += 4;
            let start = self.at;
            self.skip(n, name)?;
            Ok((start, start + n))
        }
        /// A map of strings to strings, every key and value checked.
        fn string_map(&mut self, name: &'static str) -> Result<(), &'static str> {
            let (start, end) = self.prefixed(name)?;
            let mut m = Fields {
                b: &self.b[start..end],
                at: 0,
            };
            while m.at < m.b.len() {
                m.prefixed(name)?;
                m.prefixed(name)?;
            }
            Ok(())
        }
    }
    let mut f = Fields { b: body, at: 0 };
    match opcode {
        // Schema: id, name, encoding, data.
        0x03 => {
            f.skip(2, "schema.id")?;
            f.prefixed("schema.name")?;
            f.prefixed("schema.encoding")?;
            f.prefixed("schema.data")?;
        }
        // Channel: id, schema id, topic, message encoding, metadata.
        0x04 => {
            f.skip(4, "channel.id")?;
            f.prefixed("channel.topic")?;
            f.prefixed("channel.message_encoding")?;
            f.string_map("channel.metadata")?;
        }
        // Chunk Index: times, offset, length, message index offsets, index length,
        // compression, sizes.
        0x08 => {
            f.skip(32, "chunk_index.offsets")?;
            f.prefixed("chunk_index.message_index_offsets")?;
            f.skip(8, "chunk_index.message_index_length")?;
            f.prefixed("chunk_index.compression")?;
            f.skip(16, "chunk_index.sizes")?;
        }
        // Attachment Index: offset, length, times, data size, name, media type.
        0x0A => {
            f.skip(40, "attachment_index.offsets")?;
            f.prefixed("attachment_index.name")?;
            f.prefixed("attachment_index.media_type")?;
        }
        // Statistics: counts and times, then the per-channel message counts.
        0x0B => {
            f.skip(8 + 2 + 4 * 4 + 16, "statistics.counts")?;
            f.prefixed("statistics.channel_message_counts")?;
        }
        // Metadata Index: offset, length, name.
        0x0D => {
            f.skip(16, "metadata_index.offset")?;
            f.prefixed("metadata_index.name")?;
        }
        _ => {}
    }
    Ok(())
}

/// Checks every chunk index against the file and the decompression budget before any chunk is
/// read: the `mcap` reader trusts these sizes (it allocates the declared uncompressed size, and
/// panics on an uncompressed chunk whose two sizes differ).
fn check_chunk_indexes(summary: &mcap::Summary, file_len: u64) -> Result<(), String> {
    for (i, c) in summary.chunk_indexes.iter().enumerate() {
        let at = c.chunk_start_offset;
        let end = at.checked_add(c.chunk_length);
        if end.is_none_or(|e| e > file_len) {
            return Err(format!(
                "corrupt MCAP index: chunk {i} at byte {at} (+{}) runs past the end of the {file_len}-byte file",
                c.chunk_length
            ));
        }
        if c.compressed_size > c.chunk_length {
            return Err(format!(
                "corrupt MCAP index: chunk {i} at byte {at}: compressed size {} is larger than the chunk record ({} bytes)",
                c.compressed_size, c.chunk_length
            ));
        }
        if c.uncompressed_size > MAX_CHUNK_BYTES {
            return Err(format!(
                "chunk {i} at byte {at} declares {} bytes uncompressed, over the limit of {MAX_CHUNK_BYTES}",
                c.uncompressed_size
            ));
        }
        match c.compression.as_str() {
            "" if c.uncompressed_size != c.compressed_size => {
                return Err(format!(
                    "corrupt MCAP index: uncompressed chunk {i} at byte {at} has size {} but {} bytes of data",
                    c.uncompressed_size, c.compressed_size
                ));
            }
            "" | "zstd" | "lz4" => {}
            other => {
                return Err(format!(
                    "chunk {i} at byte {at}: unsupported compression `{other}` (zstd, lz4 or none)"
                ))
            }
        }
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
        check_summary_records(&map).map_err(|m| IoError::container(path, m))?;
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
        check_chunk_indexes(&summary, map.len() as u64).map_err(|m| IoError::container(path, m))?;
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

    /// Whether the file was written by `RunWriter` (has our metadata record).
    pub(crate) fn is_idtrack_run(&self) -> bool {
        self.summary
            .metadata_indexes
            .iter()
            .any(|m| m.name == crate::run::METADATA_NAME)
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
        let mut opts =
            IndexedReaderOptions::new().with_record_length_limit(MAX_CHUNK_BYTES as usize);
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
