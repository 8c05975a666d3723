"""Reads an idtrack recording with the reference MCAP implementation (Python `mcap` and
`mcap-ros1-support`, by Foxglove) and checks it against a JSON description of what was written.

The ROS1 channels are decoded from the schema text stored in the file, the way Foxglove decodes
them, so this checks that our `.msg` definitions and the serialisation agree. JSON channels are
validated against the JSON Schema stored in the file.

usage: python3 check_run.py RUN.mcap EXPECTED.json ; prints `ok N` on success, exits 1 otherwise.
"""
import json
import math
import sys

import jsonschema
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory


def close(a, b):
    if isinstance(b, float) and math.isnan(b):
        return isinstance(a, float) and math.isnan(a)
    return a == b


def main(path, expected_path):
    expected = json.load(open(expected_path))
    seen = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None, "no summary"
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            topic = channel.topic
            seen.setdefault(topic, []).append(message.log_time)
            if channel.message_encoding == "json":
                assert schema.encoding == "jsonschema", schema.encoding
                jsonschema.validate(json.loads(message.data), json.loads(schema.data))
        ros1_topics = [c.topic for c in summary.channels.values() if c.message_encoding == "ros1"]
        for schema, channel, message, ros in reader.iter_decoded_messages(
            topics=ros1_topics, log_time_order=True
        ):
            e = expected.get(channel.topic)
            if e is None:
                continue
            k = e.setdefault("_i", 0)
            e["_i"] = k + 1
            want = e["messages"][k]
            if channel.topic == "/scan":
                assert ros.header.frame_id == "laser", ros.header.frame_id
                assert ros.header.stamp.to_nsec() == want["stamp"], (ros.header.stamp, want)
                assert len(ros.ranges) == len(want["ranges"])
                for a, b in zip(ros.ranges, want["ranges"]):
                    assert close(a, b), (a, b)
                assert abs(ros.angle_min - want["angle_min"]) < 1e-6
            elif channel.topic.endswith("image_raw"):
                assert (ros.width, ros.height, ros.encoding) == (want["width"], want["height"], want["encoding"])
                assert ros.step * ros.height == len(ros.data)
                assert ros.header.stamp.to_nsec() == want["stamp"]
            elif channel.topic.endswith("camera_info"):
                assert (ros.width, ros.height) == (want["width"], want["height"])
                assert abs(ros.K[0] - want["fx"]) < 1e-9 and abs(ros.K[5] - want["cy"]) < 1e-9
                assert list(ros.P[:3]) == [ros.K[0], 0.0, ros.K[2]]
            elif channel.topic == "/cmd_vel":
                assert (ros.linear.x, ros.angular.z) == (want["linear"], want["angular"])
            elif channel.topic == "/tf":
                (t,) = ros.transforms
                assert (t.header.frame_id, t.child_frame_id) == ("world", "base_link")
                assert abs(t.transform.translation.x - want["x"]) < 1e-12
                q = t.transform.rotation
                yaw = 2 * math.atan2(q.z, q.w)
                assert abs(math.remainder(yaw - want["theta"], 2 * math.pi)) < 1e-9
            elif channel.topic == "/tf_static":
                children = [t.child_frame_id for t in ros.transforms]
                assert children == ["laser", "camera_color_optical_frame"], children
                for t, z in zip(ros.transforms, want["z"]):
                    assert t.header.frame_id == "base_link"
                    assert abs(t.transform.translation.z - z) < 1e-12
                # The optical z axis (forward) is base x tilted down by the pitch: R * (0, 0, 1).
                q = ros.transforms[1].transform.rotation
                fwd = (2 * (q.x * q.z + q.w * q.y), 2 * (q.y * q.z - q.w * q.x), 1 - 2 * (q.x**2 + q.y**2))
                p = want["camera_pitch"]
                assert max(abs(a - b) for a, b in zip(fwd, (math.cos(p), 0.0, -math.sin(p)))) < 1e-9, fwd
            elif channel.topic == "/odom":
                assert ros.child_frame_id == "base_link"
                assert abs(ros.pose.pose.position.x - want["x"]) < 1e-12
                yaw = 2 * math.atan2(ros.pose.pose.orientation.z, ros.pose.pose.orientation.w)
                assert abs(math.remainder(yaw - want["theta"], 2 * math.pi)) < 1e-9
    for topic, e in expected.items():
        n = len(e["messages"])
        assert len(seen.get(topic, [])) == n, (topic, len(seen.get(topic, [])), n)
        assert e.get("_i", 0) in (0, n), (topic, e.get("_i"), n)
    for topic, times in seen.items():
        assert times == sorted(times), topic
    print("ok", sum(len(t) for t in seen.values()))


if __name__ == "__main__":
    try:
        main(sys.argv[1], sys.argv[2])
    except AssertionError as e:
        print("FAILED", repr(e))
        sys.exit(1)
