#!/usr/bin/env python3
"""A ROS 2 peer on Cyclone DDS for `idtrack node`'s fault tests
(crates/idtrack-cli/tests/cli/node_faults_cli.rs). It publishes scans (the format of
ros2_peer.py) on rt/scan at --rate-hz, each waiting for its answer on rt/people (or
--answer-timeout-s), and records what the node sends back: People, /cmd_vel twists,
/idtrack/follow_state and the `idtrack: tracker` status of /diagnostics.

    ros2_fault_peer.py --domain D --scans scans.jsonl --out log.json [--from I] [--count N]
                       [--back-after K --back-s S] [--oversized-after K --oversized-beams B]
                       [--listen-s S] [--die]

--from/--count: the slice of the file to publish (a second peer resumes where a first one died).
--listen-s: before the first scan, record for S seconds (what the node does while no scan comes).
--back-after K --back-s S: from the K-th scan on, stamps S seconds earlier (a clock that jumps
back once). --oversized-after K: after the K-th scan, one scan of B beams (not waited for).
--die: exit at once after the last scan, without a goodbye to DDS (os._exit), as a crashing
driver does; the log is written first.

log.json: {"events": [[wall_s, "people", sec, nanosec, frame_id, persons] | [wall_s, "twist",
linear_x, angular_z] | [wall_s, "state", {...}] | [wall_s, "diag", level, message, {key: value}]
| [wall_s, "mark", what]], "sent", "answered", "missing"}; marks: `first_scan`, `back`,
`oversized`, `last_scan`."""

import argparse
import json
import os
import time

from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from ros2_msgs import DiagnosticArray, LaserScan, People, String, Time, Twist
from ros2_peer import PEOPLE_QOS, SENSOR_QOS, scan_of, wait_matched

# Reliable, volatile, keep all: every twist, state and report the node sends.
KEEP_ALL = PEOPLE_QOS


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--scans", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--from", dest="start", type=int, default=0)
    ap.add_argument("--count", type=int)
    ap.add_argument("--rate-hz", type=float, default=20.0)
    ap.add_argument("--listen-s", type=float, default=0.0)
    ap.add_argument("--back-after", type=int)
    ap.add_argument("--back-s", type=float, default=30.0)
    ap.add_argument("--oversized-after", type=int)
    ap.add_argument("--oversized-beams", type=int, default=20000)
    ap.add_argument("--answer-timeout-s", type=float, default=3.0)
    ap.add_argument("--linger-s", type=float, default=1.5,
                    help="after the last scan, how long to record (the node's next report)")
    ap.add_argument("--die", action="store_true")
    ap.add_argument("--discovery-timeout-s", type=float, default=30.0)
    a = ap.parse_args()

    lines = [l for l in open(a.scans) if l.strip()]
    end = len(lines) if a.count is None else a.start + a.count
    scans = [scan_of(json.loads(l)) for l in lines[a.start:end]]
    t_start = time.monotonic()
    dp = DomainParticipant(a.domain)
    scan_w = DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=SENSOR_QOS)
    people_r = DataReader(dp, Topic(dp, "rt/people", People), qos=PEOPLE_QOS)
    cmd_r = DataReader(dp, Topic(dp, "rt/cmd_vel", Twist), qos=KEEP_ALL)
    state_r = DataReader(dp, Topic(dp, "rt/idtrack/follow_state", String), qos=KEEP_ALL)
    diag_r = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=KEEP_ALL)
    wait_matched([("/scan subscription", scan_w), ("/people", people_r), ("/diagnostics", diag_r)],
                 a.discovery_timeout_s)
    time.sleep(0.5)  # the node matches our writer too: best-effort samples before that are lost
    events = []
    answered = set()

    def now():
        return time.monotonic() - t_start

    def take():
        for m in people_r.take(N=64):
            if isinstance(m, People):
                answered.add((m.header.stamp.sec, m.header.stamp.nanosec))
                events.append([now(), "people", m.header.stamp.sec, m.header.stamp.nanosec,
                               m.header.frame_id, len(m.people)])
        for m in cmd_r.take(N=256):
            if isinstance(m, Twist):
                events.append([now(), "twist", m.linear.x, m.angular.z])
        for m in state_r.take(N=256):
            if isinstance(m, String):
                events.append([now(), "state", json.loads(m.data)])
        for m in diag_r.take(N=16):
            if isinstance(m, DiagnosticArray):
                for st in m.status:
                    if st.name == "idtrack: tracker":
                        events.append([now(), "diag", st.level, st.message,
                                       {kv.key: kv.value for kv in st.values}])

    def wait(s):
        t0 = time.monotonic()
        while time.monotonic() - t0 < s:
            take()
            time.sleep(0.005)

    wait(a.listen_s)
    events.append([now(), "mark", "first_scan"])
    missing = 0
    for i, s in enumerate(scans):
        if a.back_after is not None and i == a.back_after:
            events.append([now(), "mark", "back"])
        if a.back_after is not None and i >= a.back_after:
            ns = s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec - int(a.back_s * 1e9)
            s.header.stamp = Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)
        t0 = time.monotonic()
        scan_w.write(s)
        stamp = (s.header.stamp.sec, s.header.stamp.nanosec)
        while stamp not in answered:
            if time.monotonic() - t0 > a.answer_timeout_s:
                missing += 1
                break
            take()
            time.sleep(0.0005)
        wait(max(0.0, 1.0 / a.rate_hz - (time.monotonic() - t0)))
        if a.oversized_after is not None and i + 1 == a.oversized_after:
            events.append([now(), "mark", "oversized"])
            big = scan_of(json.loads(lines[a.start]))
            big.header.stamp = s.header.stamp
            big.ranges = [4.0] * a.oversized_beams
            big.intensities = []
            scan_w.write(big)
            wait(1.0 / a.rate_hz)
    events.append([now(), "mark", "last_scan"])
    if not a.die:
        wait(a.linger_s)
    with open(a.out, "w") as f:
        json.dump({"events": events, "sent": len(scans), "answered": len(answered), "missing": missing}, f)
    print(f"peer: {len(scans)} scans sent, {missing} unanswered, {len(events)} events")
    if a.die:
        os._exit(0)


if __name__ == "__main__":
    main()
