//! MCAP files whose index lies about chunk sizes: each is a clear error naming the file, before
//! any chunk is decompressed (no panic, no huge allocation), whichever reader opens it.

use idtrack_core::{Frame, LaserScan, SensorMessage, Stamp};
use idtrack_io::RunWriterOptions;
use idtrack_io::{read_scans_any, scans_any, ChunkCompression, RunReader, RunWriter};
use std::path::Path;

const FOOTER_LEN: usize = 37;

fn scan(i: i64) -> SensorMessage {
    SensorMessage::Scan(LaserScan {
        stamp: Stamp::from_nanos(1_000_000_000 + i * 100_000_000),
        frame: Frame::Laser,
        frame_id: String::new(),
        angle_min: -1.0,
        angle_increment: 0.01,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.1,
        range_max: 10.0,
        ranges: (0..200).map(|k| (k % 17) as f32 * 0.5).collect(),
        intensities: vec![],
    })
}

/// A small recording of 10 scans in one chunk.
fn recording(path: &Path, compression: ChunkCompression) -> Vec<u8> {
    let opts = RunWriterOptions {
        compression,
        viewer_topics: false,
        ..Default::default()
    };
    let mut w = RunWriter::create_with(path, opts).unwrap();
    for i in 0..10 {
        w.write(&scan(i).into()).unwrap();
    }
    w.finish().unwrap();
    std::fs::read(path).unwrap()
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// Byte offset of the body of the chunk index record of the messages' chunk, and its end. The
/// writer closes a first chunk (schemas and channels) before the metadata record; the messages are
/// in the last one.
fn chunk_index(b: &[u8]) -> (usize, usize) {
    let mut at = u64_at(b, b.len() - FOOTER_LEN + 9) as usize;
    let end = b.len() - FOOTER_LEN;
    let mut found = None;
    while at + 9 <= end {
        let (op, len) = (b[at], u64_at(b, at + 1) as usize);
        if op == 0x08 {
            found = Some((at + 9, at + 9 + len));
        }
        at += 9 + len;
    }
    found.expect("a chunk index")
}

/// Fields of a chunk index body, by offset from its start or its end.
#[derive(Clone, Copy)]
enum Field {
    ChunkStart,
    ChunkLength,
    CompressedSize,
    UncompressedSize,
}

/// Rewrites one field of the chunk index and refreshes the summary CRC, as a crafted file would.
fn patch(b: &mut [u8], field: Field, value: u64) {
    let (body, end) = chunk_index(b);
    let at = match field {
        Field::ChunkStart => body + 16,
        Field::ChunkLength => body + 24,
        Field::CompressedSize => end - 16,
        Field::UncompressedSize => end - 8,
    };
    b[at..at + 8].copy_from_slice(&value.to_le_bytes());
    let n = b.len();
    let summary_start = u64_at(b, n - FOOTER_LEN + 9) as usize;
    let crc = crc32fast::hash(&b[summary_start..n - 12]);
    b[n - 12..n - 8].copy_from_slice(&crc.to_le_bytes());
}

fn field_value(b: &[u8], field: Field) -> u64 {
    let (body, end) = chunk_index(b);
    match field {
        Field::ChunkStart => u64_at(b, body + 16),
        Field::ChunkLength => u64_at(b, body + 24),
        Field::CompressedSize => u64_at(b, end - 16),
        Field::UncompressedSize => u64_at(b, end - 8),
    }
}

/// Every reader refuses the file with an error naming it and containing `want`.
fn refused_by_every_reader(path: &Path, want: &str) {
    let name = path.file_name().unwrap().to_str().unwrap();
    let errors = [
        RunReader::open(path).err().map(|e| e.to_string()),
        read_scans_any(path, "/scan").err().map(|e| e.to_string()),
        scans_any(path, "/scan").err().map(|e| e.to_string()),
    ];
    for e in errors {
        let e = e.unwrap_or_else(|| panic!("{name}: accepted"));
        assert!(e.contains(name) && e.contains(want), "{e}");
    }
}

#[test]
fn chunk_sizes_in_the_index_are_checked_before_reading() {
    let dir = tempfile::tempdir().unwrap();
    let none = recording(&dir.path().join("none.mcap"), ChunkCompression::None);
    let zstd = recording(
        &dir.path().join("zstd.mcap"),
        ChunkCompression::Zstd { level: 1 },
    );
    let lz4 = recording(&dir.path().join("lz4.mcap"), ChunkCompression::Lz4);
    let file_len = none.len() as u64;
    let cases: Vec<(&str, &[u8], Field, u64, &str)> = vec![
        // The `mcap` reader copied an uncompressed chunk into a buffer of the other size: panic.
        (
            "size_mismatch.mcap",
            &none,
            Field::UncompressedSize,
            field_value(&none, Field::CompressedSize) + 7,
            "has size",
        ),
        (
            "zstd_64gib.mcap",
            &zstd,
            Field::UncompressedSize,
            64 << 30,
            "over the limit",
        ),
        (
            "lz4_2gb.mcap",
            &lz4,
            Field::UncompressedSize,
            2_000_000_000,
            "over the limit",
        ),
        (
            "past_end.mcap",
            &none,
            Field::ChunkStart,
            file_len,
            "past the end",
        ),
        (
            "long_chunk.mcap",
            &none,
            Field::ChunkLength,
            u64::MAX,
            "past the end",
        ),
        (
            "compressed_gt_chunk.mcap",
            &zstd,
            Field::CompressedSize,
            1 << 40,
            "larger than the chunk",
        ),
    ];
    for (name, base, field, value, want) in cases {
        let mut b = base.to_vec();
        patch(&mut b, field, value);
        let p = dir.path().join(name);
        std::fs::write(&p, &b).unwrap();
        refused_by_every_reader(&p, want);
    }
    // Unpatched, each reads back in full.
    for (name, b) in [
        ("none.mcap", &none),
        ("zstd.mcap", &zstd),
        ("lz4.mcap", &lz4),
    ] {
        let p = dir.path().join(name);
        assert_eq!(std::fs::read(&p).unwrap(), *b);
        assert_eq!(read_scans_any(&p, "/scan").unwrap().len(), 10, "{name}");
        assert_eq!(scans_any(&p, "/scan").unwrap().count(), 10, "{name}");
    }
}

/// The MCAP specification defines a CRC of 0 as "not computed": such files are read unverified,
/// while a non-zero CRC that does not match is an error.
#[test]
fn zero_crc_means_not_computed_and_a_wrong_crc_is_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let good = recording(&dir.path().join("good.mcap"), ChunkCompression::None);
    let summary_start = u64_at(&good, good.len() - FOOTER_LEN + 9) as usize;
    // DataEnd: opcode, length 4, crc; it ends where the summary starts.
    let data_crc_at = summary_start - 4;
    assert_ne!(&good[data_crc_at..summary_start], &[0; 4]);
    // A flipped range byte in the (uncompressed) chunk.
    let (body, _) = chunk_index(&good);
    let chunk_start = u64_at(&good, body + 16) as usize;
    let flip_at = chunk_start + field_value(&good, Field::ChunkLength) as usize - 20;

    let mut flipped = good.clone();
    flipped[flip_at] ^= 0x40;
    let p = dir.path().join("flipped.mcap");
    std::fs::write(&p, &flipped).unwrap();
    refused_by_every_reader(&p, "CRC mismatch");

    flipped[data_crc_at..summary_start].fill(0);
    let p = dir.path().join("flipped_no_crc.mcap");
    std::fs::write(&p, &flipped).unwrap();
    let scans = read_scans_any(&p, "/scan").unwrap();
    assert_eq!(scans.len(), 10, "read unverified, flipped value and all");

    let mut no_crc = good.clone();
    no_crc[data_crc_at..summary_start].fill(0);
    let n = no_crc.len();
    no_crc[n - 12..n - 8].fill(0);
    let p = dir.path().join("no_crc.mcap");
    std::fs::write(&p, &no_crc).unwrap();
    assert_eq!(RunReader::read_all(&p).unwrap().len(), 10);
}

