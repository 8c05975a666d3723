#!/usr/bin/env python3
"""Writes the golden CDR fixtures of crates/idtrack-ros2/tests/golden/ with Cyclone DDS's own
encoder (XCDR1, little endian, with the 4-byte encapsulation header), for the Rust encoder to be
checked against:

    python3 -m venv /tmp/cdds && /tmp/cdds/bin/pip install cyclonedds==11.0.1
    /tmp/cdds/bin/python scripts/ros2_golden.py crates/idtrack-ros2/tests/golden

The messages here must stay the same as the ones the Rust test builds (tests/golden.rs)."""

import math
import sys
from pathlib import Path

from cyclonedds.idl._support import Endianness

from ros2_msgs import (Bool, CameraInfo, ColorRGBA, CompressedImage, DiagnosticArray, DiagnosticStatus, Duration, Float32,
                       Header, IdsList, Image, KeyValue, LaserScan, Marker, MarkerArray, MeshFile, Odometry, People,
                       Person, Point, Pose, PoseWithCovariance, Quaternion, RegionOfInterest, String, TFMessage, Time, Transform,
                       TransformStamped, Twist, TwistWithCovariance, UVCoordinate, Vector3)


def laser_scan():
    return LaserScan(
        header=Header(stamp=Time(sec=1700000000, nanosec=123456789), frame_id="base_laser"),
        angle_min=-1.5,
        angle_max=1.5,
        angle_increment=0.75,
        time_increment=0.0009765625,
        scan_time=0.125,
        range_min=0.0625,
        range_max=20.0,
        ranges=[1.0, 2.5, math.inf, 0.0, 7.25],
        intensities=[],
    )


def people():
    return People(
        header=Header(stamp=Time(sec=-2, nanosec=5), frame_id="odom"),
        people=[
            Person(
                name="alice",
                position=Point(x=1.25, y=-0.5, z=0.0),
                velocity=Point(x=0.3, y=0.0, z=0.0),
                reliability=0.875,
                tagnames=["track_id", "name_confidence"],
                tags=["7", "0.9"],
            ),
            Person(
                name="",
                position=Point(x=3.0, y=2.0, z=1.0),
                velocity=Point(x=0.0, y=0.0, z=0.0),
                reliability=1.0,
                tagnames=[],
                tags=[],
            ),
        ],
    )


def odometry():
    # Every covariance entry distinct (36 * row + column, halved), so a row-major/column-major or
    # padding mistake shows.
    cov = [0.5 * k for k in range(36)]
    return Odometry(
        header=Header(stamp=Time(sec=1700000001, nanosec=250000000), frame_id="odom"),
        child_frame_id="base_link",
        pose=PoseWithCovariance(
            pose=Pose(position=Point(x=1.5, y=-2.25, z=0.0),
                      orientation=Quaternion(x=0.0, y=0.0, z=0.6, w=0.8)),
            covariance=cov),
        twist=TwistWithCovariance(
            twist=Twist(linear=Vector3(x=0.5, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=-0.125)),
            covariance=[-c for c in cov]),
    )


def tf_message():
    return TFMessage(transforms=[
        TransformStamped(header=Header(stamp=Time(sec=0, nanosec=0), frame_id="base_link"),
                         child_frame_id="laser",
                         transform=Transform(translation=Vector3(x=0.25, y=0.0, z=0.375),
                                             rotation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0))),
        TransformStamped(header=Header(stamp=Time(sec=7, nanosec=9), frame_id="odom"),
                         child_frame_id="base_footprint",
                         transform=Transform(translation=Vector3(x=-1.0, y=2.0, z=0.0),
                                             rotation=Quaternion(x=0.0, y=0.0, z=-0.6, w=0.8))),
    ])


def diagnostics():
    return DiagnosticArray(
        header=Header(stamp=Time(sec=12, nanosec=3), frame_id=""),
        status=[DiagnosticStatus(level=1, name="idtrack: tracker", message="2 scans skipped",
                                 hardware_id="",
                                 values=[KeyValue(key="scans received", value="10"),
                                         KeyValue(key="scans skipped", value="2")])],
    )


def ids_list():
    return IdsList(header=Header(stamp=Time(sec=21, nanosec=500000000), frame_id="odom"),
                   ids=["alice", "track_12", ""])


