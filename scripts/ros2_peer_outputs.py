#!/usr/bin/env python3
"""A ROS 2 peer on Cyclone DDS for the test of `idtrack node`'s person outputs
(crates/idtrack-cli/tests/cli/node_outputs_cli.rs): publishes laser scans on `rt/scan` (best
effort, one at a time, each waiting for its `People` on `rt/people`, as ros2_peer.py does) and
records what the node says about the same people elsewhere:

* `rt/humans/persons/tracked` (hri_msgs/IdsList), every message;
* `rt/tf`, the transforms whose child frame starts with `person_`;
* `rt/idtrack/markers` (visualization_msgs/MarkerArray), every message;
* for the first person id seen, `rt/humans/persons/<id>/anonymous` (std_msgs/Bool, latched: the
  reader is made only once the id has been announced, so only a transient-local writer reaches
  it) and `.../location_confidence` (std_msgs/Float32).

    ros2_peer_outputs.py --domain D --scans scans.jsonl --out outputs.jsonl

Each output line is one of {"people": ...}, {"tracked": ...}, {"tf": ...}, {"markers": ...},
with the message's stamp; the last line is {"summary": {...}} with the per-person readers'
samples."""

import argparse
import json
import time

from cyclonedds.core import Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.core import Policy

from ros2_msgs import Bool, Float32, IdsList, LaserScan, MarkerArray, People, TFMessage
from ros2_peer import PEOPLE_QOS, RELIABLE, SENSOR_QOS, person_json, scan_of, wait_matched

LATCHED_QOS = Qos(RELIABLE, Policy.Durability.TransientLocal, Policy.History.KeepLast(1))


def stamp(h):
    return [h.stamp.sec, h.stamp.nanosec]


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
    people = DataReader(dp, Topic(dp, "rt/people", People), qos=PEOPLE_QOS)
    tracked = DataReader(dp, Topic(dp, "rt/humans/persons/tracked", IdsList), qos=PEOPLE_QOS)
    tf = DataReader(dp, Topic(dp, "rt/tf", TFMessage), qos=PEOPLE_QOS)
    markers = DataReader(dp, Topic(dp, "rt/idtrack/markers", MarkerArray), qos=PEOPLE_QOS)
    wait_matched([("/scan subscription", writer), ("/people publisher", people),
                  ("/humans/persons/tracked publisher", tracked), ("/tf publisher", tf),
                  ("/idtrack/markers publisher", markers)], a.discovery_timeout_s)

    log = []
    answered = set()
    person = {}  # the first id's readers and what they got

    def take():
        for m in people.take(N=64):
            if isinstance(m, People):
                answered.add(tuple(stamp(m.header)))
                log.append({"people": {"stamp": stamp(m.header), "frame_id": m.header.frame_id,
                                       "people": [person_json(p) for p in m.people]}})
        for m in tracked.take(N=64):
            if isinstance(m, IdsList):
                log.append({"tracked": {"stamp": stamp(m.header), "frame_id": m.header.frame_id,
                                        "ids": list(m.ids)}})
                if not person and m.ids:
                    pid = m.ids[0]
                    base = f"rt/humans/persons/{pid}"
                    person.update(
                        id=pid,
                        anonymous=DataReader(dp, Topic(dp, f"{base}/anonymous", Bool), qos=LATCHED_QOS),
                        confidence=DataReader(dp, Topic(dp, f"{base}/location_confidence", Float32),
                                              qos=PEOPLE_QOS),
                        anonymous_got=[], confidence_got=[])
        for m in tf.take(N=64):
            if isinstance(m, TFMessage):
                ts = [{"stamp": stamp(t.header), "parent": t.header.frame_id, "child": t.child_frame_id,
                       "xyz": [t.transform.translation.x, t.transform.translation.y,
                               t.transform.translation.z]}
                      for t in m.transforms if t.child_frame_id.startswith("person_")]
                if ts:
                    log.append({"tf": ts})
        for m in markers.take(N=64):
            if isinstance(m, MarkerArray):
                log.append({"markers": [{"stamp": stamp(k.header), "frame_id": k.header.frame_id,
                                         "ns": k.ns, "id": k.id, "type": k.type, "action": k.action,
                                         "xyz": [k.pose.position.x, k.pose.position.y, k.pose.position.z],
                                         "text": k.text, "color": [k.color.r, k.color.g, k.color.b]}
                                        for k in m.markers]})
        if person:
            person["anonymous_got"] += [m.data for m in person["anonymous"].take(N=16) if isinstance(m, Bool)]
            person["confidence_got"] += [m.data for m in person["confidence"].take(N=64)
                                         if isinstance(m, Float32)]

    missing = 0
    for s in scans:
        key = (s.header.stamp.sec, s.header.stamp.nanosec)
        writer.write(s)
        t0 = time.monotonic()
        while key not in answered:
            if time.monotonic() - t0 > a.answer_timeout_s:
                missing += 1
                break
            take()
            time.sleep(0.0005)
    # The outputs of the last scan follow its People; the latched value reaches a late reader.
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.0:
        take()
        time.sleep(0.05)

    with open(a.out, "w") as out:
        for line in log:
            out.write(json.dumps(line, allow_nan=True) + "\n")
        summary = {"scans_sent": len(scans), "missing": missing, "person_id": person.get("id"),
                   "anonymous": person.get("anonymous_got"),
                   "location_confidence": person.get("confidence_got")}
        out.write(json.dumps({"summary": summary}) + "\n")
    print(f"peer: {len(scans)} scans, {missing} missing, person {summary['person_id']}: "
          f"anonymous {summary['anonymous']}, {len(summary['location_confidence'] or [])} confidences")


if __name__ == "__main__":
    main()