/// One message that does not decode (an image of an unknown encoding, in a sound file) is
/// skipped and counted, with an error naming the file and topic; the rest is read.
#[test]
fn an_undecodable_message_is_skipped_and_counted() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("one_bad_image.mcap");
    let opts = RunWriterOptions {
        compression: ChunkCompression::None,
        viewer_topics: false,
        ..Default::default()
    };
    let mut w = RunWriter::create_with(&p, opts).unwrap();
    for i in 0..10 {
        w.write(&scan(i).into()).unwrap();
        if i == 5 {
            let mut img = idtrack_core::RgbImage::new(Stamp::from_nanos(1_500_000_001), 4, 2);
            img.data.fill(7);
            w.write(&SensorMessage::Rgb(img).into()).unwrap();
        }
    }
    w.finish().unwrap();
    let mut b = std::fs::read(&p).unwrap();
    // The image's encoding field, `rgb8`, becomes one no reader knows; the data CRC is cleared
    // (0: not computed) so that the file itself stays sound.
    let at = b
        .windows(4)
        .position(|w| w == b"rgb8")
        .expect("the encoding field");
    b[at..at + 4].copy_from_slice(b"xyz8");
    let summary_start = u64_at(&b, b.len() - FOOTER_LEN + 9) as usize;
    b[summary_start - 4..summary_start].fill(0);
    std::fs::write(&p, &b).unwrap();
    let mut scans = 0;
    let read = idtrack_io::for_each_message(&p, &[], |m| -> Result<(), idtrack_io::IoError> {
        if matches!(m, idtrack_core::RunMessage::Sensor(SensorMessage::Scan(_))) {
            scans += 1;
        }
        Ok(())
    })
    .unwrap();
    assert_eq!((scans, read.skipped), (10, 1));
    let e = read.first_skipped.unwrap();
    assert!(
        e.contains("one_bad_image.mcap") && e.contains("image_raw") && e.contains("xyz8"),
        "{e}"
    );
}

