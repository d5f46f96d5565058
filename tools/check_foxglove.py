#!/usr/bin/env python3
"""Reads a Foxglove MCAP file written by infraloc with an independent reader (the Python `mcap`
package) and decodes every message of every channel.

Checks, per message: the channel's message encoding is `json` and its schema `jsonschema`; the
payload parses as JSON; the fields Foxglove's schema of that name requires are present with the
right types (timestamps `{sec, nsec}` with `0 <= nsec < 1e9`, finite numbers, a 9-element
covariance, unit quaternions); log times never decrease per channel. Prints one JSON object
`{"channels": {topic: {"schema": name, "messages": n}}, "messages": total}` and exits 0, or
prints what is wrong and exits 1.

    python3 tools/check_foxglove.py OUT.mcap

Run by crates/cli/tests/foxglove.rs in the venv .ci/run creates (pip install mcap).
"""

import json
import math
import sys

from mcap.reader import make_reader


def fail(msg):
    print(f"check_foxglove: {msg}", file=sys.stderr)
    sys.exit(1)


def number(v, where):
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        fail(f"{where}: expected a finite number, got {v!r}")


def time(v, where):
    if not isinstance(v, dict) or set(v) != {"sec", "nsec"}:
        fail(f"{where}: expected {{sec, nsec}}, got {v!r}")
    if not (isinstance(v["sec"], int) and 0 <= v["sec"] < 2**32):
        fail(f"{where}.sec: {v['sec']!r}")
    if not (isinstance(v["nsec"], int) and 0 <= v["nsec"] < 10**9):
        fail(f"{where}.nsec: {v['nsec']!r}")


def vec3(v, where):
    for k in ("x", "y", "z"):
        number(v.get(k), f"{where}.{k}")


def quat(v, where):
    for k in ("x", "y", "z", "w"):
        number(v.get(k), f"{where}.{k}")
    n = math.sqrt(sum(v[k] ** 2 for k in ("x", "y", "z", "w")))
    if abs(n - 1.0) > 1e-6:
        fail(f"{where}: not a unit quaternion (norm {n})")


def pose(v, where):
    vec3(v["position"], f"{where}.position")
    quat(v["orientation"], f"{where}.orientation")


def color(v, where):
    for k in ("r", "g", "b", "a"):
        number(v.get(k), f"{where}.{k}")
        if not 0.0 <= v[k] <= 1.0:
            fail(f"{where}.{k}: {v[k]} outside [0, 1]")


def string(v, where):
    if not isinstance(v, str):
        fail(f"{where}: expected a string, got {v!r}")


def location_fix(m, w):
    time(m["timestamp"], f"{w}.timestamp")
    string(m["frame_id"], f"{w}.frame_id")
    number(m["latitude"], f"{w}.latitude")
    number(m["longitude"], f"{w}.longitude")
    if not (-90 <= m["latitude"] <= 90 and -180 <= m["longitude"] <= 180):
        fail(f"{w}: latitude / longitude out of range")
    number(m["altitude"], f"{w}.altitude")
    cov = m["position_covariance"]
    if len(cov) != 9:
        fail(f"{w}.position_covariance: {len(cov)} elements, expected 9")
    for i, c in enumerate(cov):
        number(c, f"{w}.position_covariance[{i}]")
    if m["position_covariance_type"] not in (0, 1, 2, 3):
        fail(f"{w}.position_covariance_type: {m['position_covariance_type']!r}")


def frame_transform(m, w):
    time(m["timestamp"], f"{w}.timestamp")
    string(m["parent_frame_id"], f"{w}.parent_frame_id")
    string(m["child_frame_id"], f"{w}.child_frame_id")
    vec3(m["translation"], f"{w}.translation")
    quat(m["rotation"], f"{w}.rotation")


def scene_update(m, w):
    for i, d in enumerate(m["deletions"]):
        time(d["timestamp"], f"{w}.deletions[{i}].timestamp")
        if d["type"] not in (0, 1):
            fail(f"{w}.deletions[{i}].type: {d['type']!r}")
        string(d["id"], f"{w}.deletions[{i}].id")
    for i, e in enumerate(m["entities"]):
        we = f"{w}.entities[{i}]"
        time(e["timestamp"], f"{we}.timestamp")
        time(e["lifetime"], f"{we}.lifetime")
        string(e["frame_id"], f"{we}.frame_id")
        string(e["id"], f"{we}.id")
        if not isinstance(e["frame_locked"], bool):
            fail(f"{we}.frame_locked")
        for kind in ("cubes", "spheres"):
            for j, p in enumerate(e[kind]):
                pose(p["pose"], f"{we}.{kind}[{j}].pose")
                vec3(p["size"], f"{we}.{kind}[{j}].size")
                if min(p["size"].values()) < 0:
                    fail(f"{we}.{kind}[{j}].size: negative")
                color(p["color"], f"{we}.{kind}[{j}].color")
        for j, t in enumerate(e["texts"]):
            pose(t["pose"], f"{we}.texts[{j}].pose")
            string(t["text"], f"{we}.texts[{j}].text")
            color(t["color"], f"{we}.texts[{j}].color")
        for kind in ("arrows", "cylinders", "lines", "triangles", "models", "metadata"):
            if not isinstance(e[kind], list):
                fail(f"{we}.{kind}: expected a list")


CHECKS = {
    "foxglove.LocationFix": location_fix,
    "foxglove.FrameTransform": frame_transform,
    "foxglove.SceneUpdate": scene_update,
}


def main():
    if len(sys.argv) != 2:
        fail("usage: check_foxglove.py FILE.mcap")
    channels = {}
    last = {}
    total = 0
    with open(sys.argv[1], "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        if summary is None:
            fail("no summary section (the file was not finished)")
        for schema, channel, message in reader.iter_messages():
            w = f"{channel.topic} message {message.sequence}"
            if channel.message_encoding != "json":
                fail(f"{w}: message encoding {channel.message_encoding!r}, expected json")
            if schema is None or schema.encoding != "jsonschema":
                fail(f"{w}: schema encoding not jsonschema")
            json.loads(schema.data)  # the schema itself is JSON
            check = CHECKS.get(schema.name)
            if check is None:
                fail(f"{w}: unexpected schema {schema.name!r}")
            try:
                check(json.loads(message.data), w)
            except (KeyError, TypeError, ValueError) as e:
                fail(f"{w}: cannot decode as {schema.name}: {e!r}")
            if message.log_time < last.get(channel.id, 0):
                fail(f"{w}: log time goes back")
            last[channel.id] = message.log_time
            c = channels.setdefault(channel.topic, {"schema": schema.name, "messages": 0})
            c["messages"] += 1
            total += 1
        declared = {c.topic for c in summary.channels.values()}
        if declared != set(channels):
            fail(f"channels without messages: {sorted(declared - set(channels))}")
    print(json.dumps({"channels": channels, "messages": total}))


if __name__ == "__main__":
    main()
