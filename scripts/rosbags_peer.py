#!/usr/bin/env python3
"""Reads a ROS1 bag or a rosbag2 MCAP file with PyPI `rosbags` (a reader idtrack did not write)
and prints, as one JSON object: per topic the type, message count and (ROS1) the MD5 sum stored in
the connection, the one rosbags computes from the stored definition, and the one it computes from
ROS Noetic's own definition of that type where its Noetic store has it; the
first scan (stamp, frame, angles, ranges as little-endian float32 hex so NaN and inf compare
exactly); the first odometry; the first /tf and /tf_static transforms; the first /ground_truth
string. Types are decoded from the definitions stored in the file.

Usage: rosbags_peer.py FILE (.bag or .mcap)
"""
import json
import sys
from pathlib import Path

from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore


def stamp(h):
    return {"sec": int(h.stamp.sec), "nanosec": int(h.stamp.nanosec)}


def transform(t):
    tr, q = t.transform.translation, t.transform.rotation
    return {
        "stamp": stamp(t.header),
        "parent": t.header.frame_id,
        "child": t.child_frame_id,
        "translation": [tr.x, tr.y, tr.z],
        "rotation": [q.x, q.y, q.z, q.w],
    }


def main(path):
    path = Path(path)
    noetic = get_typestore(Stores.ROS1_NOETIC)
    out = {"topics": {}}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
        for c in reader.connections:
            t = out["topics"].setdefault(
                c.topic, {"type": c.msgtype, "count": 0}
            )
            t["count"] += c.msgcount
            ext = getattr(c, "ext", None)
            if path.suffix == ".bag" and ext is not None:
                t["md5sum"] = c.digest
                t["md5_from_definition"] = reader.typestore.generate_msgdef(c.msgtype)[1]
                if c.msgtype in noetic.fielddefs:
                    t["md5_noetic"] = noetic.generate_msgdef(c.msgtype)[1]
        first = {}
        for c, log_time, raw in reader.messages(connections=reader.connections):
            if c.topic in first:
                continue
            m = reader.deserialize(raw, c.msgtype)
            if c.msgtype == "sensor_msgs/msg/LaserScan":
                first[c.topic] = {
                    "log_time": log_time,
                    "stamp": stamp(m.header),
                    "frame_id": m.header.frame_id,
                    "angle_min": float(m.angle_min),
                    "angle_increment": float(m.angle_increment),
                    "range_max": float(m.range_max),
                    "ranges_f32le": m.ranges.astype("<f4").tobytes().hex(),
                }
            elif c.msgtype == "nav_msgs/msg/Odometry":
                p, q = m.pose.pose.position, m.pose.pose.orientation
                first[c.topic] = {
                    "log_time": log_time,
                    "stamp": stamp(m.header),
                    "frame_id": m.header.frame_id,
                    "child_frame_id": m.child_frame_id,
                    "position": [p.x, p.y, p.z],
                    "orientation": [q.x, q.y, q.z, q.w],
                    "linear_x": m.twist.twist.linear.x,
                    "angular_z": m.twist.twist.angular.z,
                }
            elif c.msgtype == "tf2_msgs/msg/TFMessage":
                first[c.topic] = {
                    "log_time": log_time,
                    "transforms": [transform(t) for t in m.transforms],
                }
            elif c.msgtype == "std_msgs/msg/String":
                first[c.topic] = {"log_time": log_time, "data": m.data}
        out["first"] = first
    json.dump(out, sys.stdout, sort_keys=True)
    print()


if __name__ == "__main__":
    main(sys.argv[1])
