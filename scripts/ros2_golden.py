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

from ros2_msgs import Header, LaserScan, People, Person, Point, Time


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


def main(out):
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    # Values exact in float32, so a round trip compares equal.
    for name, msg in [("laser_scan.cdr", laser_scan()), ("people.cdr", people()),
                      ("people_empty.cdr", People(header=Header(Time(0, 0), ""), people=[]))]:
        data = msg.serialize(endianness=Endianness.Little, use_version_2=False)
        assert data[:2] == b"\x00\x01", data[:4]  # CDR_LE: XCDR1, as ROS 2 uses
        assert type(msg).deserialize(data) == msg
        (out / name).write_bytes(data)
        print(f"wrote {out / name} ({len(data)} bytes)")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "crates/idtrack-ros2/tests/golden")
