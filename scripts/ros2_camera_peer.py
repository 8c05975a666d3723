#!/usr/bin/env python3
"""A ROS 2 camera-and-laser peer on Cyclone DDS for `idtrack node`'s camera tests
(crates/idtrack-cli/tests/cli/node_camera.rs) and benchmark (`scripts/bench_node.sh`).

Replay (--stream): publishes a recording's messages the way a robot's drivers do, the RealSense
ROS 2 wrapper's topics included, and records what the node answers:
  rt/scan (LaserScan), rt/odom (Odometry), rt/camera/camera/color/camera_info (CameraInfo),
  rt/camera/camera/aligned_depth_to_color/image_raw and rt/camera/camera/color/image_raw (Image),
all best effort but odometry. Each step's camera messages go first, then its scan, which waits for
its answer (or --answer-timeout-s); --realtime paces the steps at the recording's rate. --freeze-after-s T stops the colour images T seconds into the
recording while the laser goes on (a frozen camera). --bad-images sends, after the camera info,
an image of an encoding the node does not take (yuv422), one whose data is shorter than step x
height, and one of 641 x 480 (over the node's max_image_pixels when the test sets it to 640 x
480).

--wait-faces: before the replay, sends the camera info and a black colour image (stamped a
second before the recording) every 0.2 s until the node's `idtrack: camera` status says its face
networks are ready (they load on the node's worker as it starts), so a slow machine's load time is not
mistaken for the node missing names; the black images are counted as `warmup_images`.

--stream FILE: records of <u8 kind><i64 stamp ns><u32 length><CDR payload with its 4-byte header>,
kind 0 scan, 1 odometry, 2 camera info, 3 depth, 4 colour, in the order to publish.

Benchmark (--bench-s S): the stream's scans at 12 Hz and its first colour image (640 x 480) at
30 Hz for S seconds, stamped now, not waiting for answers; every People's arrival is timed
against its scan's send (peer-side scan-to-/people latency).

--out: one JSON line per People ({"sec", "nanosec", "frame_id", "people": [{"name", "position",
"tags"}]}) or report ({"diagnostics": [{"name", "level", "message", "values"}]}); last line
{"summary": {...}}."""

import argparse
import json
import struct
import sys
import threading
import time

from cyclonedds._clayer import ddspy_write
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from ros2_msgs import CameraInfo, DiagnosticArray, Header, Image, LaserScan, Odometry, People, Time
from ros2_peer import ODOM_QOS, PEOPLE_QOS, SENSOR_QOS, wait_matched

KINDS = {0: LaserScan, 1: Odometry, 2: CameraInfo, 3: Image, 4: Image}
CAM = "rt/camera/camera"


def read_stream(path):
    out = []
    with open(path, "rb") as f:
        while head := f.read(13):
            kind, ns, n = struct.unpack("<BqI", head)
            out.append((kind, ns, KINDS[kind].deserialize(f.read(n))))
    return out


def diagnostics_json(m):
    return [{"name": s.name, "level": s.level, "message": s.message,
             "values": {kv.key: kv.value for kv in s.values}} for s in m.status]


def people_json(m):
    return {"sec": m.header.stamp.sec, "nanosec": m.header.stamp.nanosec, "frame_id": m.header.frame_id,
            "people": [{"name": p.name, "position": [p.position.x, p.position.y, p.position.z],
                        "tags": dict(zip(p.tagnames, p.tags))} for p in m.people]}


