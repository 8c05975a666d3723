//! The CDR our messages go out and come in as, against bytes Cyclone DDS's Python binding
//! encodes for the same messages (tests/golden/*.cdr, made by `scripts/ros2_golden.py`, whose
//! messages these must equal). Encoding and decoding go through RustDDS's own CDR adapters, the
//! ones the node's publisher and subscription use.

use idtrack_core::DepthData;
use idtrack_ros2::msg::{
    Bytes, CameraInfo, DiagnosticArray, DiagnosticStatus, Header, Image, KeyValue, LaserScan,
    Odometry, People, Person, Point, Pose, PoseWithCovariance, Quaternion, RegionOfInterest,
    TfMessage, Time, Transform, TransformStamped, Twist, TwistWithCovariance, Vector3,
};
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

/// 36 distinct values, row-major (`0.5 * k` at row `k / 6`, column `k % 6`), negated for the
/// twist's: a transposed or padded covariance shows.
fn covariance(sign: f64) -> [[f64; 6]; 6] {
    std::array::from_fn(|r| std::array::from_fn(|c| sign * 0.5 * (6 * r + c) as f64))
}

fn header(sec: i32, nanosec: u32, frame_id: &str) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: frame_id.into(),
    }
}

#[test]
fn odometry_bytes_equal_cyclone_dds_with_nested_covariance_arrays() {
    let odom = Odometry {
        header: header(1_700_000_001, 250_000_000, "odom"),
        child_frame_id: "base_link".into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: Point {
                    x: 1.5,
                    y: -2.25,
                    z: 0.0,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.6,
                    w: 0.8,
                },
            },
            covariance: covariance(1.0),
        },
        twist: TwistWithCovariance {
            twist: Twist {
                linear: Vector3 {
                    x: 0.5,
                    y: 0.0,
                    z: 0.0,
                },
                angular: Vector3 {
                    x: 0.0,
                    y: 0.0,
                    z: -0.125,
                },
            },
            covariance: covariance(-1.0),
        },
    };
    check("odometry.cdr", &odom);
    // `float64[36]` is 288 bytes with no length: header (4 + 8 + 9 + 14 bytes, padded to 40),
    // pose 56, covariance 288, twist 48, covariance 288.
    assert_eq!(golden("odometry.cdr").len(), 4 + 40 + 56 + 288 + 48 + 288);
}

#[test]
fn tf_message_bytes_equal_cyclone_dds() {
    let stamped = |h: Header, child: &str, t: [f64; 3], q: [f64; 4]| TransformStamped {
        header: h,
        child_frame_id: child.into(),
        transform: Transform {
            translation: Vector3 {
                x: t[0],
                y: t[1],
                z: t[2],
            },
            rotation: Quaternion {
                x: q[0],
                y: q[1],
                z: q[2],
                w: q[3],
            },
        },
    };
    let m = TfMessage {
        transforms: vec![
            stamped(
                header(0, 0, "base_link"),
                "laser",
                [0.25, 0.0, 0.375],
                [0.0, 0.0, 0.0, 1.0],
            ),
            stamped(
                header(7, 9, "odom"),
                "base_footprint",
                [-1.0, 2.0, 0.0],
                [0.0, 0.0, -0.6, 0.8],
            ),
        ],
    };
    check("tf_message.cdr", &m);
    check("tf_message_empty.cdr", &TfMessage::default());
}

#[test]
fn diagnostics_bytes_equal_cyclone_dds() {
    let kv = |k: &str, v: &str| KeyValue {
        key: k.into(),
        value: v.into(),
    };
    let m = DiagnosticArray {
        header: header(12, 3, ""),
        status: vec![DiagnosticStatus {
            level: DiagnosticStatus::WARN,
            name: "idtrack: tracker".into(),
            message: "2 scans skipped".into(),
            hardware_id: String::new(),
            values: vec![kv("scans received", "10"), kv("scans skipped", "2")],
        }],
    };
    check("diagnostics.cdr", &m);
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

/// The REP 155 person topics and the RViz markers.
mod person_outputs {
    use super::{check, golden, header};
    use idtrack_ros2::msg::{
        BoolMsg, ColorRgba, CompressedImage, Duration, Float32Msg, IdsList, Marker, MarkerArray,
        MeshFile, Point, Pose, Quaternion, StringMsg, UvCoordinate, Vector3,
    };

    #[test]
    fn ids_list_and_std_msgs_bytes_equal_cyclone_dds() {
        let ids = IdsList {
            header: header(21, 500_000_000, "odom"),
            ids: vec!["alice".into(), "track_12".into(), String::new()],
        };
        check("ids_list.cdr", &ids);
        check("ids_list_empty.cdr", &IdsList::default());
        check("bool.cdr", &BoolMsg { data: true });
        check(
            "string.cdr",
            &StringMsg {
                data: "alice".into(),
            },
        );
        check("float32.cdr", &Float32Msg { data: 0.625 });
    }

    #[test]
    fn marker_array_bytes_equal_cyclone_dds_in_the_ros2_layout() {
        let full = Marker {
            header: header(3, 7, "odom"),
            ns: "idtrack".into(),
            id: -5,
            kind: Marker::CYLINDER,
            action: Marker::ADD,
            pose: Pose {
                position: Point {
                    x: 1.5,
                    y: -2.0,
                    z: 0.875,
                },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.6,
                    w: 0.8,
                },
            },
            scale: Vector3 {
                x: 0.5,
                y: 0.5,
                z: 1.75,
            },
            color: ColorRgba {
                r: 0.25,
                g: 0.5,
                b: 0.75,
                a: 1.0,
            },
            lifetime: Duration {
                sec: 2,
                nanosec: 250_000_000,
            },
            frame_locked: true,
            points: vec![Point {
                x: 1.0,
                y: 2.0,
                z: 3.0,
            }],
            colors: vec![ColorRgba {
                r: 1.0,
                g: 0.0,
                b: 0.0,
                a: 0.5,
            }],
            texture_resource: "embedded://t".into(),
            texture: CompressedImage {
                header: header(1, 2, "cam"),
                format: "png".into(),
                data: vec![1, 2, 3],
            },
            uv_coordinates: vec![UvCoordinate { u: 0.25, v: 0.75 }],
            text: "alice 0.90".into(),
            mesh_resource: "m".into(),
            mesh_file: MeshFile {
                filename: "a.stl".into(),
                data: vec![9],
            },
            mesh_use_embedded_materials: true,
        };
        let empty = Marker {
            header: header(3, 7, "odom"),
            ns: "idtrack_label".into(),
            id: 4,
            kind: Marker::TEXT_VIEW_FACING,
            action: Marker::DELETE,
            ..Default::default()
        };
        check(
            "marker_array.cdr",
            &MarkerArray {
                markers: vec![full, empty],
            },
        );
        check("marker_array_empty.cdr", &MarkerArray::default());
        assert_eq!(golden("marker_array_empty.cdr").len(), 8);
    }
}

