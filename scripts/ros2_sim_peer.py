#!/usr/bin/env python3
"""A ROS 2 peer on Cyclone DDS for the `idtrack sim --ros2` bridge test
(crates/idtrack-cli/tests/cli/sim_ros2_cli.rs): it drives the simulated robot the way a navigation
stack does and watches what the bridge publishes.

It waits for the bridge (its /cmd_vel subscription, its /odom, /scan, /clock publishers), reads
the latched mounts on rt/tf_static (reliable, transient local, as tf2's static listener), then
publishes geometry_msgs/Twist on rt/cmd_vel at 20 Hz for --drive-s seconds, then nothing, and
records every odometry message and the scan and clock counts until --watch-s more seconds have
passed.

    ros2_sim_peer.py --domain D --linear 0.3 --angular 0.2 --drive-s 3 --watch-s 3 --out out.json

out.json: {"odom": [[sec, x, y, yaw, vx, wz, wall_s], ...], "drive_start_wall_s", "drive_end_wall_s",
"drive_start_sim_s", "drive_end_sim_s", "scans", "clock": [first, last] (seconds), "tf_static":
[[parent, child, x, y, z], ...], "scan_frame"}; wall times count from the peer's start."""

import argparse
import json
import math
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from ros2_msgs import Clock, LaserScan, Odometry, TFMessage, Twist, Vector3
from ros2_peer import wait_matched

RELIABLE = Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
SENSOR_QOS = Qos(Policy.Reliability.BestEffort, Policy.Durability.Volatile, Policy.History.KeepLast(50))
KEEP_ALL = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepAll)
TF_STATIC_QOS = Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(100))
CMD_QOS = Qos(RELIABLE, Policy.Durability.Volatile, Policy.History.KeepLast(10))


def yaw_of(q):
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--linear", type=float, required=True)
    ap.add_argument("--angular", type=float, required=True)
    ap.add_argument("--drive-s", type=float, required=True)
    ap.add_argument("--watch-s", type=float, required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--discovery-timeout-s", type=float, default=30.0)
    a = ap.parse_args()

    t_start = time.monotonic()
    dp = DomainParticipant(a.domain)
    cmd = DataWriter(dp, Topic(dp, "rt/cmd_vel", Twist), qos=CMD_QOS)
    odom = DataReader(dp, Topic(dp, "rt/odom", Odometry), qos=KEEP_ALL)
    scan = DataReader(dp, Topic(dp, "rt/scan", LaserScan), qos=SENSOR_QOS)
    clock = DataReader(dp, Topic(dp, "rt/clock", Clock), qos=KEEP_ALL)
    tf_static = DataReader(dp, Topic(dp, "rt/tf_static", TFMessage), qos=TF_STATIC_QOS)
    wait_matched([("/cmd_vel subscription", cmd), ("/odom", odom), ("/scan", scan), ("/clock", clock),
                  ("/tf_static", tf_static)], a.discovery_timeout_s, who="bridge")

    poses, clocks, mounts = [], [], []
    scans = 0
    scan_frame = None
    sim_now = [0.0]

    def take():
        nonlocal scans, scan_frame
        for m in odom.take(N=256):
            if isinstance(m, Odometry):
                p = m.pose.pose
                t = m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec
                sim_now[0] = max(sim_now[0], t)
                poses.append([t, p.position.x, p.position.y, yaw_of(p.orientation),
                              m.twist.twist.linear.x, m.twist.twist.angular.z, time.monotonic() - t_start])
        for m in scan.take(N=256):
            if isinstance(m, LaserScan):
                scans += 1
                scan_frame = m.header.frame_id
        for m in clock.take(N=256):
            if isinstance(m, Clock):
                clocks.append(m.clock.sec + 1e-9 * m.clock.nanosec)
        for m in tf_static.take(N=16):
            if isinstance(m, TFMessage):
                for t in m.transforms:
                    v = t.transform.translation
                    mounts.append([t.header.frame_id, t.child_frame_id, v.x, v.y, v.z])

    # A second of standing still first: the robot must not move without commands.
    t0 = time.monotonic()
    while time.monotonic() - t0 < 1.0:
        take()
        time.sleep(0.01)
    twist = Twist(linear=Vector3(x=a.linear, y=0.0, z=0.0), angular=Vector3(x=0.0, y=0.0, z=a.angular))
    drive_start = time.monotonic() - t_start
    drive_start_sim = sim_now[0]
    next_cmd = time.monotonic()
    while time.monotonic() - t_start - drive_start < a.drive_s:
        if time.monotonic() >= next_cmd:
            cmd.write(twist)
            next_cmd += 0.05
        take()
        time.sleep(0.005)
    drive_end = time.monotonic() - t_start
    drive_end_sim = sim_now[0]
    while time.monotonic() - t_start - drive_end < a.watch_s:
        take()
        time.sleep(0.01)
    take()
    out = {"odom": poses, "drive_start_wall_s": drive_start, "drive_end_wall_s": drive_end,
           "drive_start_sim_s": drive_start_sim, "drive_end_sim_s": drive_end_sim, "scans": scans,
           "clock": [clocks[0], clocks[-1]] if clocks else None, "clock_messages": len(clocks),
           "tf_static": mounts, "scan_frame": scan_frame}
    with open(a.out, "w") as f:
        json.dump(out, f)
    print(f"peer: {len(poses)} odometry, {scans} scans, {len(clocks)} clock, {len(mounts)} mounts; "
          f"drove {drive_start_sim:.2f}..{drive_end_sim:.2f} s sim")


if __name__ == "__main__":
    main()
