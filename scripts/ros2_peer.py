#!/usr/bin/env python3
"""A ROS 2 peer on Cyclone DDS for the `idtrack node` interop test
(crates/idtrack-cli/tests/cli/node_cli.rs): publishes laser scans on `rt/scan` the way a driver
does (best effort) and records every `People` that comes back on `rt/people` and every
`DiagnosticArray` on `rt/diagnostics`.

With --mount X,Y,Z,YAW it first latches the laser's mount (base_link -> the scans' frame) on
`rt/tf_static` the way tf2's static broadcaster does (reliable, transient local, keep last 1),
before the node is even discovered, so only a transient-local reader gets it. With --odom X,Y,YAW
it publishes that base pose on `rt/odom` (frame `odom`, child `base_link`) once before the scans
and once before each scan, with the scan's stamp, reliable like a base driver.

Scans go one at a time: each waits for its answer (or --answer-timeout-s), so a best-effort scan is
never lost to a full socket buffer, and a missing answer is the node's. After the scans it sends
bad input the node must skip and count (an undecodable message, an empty scan, a NaN angle
increment, intensities of the wrong length, a stamp whose nanosec is 1e9 or more, with --odom an
odometry with a NaN position and one with an empty frame, on `rt/tf` a transform with a zero
quaternion, one with an empty child frame and a good one), then one last scan whose beams are all
NaN, which must still be answered. It then waits for the node's last report (the one whose
`people published` counts every answer).

    ros2_peer.py --domain D --scans scans.jsonl --out people.jsonl [--mount ...] [--odom ...]

scans.jsonl: one scan a line, {"sec", "nanosec", "frame_id", "angle_min", "angle_max",
"angle_increment", "time_increment", "scan_time", "range_min", "range_max", "ranges", "intensities"}
where the two arrays are float32 little-endian bytes in hex (NaN and inf survive).
people.jsonl: one People a line, {"sec", "nanosec", "frame_id", "people": [{"name", "position",
"velocity", "reliability", "tags": {name: value}}]}, or one report a line, {"diagnostics": {"sec",
"nanosec", "level", "name", "message", "values": {key: value}}}, in the order received. Last
line: {"summary": {...}}."""

import argparse
import array
import json
import math
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros2_msgs import (DiagnosticArray, Header, LaserScan, Odometry, People, Point, Pose, PoseWithCovariance,
                       Quaternion, TFMessage, Time, Transform, TransformStamped, TruncatedScan, Twist,
                       TwistWithCovariance, Vector3)

SENSOR_QOS = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5))
RELIABLE = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
PEOPLE_QOS = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepAll)
ODOM_QOS = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(10))
# tf2_ros's StaticBroadcasterQoS.
TF_STATIC_QOS = Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
TF_QOS = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(100))


def floats(hex_text):
    a = array.array("f")
    a.frombytes(bytes.fromhex(hex_text))
    if sys.byteorder != "little":
        a.byteswap()
    return list(a)


def scan_of(d):
    return LaserScan(
        header=Header(stamp=Time(sec=d["sec"], nanosec=d["nanosec"]), frame_id=d["frame_id"]),
        angle_min=d["angle_min"], angle_max=d["angle_max"], angle_increment=d["angle_increment"],
        time_increment=d["time_increment"], scan_time=d["scan_time"], range_min=d["range_min"],
        range_max=d["range_max"], ranges=floats(d["ranges"]), intensities=floats(d["intensities"]))


def person_json(p):
    return {
        "name": p.name,
        "position": [p.position.x, p.position.y, p.position.z],
        "velocity": [p.velocity.x, p.velocity.y, p.velocity.z],
        "reliability": p.reliability,
        "tags": dict(zip(p.tagnames, p.tags)),
    }


def numbers(text, n):
    v = [float(x) for x in text.split(",")]
    if len(v) != n:
        raise argparse.ArgumentTypeError(f"expected {n} comma-separated numbers, got {text!r}")
    return v


def yaw_quaternion(yaw):
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))


def transform(stamp, parent, child, x, y, z, q):
    return TransformStamped(header=Header(stamp=stamp, frame_id=parent), child_frame_id=child,
                            transform=Transform(translation=Vector3(x=x, y=y, z=z), rotation=q))