def stamp_of(ns):
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--stream", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--discovery-timeout-s", type=float, default=30.0)
    ap.add_argument("--answer-timeout-s", type=float, default=5.0)
    ap.add_argument("--freeze-after-s", type=float)
    ap.add_argument("--bad-images", action="store_true")
    ap.add_argument("--realtime", action="store_true",
                    help="pace the replay at the recording's rate (else as fast as the answers come)")
    ap.add_argument("--bench-s", type=float)
    ap.add_argument("--wait-faces", action="store_true")
    ap.add_argument("--faces-timeout-s", type=float, default=120.0)
    ap.add_argument("--settle-s", type=float, default=2.0,
                    help="after the last scan, how long to wait for late faces and the last report")
    a = ap.parse_args()

    msgs = read_stream(a.stream)
    dp = DomainParticipant(a.domain)
    w = {
        0: DataWriter(dp, Topic(dp, "rt/scan", LaserScan), qos=SENSOR_QOS),
        1: DataWriter(dp, Topic(dp, "rt/odom", Odometry), qos=ODOM_QOS),
        2: DataWriter(dp, Topic(dp, f"{CAM}/color/camera_info", CameraInfo), qos=SENSOR_QOS),
        3: DataWriter(dp, Topic(dp, f"{CAM}/aligned_depth_to_color/image_raw", Image), qos=SENSOR_QOS),
        4: DataWriter(dp, Topic(dp, f"{CAM}/color/image_raw", Image), qos=SENSOR_QOS),
    }
    reader = DataReader(dp, Topic(dp, "rt/people", People), qos=PEOPLE_QOS)
    diag = DataReader(dp, Topic(dp, "rt/diagnostics", DiagnosticArray), qos=PEOPLE_QOS)
    kinds_used = {k for k, _, _ in msgs}
    wait_matched([(f"subscription of kind {k}", w[k]) for k in sorted(kinds_used)]
                 + [("/people", reader), ("/diagnostics", diag)], a.discovery_timeout_s)
    time.sleep(0.5)  # the node matches our writers too: best-effort samples before that are lost

    log = []
    answered = set()
    arrival = {}
    lock = threading.Lock()

    def take():
        with lock:
            for m in reader.take(N=64):
                if isinstance(m, People):
                    s = (m.header.stamp.sec, m.header.stamp.nanosec)
                    answered.add(s)
                    arrival.setdefault(s, time.monotonic())
                    log.append(people_json(m))
            for m in diag.take(N=16):
                if isinstance(m, DiagnosticArray):
                    log.append({"diagnostics": diagnostics_json(m)})

    warmup = wait_faces(a, msgs, w, diag) if a.wait_faces else 0
    summary = {}
    if a.bench_s:
        summary = bench(a, msgs, w, take, arrival)
    else:
        summary = replay(a, msgs, w, take, answered)
    summary["warmup_images"] = warmup
    t0 = time.monotonic()
    while time.monotonic() - t0 < a.settle_s:
        take()
        time.sleep(0.02)
    with open(a.out, "w") as out:
        for m in log:
            out.write(json.dumps(m, allow_nan=True) + "\n")
        out.write(json.dumps({"summary": summary}) + "\n")
    print(f"peer: {summary}")


def wait_faces(a, msgs, w, diag):
    info = next(m for k, _, m in msgs if k == 2)
    first = msgs[0][1] - 1_000_000_000
    h = Header(stamp=stamp_of(first), frame_id=info.header.frame_id)
    info.header = h
    black = Image(header=h, height=info.height, width=info.width, encoding="rgb8", is_bigendian=0,
                  step=info.width * 3, data=bytes(info.width * info.height * 3))
    sent = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < a.faces_timeout_s:
        w[2].write(info)
        time.sleep(0.01)
        w[4].write(black)
        sent += 1
        time.sleep(0.2)
        for m in diag.take(N=16):
            if isinstance(m, DiagnosticArray):
                for st in m.status:
                    if any(kv.key == "face networks" and kv.value == "ready" for kv in st.values):
                        return sent
    sys.exit(f"peer: the node's face networks were not ready after {a.faces_timeout_s} s")


