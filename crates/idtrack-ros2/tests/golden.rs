//! The CDR our messages go out and come in as, against bytes Cyclone DDS's Python binding
//! encodes for the same messages (tests/golden/*.cdr, made by `scripts/ros2_golden.py`, whose
//! messages these must equal). Encoding and decoding go through RustDDS's own CDR adapters, the
//! ones the node's publisher and subscription use.

use idtrack_ros2::msg::{Header, LaserScan, People, Person, Point, Time};
use ros2_client::dds::rustdds::no_key::{DeserializerAdapter, SerializerAdapter};
use ros2_client::dds::rustdds::{
    CDRDeserializerAdapter, CDRSerializerAdapter, RepresentationIdentifier,
};
use serde::{de::DeserializeOwned, Serialize};

fn golden(name: &str) -> Vec<u8> {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/golden")
        .join(name);
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The payload as it goes on the wire: the 4-byte encapsulation header, then the CDR.
fn encode<T: Serialize>(msg: &T) -> Vec<u8> {
    let id = <CDRSerializerAdapter<T> as SerializerAdapter<T>>::output_encoding();
    let body = <CDRSerializerAdapter<T> as SerializerAdapter<T>>::to_bytes(msg).unwrap();
    let mut out = id.to_bytes().to_vec();
    out.extend_from_slice(&[0, 0]);
    out.extend_from_slice(&body);
    out
}

fn decode<T: DeserializeOwned + 'static>(bytes: &[u8]) -> T {
    let id = RepresentationIdentifier::from_bytes(&bytes[..2]).unwrap();
    <CDRDeserializerAdapter<T> as DeserializerAdapter<T>>::from_bytes(&bytes[4..], id).unwrap()
}

fn check<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug + 'static>(
    file: &str,
    msg: &T,
) {
    let want = golden(file);
    assert_eq!(&want[..2], &[0, 1], "{file}: Cyclone wrote CDR_LE (XCDR1)");
    assert_eq!(encode(msg), want, "{file}: our bytes differ from Cyclone's");
    assert_eq!(
        &decode::<T>(&want),
        msg,
        "{file}: Cyclone's bytes decode to another message"
    );
}

#[test]
fn laser_scan_bytes_equal_cyclone_dds() {
    let scan = LaserScan {
        header: Header {
            stamp: Time {
                sec: 1_700_000_000,
                nanosec: 123_456_789,
            },
            frame_id: "base_laser".into(),
        },
        angle_min: -1.5,
        angle_max: 1.5,
        angle_increment: 0.75,
        time_increment: 0.0009765625,
        scan_time: 0.125,
        range_min: 0.0625,
        range_max: 20.0,
        ranges: vec![1.0, 2.5, f32::INFINITY, 0.0, 7.25],
        intensities: vec![],
    };
    check("laser_scan.cdr", &scan);
}

#[test]
fn people_bytes_equal_cyclone_dds() {
    let people = People {
        header: Header {
            stamp: Time {
                sec: -2,
                nanosec: 5,
            },
            frame_id: "odom".into(),
        },
        people: vec![
            Person {
                name: "alice".into(),
                position: Point {
                    x: 1.25,
                    y: -0.5,
                    z: 0.0,
                },
                velocity: Point {
                    x: 0.3,
                    y: 0.0,
                    z: 0.0,
                },
                reliability: 0.875,
                tagnames: vec!["track_id".into(), "name_confidence".into()],
                tags: vec!["7".into(), "0.9".into()],
            },
            Person {
                name: String::new(),
                position: Point {
                    x: 3.0,
                    y: 2.0,
                    z: 1.0,
                },
                velocity: Point::default(),
                reliability: 1.0,
                tagnames: vec![],
                tags: vec![],
            },
        ],
    };
    check("people.cdr", &people);
    check("people_empty.cdr", &People::default());
}

#[test]
fn truncated_bytes_are_an_error_not_a_panic() {
    let want = golden("laser_scan.cdr");
    for n in [4, 8, 20, want.len() - 1] {
        let id = RepresentationIdentifier::from_bytes(&want[..2]).unwrap();
        let r = <CDRDeserializerAdapter<LaserScan> as DeserializerAdapter<LaserScan>>::from_bytes(
            &want[4..n],
            id,
        );
        assert!(r.is_err(), "{n} bytes decoded");
    }
}
