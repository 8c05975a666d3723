#!/usr/bin/env python3
"""A ROS 2 peer on Cyclone DDS for the `idtrack node` interop test
(crates/idtrack-cli/tests/cli/node_cli.rs): publishes laser scans on `rt/scan` the way a driver
does (best effort) and records every `People` that comes back on `rt/people`.

Scans go one at a time: each waits for its answer (or --answer-timeout-s), so a best-effort scan is
never lost to a full socket buffer, and a missing answer is the node's. After the scans it sends
bad input the node must skip and count (an undecodable message, an empty scan, a NaN angle
increment, intensities of the wrong length, a stamp whose nanosec is 1e9 or more), then one last
scan whose beams are all NaN, which must still be answered.

    ros2_peer.py --domain D --scans scans.jsonl --out people.jsonl

scans.jsonl: one scan a line, {"sec", "nanosec", "frame_id", "angle_min", "angle_max",
"angle_increment", "time_increment", "scan_time", "range_min", "range_max", "ranges", "intensities"}
where the two arrays are float32 little-endian bytes in hex (NaN and inf survive).
people.jsonl: one People a line, {"sec", "nanosec", "frame_id", "people": [{"name", "position",
"velocity", "reliability", "tags": {name: value}}]}. Last line: {"summary": {...}}."""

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

from ros2_msgs import Header, LaserScan, People, Time, TruncatedScan

SENSOR_QOS = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(5))
PEOPLE_QOS = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100)), Policy.Durability.Volatile,
                 Policy.History.KeepAll)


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


def wait_for(what, cond, timeout):
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout:
            sys.exit(f"peer: timed out after {timeout} s waiting for {what}")
        time.sleep(0.01)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--scans", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--discovery-timeout-s", type=float, default=30.0)
    ap.add_argument("--answer-timeout-s", type=float, default=5.0)
    a = ap.parse_args()

    scans = [scan_of(json.loads(line)) for line in open(a.scans) if line.strip()]
    dp = DomainParticipant(a.domain)
    writer = DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=SENSOR_QOS)
    reader = DataReader(dp, Topic(dp, "rt/people", People), qos=PEOPLE_QOS)
    # A second participant: one participant cannot have two types on one topic name.
    dp_bad = DomainParticipant(a.domain)
    bad_writer = DataWriter(dp_bad, Topic(dp_bad, "rt/scan", TruncatedScan), qos=SENSOR_QOS)
    wait_for("the node's /scan subscription", lambda: writer.get_matched_subscriptions(),
             a.discovery_timeout_s)
    wait_for("the node's /people publisher", lambda: reader.get_matched_publications(),
             a.discovery_timeout_s)
    wait_for("the node's /scan subscription (second participant)",
             lambda: bad_writer.get_matched_subscriptions(), a.discovery_timeout_s)

    received = []
    latency = []

    def take():
        for m in reader.take(N=64):
            if isinstance(m, People):
                received.append(m)

    def answered(stamp):
        return any((m.header.stamp.sec, m.header.stamp.nanosec) == stamp for m in received)

    def send_and_wait(scan):
        stamp = (scan.header.stamp.sec, scan.header.stamp.nanosec)
        t0 = time.monotonic()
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
    all_nan = variant(5, ranges=[math.nan] * len(last.ranges), intensities=[])
    nan_answered = send_and_wait(all_nan)
    time.sleep(0.3)
    take()

    with open(a.out, "w") as out:
        for m in received:
            out.write(json.dumps({
                "sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec,
                "frame_id": m.header.frame_id, "people": [person_json(p) for p in m.people],
            }, allow_nan=True) + "\n")
        latency.sort()
        summary = {
            "scans_sent": len(scans), "bad_sent": 1 + len(bad), "people_received": len(received),
            "missing": missing, "all_nan_answered": nan_answered,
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
