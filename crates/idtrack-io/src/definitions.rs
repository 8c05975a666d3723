//! Message definitions as recorders store them: ROS1's `gendeps --cat` text (bag connection
//! records, MCAP `ros1msg` schemas) with the ROS1 MD5 sums computed from it, and ROS 2's
//! concatenated `.msg` text (MCAP `ros2msg` schemas, as rosbag2 writes them). Comments and
//! constants are left out: none of these types has a constant, and comments do not change the
//! MD5 sum.

/// The separator ROS1 puts between a message definition and each dependency.
pub(crate) const DEP_SEP: &str =
    "================================================================================\n";

const HEADER_MSG: &str = "uint32 seq\ntime stamp\nstring frame_id\n";
const VECTOR3_MSG: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const POINT_MSG: &str = "float64 x\nfloat64 y\nfloat64 z\n";
const QUATERNION_MSG: &str = "float64 x\nfloat64 y\nfloat64 z\nfloat64 w\n";
const POSE_MSG: &str = "Point position\nQuaternion orientation\n";
const TWIST_MSG: &str = "Vector3 linear\nVector3 angular\n";

pub(crate) fn with_deps(main: &str, deps: &[(&str, &str)]) -> String {
    let mut s = main.to_string();
    for (name, def) in deps {
        s.push_str(DEP_SEP);
        s.push_str("MSG: ");
        s.push_str(name);
        s.push('\n');
        s.push_str(def);
    }
    s
}

/// `sensor_msgs/LaserScan` definition with dependencies.
pub fn laser_scan_definition() -> String {
    with_deps(
        "Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
         float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n\
         float32[] ranges\nfloat32[] intensities\n",
        &[("std_msgs/Header", HEADER_MSG)],
    )
}

/// `sensor_msgs/Image` definition with dependencies.
pub fn image_definition() -> String {
    with_deps(
        "Header header\nuint32 height\nuint32 width\nstring encoding\nuint8 is_bigendian\n\
         uint32 step\nuint8[] data\n",
        &[("std_msgs/Header", HEADER_MSG)],
    )
}

/// `sensor_msgs/CameraInfo` definition with dependencies.
pub fn camera_info_definition() -> String {
    with_deps(
        "Header header\nuint32 height\nuint32 width\nstring distortion_model\nfloat64[] D\n\
         float64[9] K\nfloat64[9] R\nfloat64[12] P\nuint32 binning_x\nuint32 binning_y\n\
         RegionOfInterest roi\n",
        &[
            ("std_msgs/Header", HEADER_MSG),
            (
                "sensor_msgs/RegionOfInterest",
                "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
            ),
        ],
    )
}

/// `geometry_msgs/Twist` definition with dependencies.
pub fn twist_definition() -> String {
    with_deps(TWIST_MSG, &[("geometry_msgs/Vector3", VECTOR3_MSG)])
}

/// `tf2_msgs/TFMessage` definition with dependencies.
pub fn tf_message_definition() -> String {
    with_deps(
        "geometry_msgs/TransformStamped[] transforms\n",
        &[
            (
                "geometry_msgs/TransformStamped",
                "Header header\nstring child_frame_id\nTransform transform\n",
            ),
            ("std_msgs/Header", HEADER_MSG),
            (
                "geometry_msgs/Transform",
                "Vector3 translation\nQuaternion rotation\n",
            ),
            ("geometry_msgs/Vector3", VECTOR3_MSG),
            ("geometry_msgs/Quaternion", QUATERNION_MSG),
        ],
    )
}

/// What `nav_msgs/Odometry` needs besides the header (the same in ROS1 and ROS 2).
const ODOMETRY_DEPS: [(&str, &str); 7] = [
    (
        "geometry_msgs/PoseWithCovariance",
        "Pose pose\nfloat64[36] covariance\n",
    ),
    ("geometry_msgs/Pose", POSE_MSG),
    ("geometry_msgs/Point", POINT_MSG),
    ("geometry_msgs/Quaternion", QUATERNION_MSG),
    (
        "geometry_msgs/TwistWithCovariance",
        "Twist twist\nfloat64[36] covariance\n",
    ),
    ("geometry_msgs/Twist", TWIST_MSG),
    ("geometry_msgs/Vector3", VECTOR3_MSG),
];

/// `nav_msgs/Odometry` definition with dependencies.
pub fn odometry_definition() -> String {
    with_deps(
        "Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n\
         geometry_msgs/TwistWithCovariance twist\n",
        &[&[("std_msgs/Header", HEADER_MSG)][..], &ODOMETRY_DEPS].concat(),
    )
}

/// `std_msgs/String` definition.
pub fn string_definition() -> String {
    "string data\n".to_string()
}

const HEADER2_MSG: &str = "builtin_interfaces/Time stamp\nstring frame_id\n";
const TIME2_MSG: &str = "int32 sec\nuint32 nanosec\n";
/// ROS 2's `std_msgs/Header` and what it needs.
const HEADER2_DEPS: [(&str, &str); 2] = [
    ("std_msgs/Header", HEADER2_MSG),
    ("builtin_interfaces/Time", TIME2_MSG),
];

fn ros2_with_header(main: &str, more: &[(&str, &str)]) -> String {
    let deps: Vec<(&str, &str)> = HEADER2_DEPS.iter().chain(more).copied().collect();
    with_deps(main, &deps)
}

