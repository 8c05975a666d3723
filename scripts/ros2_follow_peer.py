#!/usr/bin/env python3
"""A ROS 2 peer on Cyclone DDS for the test of `idtrack node`'s following
(crates/idtrack-cli/tests/cli/node_follow_cli.rs). With the node following (a parameter file):

1. it publishes --scans scans (the format of ros2_peer.py) on rt/scan at --rate-hz and records every
   geometry_msgs/Twist on rt/cmd_vel and every std_msgs/String on rt/idtrack/follow_state;
2. it stops publishing and waits --silence-s: the node must stop the robot on its own (a
   follow_state with stop_reason `sensor_stale` and zero twists, repeated);
3. it publishes a target name on rt/idtrack/follow_target, then more scans (their follow_state
   must carry the name), then an empty target (the node commands a stop and follows no more), then
   more scans (no twist may come for them).

    ros2_follow_peer.py --domain D --scans scans.jsonl --out log.json --target alice

log.json: {"events": [[wall_s, "twist", linear_x, angular_z] | [wall_s, "state", {...}] |
[wall_s, "diag", {key: value}] | [wall_s, "mark", what]], "phase1_scans", "phase3_scans", "phase4_scans"}; wall times count from the
peer's start; marks: `first_scan`, `last_scan_1`, `target_set`, `scans_3_start`, `target_cleared`,
`scans_4_start`, `end`."""

import argparse
import json
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros2_msgs import DiagnosticArray, LaserScan, String, Twist
from ros2_peer import SENSOR_QOS, scan_of, wait_matched

RELIABLE = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
KEEP_ALL = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepAll)
TARGET_QOS = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(10))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--scans", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--target", required=True)
    ap.add_argument("--rate-hz", type=float, default=20.0)
    ap.add_argument("--first", type=int, default=120, help="scans of phase 1")
    ap.add_argument("--more", type=int, default=20, help="scans of phases 3 and 4 each")
    ap.add_argument("--silence-s", type=float, default=2.0)
    ap.add_argument("--discovery-timeout-s", type=float, default=30.0)
    a = ap.parse_args()

    scans = [scan_of(json.loads(line)) for line in open(a.scans) if line.strip()]
    need = a.first + 2 * a.more
    if len(scans) < need:
        sys.exit(f"peer: {a.scans} has {len(scans)} scans, {need} needed")
    t_start = time.monotonic()
    dp = DomainParticipant(a.domain)
    scan_w = DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=SENSOR_QOS)
    target_w = DataWriter(dp, Topic(dp, "rt/idtrack/follow_target", String), qos=TARGET_QOS)
    cmd_r = DataReader(dp, Topic(dp, "rt/cmd_vel", Twist), qos=KEEP_ALL)
    state_r = DataReader(dp, Topic(dp, "rt/idtrack/follow_state", String), qos=KEEP_ALL)
    diag_r = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=KEEP_ALL)
    wait_matched([("/scan subscription", scan_w), ("/idtrack/follow_target subscription", target_w),
                  ("/cmd_vel publisher", cmd_r), ("/idtrack/follow_state publisher", state_r)],
                 a.discovery_timeout_s)
    time.sleep(0.5)
    events = []

    def now():
        return time.monotonic() - t_start

    def take():
        for m in cmd_r.take(N=256):
            if isinstance(m, Twist):
                events.append([now(), "twist", m.linear.x, m.angular.z])
        for m in state_r.take(N=256):
            if isinstance(m, String):
                events.append([now(), "state", json.loads(m.data)])
        for m in diag_r.take(N=16):
            if isinstance(m, DiagnosticArray) and m.status:
                events.append([now(), "diag", {kv.key: kv.value for kv in m.status[0].values}])

    def wait(s):
        t0 = time.monotonic()
        while time.monotonic() - t0 < s:
            take()
            time.sleep(0.005)

    def publish(batch):
        for s in batch:
            scan_w.write(s)
            wait(1.0 / a.rate_hz)

    events.append([now(), "mark", "first_scan"])
    publish(scans[:a.first])
    events.append([now(), "mark", "last_scan_1"])
    wait(a.silence_s)
    target_w.write(String(data=a.target))
    events.append([now(), "mark", "target_set"])
    wait(0.3)
    events.append([now(), "mark", "scans_3_start"])
    publish(scans[a.first:a.first + a.more])
    wait(0.2)
    target_w.write(String(data=""))
    events.append([now(), "mark", "target_cleared"])
    wait(0.5)
    events.append([now(), "mark", "scans_4_start"])
    publish(scans[a.first + a.more:a.first + 2 * a.more])
    wait(1.0)
    events.append([now(), "mark", "end"])
    with open(a.out, "w") as f:
        json.dump({"events": events, "phase1_scans": a.first, "phase3_scans": a.more,
                   "phase4_scans": a.more}, f)
    n = sum(e[1] == "twist" for e in events)
    print(f"peer: {len(events)} events, {n} twists")


if __name__ == "__main__":
    main()