def replay(a, msgs, w, take, answered):
    t_first = msgs[0][1]
    sent = {k: 0 for k in KINDS}
    missing = 0
    frozen = 0
    bad_sent = 0
    wall0 = time.monotonic()
    for kind, ns, m in msgs:
        if a.realtime:
            time.sleep(max(0.0, wall0 + (ns - t_first) / 1e9 - time.monotonic()))
        if kind == 4 and a.freeze_after_s is not None and (ns - t_first) / 1e9 > a.freeze_after_s:
            frozen += 1
            continue
        w[kind].write(m)
        sent[kind] += 1
        if kind == 2 and a.bad_images and bad_sent == 0:
            h = Header(stamp=m.header.stamp, frame_id="camera_color_optical_frame")
            for bad in [Image(header=h, height=2, width=2, encoding="yuv422", is_bigendian=0, step=4,
                              data=[0] * 8),
                        Image(header=h, height=2, width=2, encoding="rgb8", is_bigendian=0, step=6,
                              data=[0] * 11),
                        Image(header=h, height=480, width=641, encoding="rgb8", is_bigendian=0,
                              step=641 * 3, data=bytes(641 * 3 * 480))]:
                w[4].write(bad)
                bad_sent += 1
                time.sleep(0.05)
        if kind != 0:
            time.sleep(0.002)
            continue
        stamp = (m.header.stamp.sec, m.header.stamp.nanosec)
        t0 = time.monotonic()
        while stamp not in answered:
            if time.monotonic() - t0 > a.answer_timeout_s:
                missing += 1
                break
            take()
            time.sleep(0.0005)
    return {"sent": {str(k): v for k, v in sent.items()}, "missing": missing, "frozen_images": frozen,
            "bad_images_sent": bad_sent}


class Restamped:
    """A message serialised once by Cyclone, then written with each new stamp patched into its
    header (bytes 4..12 after the encapsulation header): Python serialises a 640 x 480 image in
    about 50 ms, too slow for 30 Hz."""

    def __init__(self, writer, msg):
        self.writer = writer
        ser = msg.serialize()
        self.buf = bytearray(ser.ljust((len(ser) + 3) & ~3, b"\0"))

    def write(self, stamp):
        struct.pack_into("<iI", self.buf, 4, stamp.sec, stamp.nanosec)
        if ddspy_write(self.writer._ref, bytes(self.buf)) < 0:
            sys.exit("peer: write failed")


def bench(a, msgs, w, take, arrival):
    scans = [m for k, _, m in msgs if k == 0]
    info = Restamped(w[2], next(m for k, _, m in msgs if k == 2))
    image = Restamped(w[4], next(m for k, _, m in msgs if k == 4))
    depth = next((m for k, _, m in msgs if k == 3), None)
    depth = Restamped(w[3], depth) if depth is not None else None
    sent_at = {}
    t0 = time.monotonic()
    wall0 = time.time_ns()
    n_scan = n_img = 0
    next_scan = next_img = t0
    while time.monotonic() - t0 < a.bench_s:
        now = time.monotonic()
        stamp = stamp_of(wall0 + int((now - t0) * 1e9))
        if now >= next_img:
            info.write(stamp)
            image.write(stamp)
            if depth is not None:
                depth.write(stamp)
            n_img += 1
            # After a stall (this Python starved of CPU) the missed frames are skipped, as a
            # camera driver does: a burst of them would overflow the socket buffers.
            next_img = max(next_img + 1 / 30, now)
        if now >= next_scan:
            s = scans[n_scan % len(scans)]
            s.header.stamp = stamp
            sent_at[(stamp.sec, stamp.nanosec)] = time.monotonic()
            w[0].write(s)
            n_scan += 1
            next_scan += 1 / 12
        take()
        time.sleep(max(0.0, min(next_img, next_scan) - time.monotonic()))
    time.sleep(1.0)
    take()
    lat = sorted(arrival[s] - t for s, t in sent_at.items() if s in arrival)
    q = lambda p: round(1e3 * lat[min(len(lat) - 1, int(p * len(lat)))], 3) if lat else None
    sends = sorted(sent_at.values())
    interval = max((b - a for a, b in zip(sends, sends[1:])), default=0.0)
    return {"scans_sent": n_scan, "images_sent": n_img, "scans_answered": len(lat),
            "max_scan_interval_ms": round(1e3 * interval, 1),
            "scans_unanswered": n_scan - len(lat), "scan_to_people_p50_ms": q(0.5),
            "scan_to_people_p99_ms": q(0.99), "scan_to_people_max_ms": q(1.0)}


if __name__ == "__main__":
    main()