#[test]
fn twist_and_string_bytes_equal_cyclone_dds() {
    let twist = idtrack_ros2::follow_out::twist_message(idtrack_core::Twist {
        linear: 0.75,
        angular: -0.5,
    });
    check("twist.cdr", &twist);
    check(
        "string_json.cdr",
        &idtrack_ros2::msg::StringMsg {
            data: r#"{"state":"following"}"#.into(),
        },
    );
    check("string_empty.cdr", &idtrack_ros2::msg::StringMsg::default());
}

fn optical_header(sec: i32, nanosec: u32) -> Header {
    Header {
        stamp: Time { sec, nanosec },
        frame_id: "camera_color_optical_frame".into(),
    }
}

#[test]
fn image_bytes_equal_cyclone_dds_and_convert_without_the_row_padding() {
    let img = Image {
        header: optical_header(5, 250_000_000),
        height: 2,
        width: 3,
        encoding: "bgr8".into(),
        is_bigendian: 0,
        step: 12,
        data: Bytes((0..24).collect()),
    };
    check("image.cdr", &img);
    // bgr8 to RGB, the 3 padding bytes of each row dropped.
    let rgb = img.to_rgb("/c", 100).unwrap();
    assert_eq!(
        (rgb.width, rgb.height, rgb.stamp.nanos()),
        (3, 2, 5_250_000_000)
    );
    assert_eq!(
        rgb.data,
        [2, 1, 0, 5, 4, 3, 8, 7, 6, 14, 13, 12, 17, 16, 15, 20, 19, 18]
    );

    let depth = Image {
        header: optical_header(5, 250_000_000),
        height: 1,
        width: 2,
        encoding: "16UC1".into(),
        is_bigendian: 1,
        step: 4,
        data: Bytes(vec![3, 232, 0, 0]),
    };
    check("image_depth.cdr", &depth);
    let d = depth.to_depth("/d", 100).unwrap();
    assert_eq!(d.data, DepthData::U16Mm(vec![1000, 0]));
    assert_eq!(
        (d.metres(0, 0), d.metres(1, 0)),
        (Some(1.0), None),
        "0 is no return"
    );
}

#[test]
fn camera_info_bytes_equal_cyclone_dds() {
    let info = CameraInfo {
        header: optical_header(5, 0),
        height: 480,
        width: 640,
        distortion_model: "plumb_bob".into(),
        d: vec![0.125, -0.25, 0.0, 0.0, 0.5],
        k: [615.5, 0.0, 319.5, 0.0, 616.25, 239.5, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [
            615.5, 0.0, 319.5, 0.0, 0.0, 616.25, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0,
        ],
        binning_x: 0,
        binning_y: 0,
        roi: RegionOfInterest {
            x_offset: 1,
            y_offset: 2,
            height: 3,
            width: 4,
            do_rectify: true,
        },
    };
    check("camera_info.cdr", &info);
    let k = info.to_intrinsics("/i").unwrap();
    assert_eq!(
        (k.width, k.height, k.fx, k.fy, k.cx, k.cy),
        (640, 480, 615.5, 616.25, 319.5, 239.5)
    );
}

#[test]
fn an_image_whose_length_prefix_lies_does_not_decode() {
    // The golden image with its data length claiming 1 GB: an error, not an allocation.
    let mut bytes = golden("image.cdr");
    let at = bytes.len() - 24 - 4;
    assert_eq!(&bytes[at..at + 4], &24u32.to_le_bytes());
    bytes[at..at + 4].copy_from_slice(&(1u32 << 30).to_le_bytes());
    let id = RepresentationIdentifier::from_bytes(&bytes[..2]).unwrap();
    let r =
        <CDRDeserializerAdapter<Image> as DeserializerAdapter<Image>>::from_bytes(&bytes[4..], id);
    assert!(r.is_err());
}