/// The ROS 2 name (`pkg/msg/Type`) and `ros2msg` definition of a type, by its ROS1 name, for the
/// types idtrack exports.
pub fn ros2_definition(ros1_type: &str) -> Option<(String, String)> {
    let def = match ros1_type {
        "sensor_msgs/LaserScan" => ros2_with_header(
            "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n\
             float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n\
             float32[] ranges\nfloat32[] intensities\n",
            &[],
        ),
        "sensor_msgs/Image" => ros2_with_header(
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring encoding\n\
             uint8 is_bigendian\nuint32 step\nuint8[] data\n",
            &[],
        ),
        "sensor_msgs/CameraInfo" => ros2_with_header(
            "std_msgs/Header header\nuint32 height\nuint32 width\nstring distortion_model\n\
             float64[] d\nfloat64[9] k\nfloat64[9] r\nfloat64[12] p\nuint32 binning_x\n\
             uint32 binning_y\nRegionOfInterest roi\n",
            &[(
                "sensor_msgs/RegionOfInterest",
                "uint32 x_offset\nuint32 y_offset\nuint32 height\nuint32 width\nbool do_rectify\n",
            )],
        ),
        "nav_msgs/Odometry" => ros2_with_header(
            "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n\
             geometry_msgs/TwistWithCovariance twist\n",
            &ODOMETRY_DEPS,
        ),
        "tf2_msgs/TFMessage" => with_deps(
            "geometry_msgs/TransformStamped[] transforms\n",
            &[
                (
                    "geometry_msgs/TransformStamped",
                    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
                ),
                HEADER2_DEPS[0],
                HEADER2_DEPS[1],
                (
                    "geometry_msgs/Transform",
                    "Vector3 translation\nQuaternion rotation\n",
                ),
                ("geometry_msgs/Vector3", VECTOR3_MSG),
                ("geometry_msgs/Quaternion", QUATERNION_MSG),
            ],
        ),
        "std_msgs/String" => string_definition(),
        _ => return None,
    };
    Some((ros1_type.replacen('/', "/msg/", 1), def))
}

const BUILTIN: [&str; 16] = [
    "bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64",
    "uint64", "float32", "float64", "string", "time", "duration",
];

/// The ROS1 MD5 sum of `ty` (e.g. `sensor_msgs/LaserScan`) from its `gendeps --cat`
/// definition, as genmsg computes it: each field line `type name`, with a message type replaced
/// by that type's MD5 sum (arrays too, without their brackets), joined by newlines. `None` when a
/// type the definition uses is not in it.
pub fn ros1_md5(ty: &str, definition: &str) -> Option<String> {
    let mut blocks: Vec<(&str, &str)> = Vec::new();
    for (i, part) in definition.split(DEP_SEP).enumerate() {
        if i == 0 {
            blocks.push((ty, part));
        } else {
            let (first, rest) = part.split_once('\n')?;
            blocks.push((first.strip_prefix("MSG: ")?.trim(), rest));
        }
    }
    md5_of(ty, &blocks, 0)
}

fn md5_of(ty: &str, blocks: &[(&str, &str)], depth: usize) -> Option<String> {
    if depth > 32 {
        return None;
    }
    let text = blocks.iter().find(|(n, _)| *n == ty)?.1;
    let package = ty.split_once('/').map_or("", |(p, _)| p);
    let mut lines = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let mut words = line.split_whitespace();
        let (field_ty, name) = (words.next()?, words.next()?);
        let bare = field_ty.split('[').next().unwrap_or(field_ty);
        if BUILTIN.contains(&bare) {
            lines.push(format!("{field_ty} {name}"));
            continue;
        }
        let full = if bare.contains('/') {
            bare.to_string()
        } else if bare == "Header" {
            "std_msgs/Header".to_string()
        } else {
            format!("{package}/{bare}")
        };
        lines.push(format!("{} {name}", md5_of(&full, blocks, depth + 1)?));
    }
    Some(format!("{:x}", md5::compute(lines.join("\n"))))
}

/// The ROS1 definition of an exported type, by name.
pub fn ros1_definition(ty: &str) -> Option<String> {
    Some(match ty {
        "sensor_msgs/LaserScan" => laser_scan_definition(),
        "sensor_msgs/Image" => image_definition(),
        "sensor_msgs/CameraInfo" => camera_info_definition(),
        "nav_msgs/Odometry" => odometry_definition(),
        "tf2_msgs/TFMessage" => tf_message_definition(),
        "geometry_msgs/Twist" => twist_definition(),
        "std_msgs/String" => string_definition(),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sums of ROS Noetic's `rosmsg md5`, which every ROS1 tool checks a connection against.
    #[test]
    fn md5_sums_are_the_ros_ones() {
        for (ty, sum) in [
            ("sensor_msgs/LaserScan", "90c7ef2dc6895d81024acba2ac42f369"),
            ("sensor_msgs/Image", "060021388200f6f0f447d0fcd9c64743"),
            ("sensor_msgs/CameraInfo", "c9a58c1b0b154e0e6da7578cb991d214"),
            ("nav_msgs/Odometry", "cd5e73d190d741a2f92e81eda573aca7"),
            ("tf2_msgs/TFMessage", "94810edda583a504dfda3829e70d7eec"),
            ("geometry_msgs/Twist", "9f195f881246fdfa2798d1d3eebca84a"),
            ("std_msgs/String", "992ce8a1687cec8c8bd883ec73ca41d1"),
        ] {
            let def = ros1_definition(ty).unwrap();
            assert_eq!(ros1_md5(ty, &def).as_deref(), Some(sum), "{ty}");
            assert!(ros2_definition(ty).is_some() || ty == "geometry_msgs/Twist");
        }
        assert_eq!(ros1_md5("a/B", "c/D d\n"), None);
    }
}