def marker_array():
    # One marker with every field set (odd lengths and bools between doubles, so a missing or
    # misplaced field shifts the alignment and shows), one DELETE with everything empty.
    full = Marker(
        header=Header(stamp=Time(sec=3, nanosec=7), frame_id="odom"), ns="idtrack", id=-5, type=3, action=0,
        pose=Pose(position=Point(x=1.5, y=-2.0, z=0.875), orientation=Quaternion(x=0.0, y=0.0, z=0.6, w=0.8)),
        scale=Vector3(x=0.5, y=0.5, z=1.75), color=ColorRGBA(r=0.25, g=0.5, b=0.75, a=1.0),
        lifetime=Duration(sec=2, nanosec=250000000), frame_locked=True,
        points=[Point(x=1.0, y=2.0, z=3.0)], colors=[ColorRGBA(r=1.0, g=0.0, b=0.0, a=0.5)],
        texture_resource="embedded://t",
        texture=CompressedImage(header=Header(stamp=Time(sec=1, nanosec=2), frame_id="cam"), format="png",
                                data=[1, 2, 3]),
        uv_coordinates=[UVCoordinate(u=0.25, v=0.75)], text="alice 0.90", mesh_resource="m",
        mesh_file=MeshFile(filename="a.stl", data=[9]), mesh_use_embedded_materials=True)
    empty = Marker(
        header=Header(stamp=Time(sec=3, nanosec=7), frame_id="odom"), ns="idtrack_label", id=4, type=9, action=2,
        pose=Pose(position=Point(x=0.0, y=0.0, z=0.0), orientation=Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)),
        scale=Vector3(x=0.0, y=0.0, z=0.0), color=ColorRGBA(r=0.0, g=0.0, b=0.0, a=0.0),
        lifetime=Duration(sec=0, nanosec=0), frame_locked=False, points=[], colors=[], texture_resource="",
        texture=CompressedImage(header=Header(stamp=Time(sec=0, nanosec=0), frame_id=""), format="", data=[]),
        uv_coordinates=[], text="", mesh_resource="", mesh_file=MeshFile(filename="", data=[]),
        mesh_use_embedded_materials=False)
    return MarkerArray(markers=[full, empty])
def image():
    # 3 x 2 bgr8 with a row padded to 12 bytes: the bytes are 0..23, so an offset shows.
    return Image(header=Header(stamp=Time(sec=5, nanosec=250000000), frame_id="camera_color_optical_frame"),
                 height=2, width=3, encoding="bgr8", is_bigendian=0, step=12, data=list(range(24)))


def depth_image():
    # 16UC1 big endian, 2 x 1: 1000 mm and 0 (no return).
    return Image(header=Header(stamp=Time(sec=5, nanosec=250000000), frame_id="camera_color_optical_frame"),
                 height=1, width=2, encoding="16UC1", is_bigendian=1, step=4, data=[3, 232, 0, 0])


def camera_info():
    return CameraInfo(
        header=Header(stamp=Time(sec=5, nanosec=0), frame_id="camera_color_optical_frame"),
        height=480, width=640, distortion_model="plumb_bob", d=[0.125, -0.25, 0.0, 0.0, 0.5],
        k=[615.5, 0.0, 319.5, 0.0, 616.25, 239.5, 0.0, 0.0, 1.0],
        r=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p=[615.5, 0.0, 319.5, 0.0, 0.0, 616.25, 239.5, 0.0, 0.0, 0.0, 1.0, 0.0],
        binning_x=0, binning_y=0,
        roi=RegionOfInterest(x_offset=1, y_offset=2, height=3, width=4, do_rectify=True))


def main(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # Values exact in float32, so a round trip compares equal.
    for name, msg in [("laser_scan.cdr", laser_scan()), ("people.cdr", people()),
                      ("people_empty.cdr", People(header=Header(Time(0, 0), ""), people=[])),
                      ("odometry.cdr", odometry()), ("tf_message.cdr", tf_message()),
                      ("tf_message_empty.cdr", TFMessage(transforms=[])),
                      ("diagnostics.cdr", diagnostics()), ("ids_list.cdr", ids_list()),
                      ("ids_list_empty.cdr", IdsList(header=Header(Time(0, 0), ""), ids=[])),
                      ("bool.cdr", Bool(data=True)), ("string.cdr", String(data="alice")),
                      ("float32.cdr", Float32(data=0.625)), ("marker_array.cdr", marker_array()),
                      ("marker_array_empty.cdr", MarkerArray(markers=[])),
                      ("twist.cdr", Twist(linear=Vector3(x=0.75, y=0.0, z=0.0),
                                          angular=Vector3(x=0.0, y=0.0, z=-0.5))),
                      ("string_json.cdr", String(data='{"state":"following"}')),
                      ("string_empty.cdr", String(data="")), ("image.cdr", image()),
                      ("image_depth.cdr", depth_image()), ("camera_info.cdr", camera_info())]:
        data = msg.serialize(endianness=Endianness.Little, use_version_2=False)
        assert data[:2] == b"\x00\x01", data[:4]  # CDR_LE: XCDR1, as ROS 2 uses
        assert type(msg).deserialize(data) == msg
        (out / name).write_bytes(data)
        print(f"wrote {out / name} ({len(data)} bytes)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "crates/idtrack-ros2/tests/golden")