def odometry(stamp, x, y, yaw, frame_id="odom"):
    zeros = [0.0] * 36
    return Odometry(
        header=Header(stamp=stamp, frame_id=frame_id), child_frame_id="base_link",
        pose=PoseWithCovariance(pose=Pose(position=Point(x=x, y=y, z=0.0), orientation=yaw_quaternion(yaw)),
                                covariance=zeros),
        twist=TwistWithCovariance(twist=Twist(linear=Vector3(x=0.0, y=0.0, z=0.0),
                                              angular=Vector3(x=0.0, y=0.0, z=0.0)),
                                  covariance=zeros))


def diagnostics_json(m):
    s = m.status[0]
    return {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec, "level": s.level, "name": s.name,
            "message": s.message, "values": {kv.key: kv.value for kv in s.values}}


def wait_for(what, cond, timeout):
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            sys.exit(f"peer: timed out after {timeout} s waiting for {what}")
        time.sleep(0.01)


def wait_matched(endpoints, timeout, who="node"):
    """Waits until the peer at the other end has matched each (what, our DataWriter or DataReader)."""
    for what, e in endpoints:
        matched = e.get_matched_subscriptions if isinstance(e, DataWriter) else e.get_matched_publications
        wait_for(f"the {who}'s {what}", matched, timeout)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--scans", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--discovery-timeout-s", type=float, default=30.0)
    ap.add_argument("--answer-timeout-s", type=float, default=5.0)
    ap.add_argument("--mount", type=lambda t: numbers(t, 4), help="X,Y,Z,YAW of the laser on base_link")
    ap.add_argument("--odom", type=lambda t: numbers(t, 3), help="X,Y,YAW of base_link in odom")
    a = ap.parse_args()

    scans = [scan_of(json.loads(line)) for line in open(a.scans) if line.strip()]
    dp = DomainParticipant(a.domain)
    if a.mount:
        # Latched before anything is discovered: the node gets it from the writer's history.
        x, y, z, yaw = a.mount
        tf_static = DataWriter(dp, Topic(dp, "rt/tf_static", TFMessage), qos=TF_STATIC_QOS)
        tf_static.write(TFMessage(transforms=[
            transform(Time(0, 0), "base_link", scans[0].header.frame_id, x, y, z, yaw_quaternion(yaw))]))
    writer = DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=SENSOR_QOS)
    reader = DataReader(dp, Topic(dp, "rt/people", People), qos=PEOPLE_QOS)
    diag_reader = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=PEOPLE_QOS)
    odom_writer = DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=ODOM_QOS) if a.odom else None
    tf_writer = DataWriter(dp, Topic(dp, "rt/tf", TFMessage), qos=TF_QOS)
    # A second participant: one participant cannot have two types on one topic name.
    dp_bad = DomainParticipant(a.domain)
    bad_writer = DataWriter(dp_bad, Topic(dp_bad, "rt/scan", TruncatedScan), qos=SENSOR_QOS)
    wait_matched([("/scan subscription", writer), ("/people publisher", reader),
                  ("/diagnostics publisher", diag_reader), ("/tf subscription", tf_writer)],
                 a.discovery_timeout_s)
    if odom_writer:
        wait_matched([("/odom subscription", odom_writer)], a.discovery_timeout_s)
        # A moment for the node to match the writers too (best effort: a sample sent before its
        # reader knows the writer is lost), then a first pose before the first scan.
        time.sleep(0.5)
        s0 = scans[0].header.stamp
        odom_writer.write(odometry(Time(s0.sec, s0.nanosec), *a.odom))
        time.sleep(0.2)
    wait_matched([("/scan subscription (second participant)", bad_writer)], a.discovery_timeout_s)

    received = []
    # Everything received, People and reports, in order.
    log = []
    latency = []
    odom_sent = 1 if odom_writer else 0

    def take():
        for m in reader.take(N=64):
            if isinstance(m, People):
                received.append(m)
                log.append(m)
        for m in diag_reader.take(N=16):
            if isinstance(m, DiagnosticArray):
                log.append(m)

    def answered(stamp):
        return any((m.header.stamp.sec, m.header.stamp.nanosec) == stamp for m in received)

    def send_and_wait(scan, with_odom=True):
        nonlocal odom_sent
        stamp = (scan.header.stamp.sec, scan.header.stamp.nanosec)
        t0 = time.monotonic()
        if odom_writer and with_odom:
            odom_writer.write(odometry(Time(*stamp), *a.odom))
            odom_sent += 1
        writer.write(scan)
        while not answered(stamp):
            if time.monotonic() - t0 > a.answer_timeout_s:
                return False
            take()
            time.sleep(0.0005)
        latency.append(time.monotonic() - t0)
        return True

    missing = sum(not send_and_wait(s) for s in scans)

    # Bad input, after the recording so the tracks compared are untouched by it.
    last = scans[-1]
    sec = last.header.stamp.sec + 1

    def variant(k, **fields):
        s = scan_of_copy(last)
        s.header.stamp = Time(sec=sec + k, nanosec=0)
        for f, v in fields.items():
            setattr(s, f, v)
        return s

    bad_writer.write(TruncatedScan(header=Header(stamp=Time(sec=sec, nanosec=0), frame_id="x")))
    time.sleep(0.3)
    bad = [
        variant(1, ranges=[], intensities=[]),
        variant(2, angle_increment=math.nan),
        variant(3, intensities=[1.0] * (len(last.ranges) - 1)),
        variant(4),
    ]
    bad[3].header.stamp = Time(sec=sec + 4, nanosec=1_500_000_000)
    for s in bad:
        writer.write(s)
        time.sleep(0.02)
    bad_odom = 0
    if odom_writer:
        x, y, yaw = a.odom
        for o in [odometry(Time(sec, 0), math.nan, y, yaw), odometry(Time(sec, 0), x, y, yaw, frame_id="")]:
            odom_writer.write(o)
            odom_sent += 1
            bad_odom += 1
            time.sleep(0.02)
    zero_q = Quaternion(x=0.0, y=0.0, z=0.0, w=0.0)
    tf_writer.write(TFMessage(transforms=[
        transform(Time(sec, 0), "odom", "base_link", 0.0, 0.0, 0.0, zero_q),
        transform(Time(sec, 0), "odom", "", 0.0, 0.0, 0.0, yaw_quaternion(0.0)),
        transform(Time(sec, 0), "map", "odom", 1.0, 0.0, 0.0, yaw_quaternion(0.0)),
    ]))
    time.sleep(0.02)
    all_nan = variant(5, ranges=[math.nan] * len(last.ranges), intensities=[])
    nan_answered = send_and_wait(all_nan, with_odom=False)
    # The node's last report counts every answer; it sends it as it stops.
    want = len(scans) + 1

    def final_report():
        take()
        return any(isinstance(m, DiagnosticArray) and m.status[0].values
                   and dict((kv.key, kv.value) for kv in m.status[0].values).get("people published") == str(want)
                   for m in log)

    t0 = time.monotonic()
    while not final_report() and time.monotonic() - t0 < 10.0:
        time.sleep(0.05)
    final_seen = final_report()

    with open(a.out, "w") as out:
        for m in log:
            if isinstance(m, DiagnosticArray):
                out.write(json.dumps({"diagnostics": diagnostics_json(m)}) + "\n")
                continue
            out.write(json.dumps({
                "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec,
                "frame_id": m.header.frame_id, "people": [person_json(p) for p in m.people],
            }, allow_nan=True) + "\n")
        latency.sort()
        summary = {
            "scans_sent": len(scans), "bad_sent": 1 + len(bad), "people_received": len(received),
            "missing": missing, "all_nan_answered": nan_answered, "final_report_seen": final_seen,
            "odometry_sent": odom_sent, "bad_odometry_sent": bad_odom,
            "transforms_sent": (1 if a.mount else 0) + 3, "bad_transforms_sent": 2,
            "latency_p50_ms": 1e3 * latency[len(latency) // 2] if latency else None,
            "latency_max_ms": 1e3 * latency[-1] if latency else None,
        }
        out.write(json.dumps({"summary": summary}) + "\n")
    print(f"peer: {summary}")


def scan_of_copy(s):
    return LaserScan(header=Header(stamp=Time(s.header.stamp.sec, s.header.stamp.nanosec),
                                   frame_id=s.header.frame_id),
                     angle_min=s.angle_min, angle_max=s.angle_max, angle_increment=s.angle_increment,
                     time_increment=s.time_increment, scan_time=s.scan_time, range_min=s.range_min,
                     range_max=s.range_max, ranges=list(s.ranges), intensities=list(s.intensities))


if __name__ == "__main__":
    main()