/// A summary record whose length runs past the file (found by `idtrack-fuzz`: a 9 KB file made
/// the `mcap` crate reserve gigabytes) is refused before the summary is parsed.
#[test]
fn a_summary_record_longer_than_the_file_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("long_record.mcap");
    let mut b = recording(&path, ChunkCompression::Lz4);
    let summary = u64_at(&b, b.len() - FOOTER_LEN + 9) as usize;
    b[summary + 1..summary + 9].copy_from_slice(&(u64::MAX - 7).to_le_bytes());
    std::fs::write(&path, &b).unwrap();
    refused_by_every_reader(&path, "corrupt MCAP summary: record at byte");
}

/// Records of a byte range as (offset, opcode, body length).
fn records(b: &[u8], mut at: usize, end: usize) -> Vec<(usize, u8, usize)> {
    let mut out = vec![];
    while at + 9 <= end {
        let len = u64_at(b, at + 1) as usize;
        out.push((at, b[at], len));
        at += 9 + len;
    }
    out
}

/// Found by `idtrack-fuzz`: a footer pointing the summary at a chunk (a 3 KB file made the
/// `mcap` crate decompress it to its declared 3 GB), and a summary field longer than its record;
/// both are refused before the summary is parsed.
#[test]
fn a_chunk_in_the_summary_or_a_field_past_its_record_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("chunk_in_summary.mcap");
    let good = recording(&path, ChunkCompression::Lz4);
    let footer = good.len() - FOOTER_LEN;
    let (chunk, _, _) = records(&good, 8, footer)
        .into_iter()
        .find(|r| r.1 == 0x06)
        .expect("a chunk");
    let mut b = good.clone();
    b[footer + 9..footer + 17].copy_from_slice(&(chunk as u64).to_le_bytes());
    b[footer + 25..footer + 29].fill(0); // summary CRC 0: not computed
    std::fs::write(&path, &b).unwrap();
    refused_by_every_reader(&path, "opcode 0x06, which has no place in a summary");

    let path = dir.path().join("long_field.mcap");
    let mut b = good.clone();
    let summary = u64_at(&b, footer + 9) as usize;
    let (schema, _, _) = records(&b, summary, footer)
        .into_iter()
        .find(|r| r.1 == 0x03)
        .expect("a schema in the summary");
    // Schema: opcode, length, id (u16), then the name's u32 length.
    b[schema + 11..schema + 15].copy_from_slice(&0xffff_0000u32.to_le_bytes());
    std::fs::write(&path, &b).unwrap();
    refused_by_every_reader(&path, "field `schema.name` runs past its record");
}
