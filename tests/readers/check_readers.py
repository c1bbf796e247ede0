"""Reads one Comeback run folder with readers other people wrote: Python
`mcap` for run.mcap, `gpxpy` for the GPX track, `fastkml` for the KML and
the standard `csv` module for the telemetry CSV. Run by scripts/test-readers
after it made the run and its exports; prints "N passed, N failed".

usage: check_readers.py RUN_DIR TRACK.gpx TRACK.kml TELEMETRY.csv
"""

import csv
import io
import json
import sys
import traceback

import gpxpy
from fastkml import kml
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from mcap.records import Message, Channel

run_dir, gpx_path, kml_path, csv_path = sys.argv[1:5]
summary = json.load(open(f"{run_dir}/summary.json"))
ticks = summary["ticks"]
record_path = f"{run_dir}/run.mcap"

FOXGLOVE = {
    "/log": "foxglove.Log",
    "/camera/jpeg": "foxglove.CompressedImage",
    "/position/estimate": "foxglove.LocationFix",
    "/position/gps": "foxglove.LocationFix",
    "/position/beacon": "foxglove.LocationFix",
    "/position/sim_truth": "foxglove.LocationFix",
}
OURS = {
    "/controller/input": "comeback.ControllerInput",
    "/controller/output": "comeback.ControllerOutput",
    "/telemetry": "comeback.Telemetry",
    "/summary": "comeback.Summary",
}


def mcap_channels_schemas_and_counts():
    with open(record_path, "rb") as f:
        reader = make_reader(f)
        s = reader.get_summary()
        assert s is not None, "no summary section"
        topics = {c.topic: s.schemas[c.schema_id] for c in s.channels.values()}
        for topic, name in {**FOXGLOVE, **OURS}.items():
            assert topic in topics, f"no channel {topic}"
            assert topics[topic].name == name, (topic, topics[topic].name)
            assert topics[topic].encoding == "jsonschema"
            json.loads(topics[topic].data)
        for c in s.channels.values():
            assert c.message_encoding == "json", c
        counts = {s.channels[i].topic: n for i, n in s.statistics.channel_message_counts.items()}
        for topic in ["/controller/input", "/controller/output", "/telemetry"]:
            assert counts[topic] == ticks, (topic, counts[topic], ticks)
        assert counts["/summary"] == 1
        assert counts.get("/camera/jpeg", 0) > 0, "no camera frame"
        assert len(s.chunk_indexes) > 1, "one chunk only"
        seen = {}
        for schema, channel, message in reader.iter_messages():
            value = json.loads(message.data)
            seen[channel.topic] = seen.get(channel.topic, 0) + 1
            if channel.topic == "/log":
                assert value["level"] in range(0, 6) and isinstance(value["message"], str)
            if channel.topic == "/position/estimate":
                assert -90 <= value["latitude"] <= 90 and len(value["position_covariance"]) == 9
        assert seen == {t: n for t, n in counts.items() if n}, (seen, counts)


def mcap_truncated_still_reads():
    data = open(record_path, "rb").read()
    cut = data[: len(data) // 2]
    inputs = 0
    try:
        for record in StreamReader(io.BytesIO(cut)).records:
            if isinstance(record, Message):
                inputs += 1
    except Exception:
        pass  # the cut-off chunk: everything before it has been read
    assert 0 < inputs, "nothing read from the first half"


def gpx_track_times_and_waypoints():
    g = gpxpy.parse(open(gpx_path))
    assert [w.name for w in g.waypoints] == ["CanSat estimate", "Pickup", "Flag"], g.waypoints
    assert len(g.tracks) == 1
    segments = g.tracks[0].segments
    assert len(segments) >= len(summary["phases"]), (len(segments), summary["phases"])
    points = [p for s in segments for p in s.points]
    assert len(points) >= summary["mission_time_s"] * 0.5, len(points)
    assert all(p.time is not None and p.elevation is not None for p in points)
    times = [p.time for p in points]
    assert times == sorted(times)


def kml_parses():
    doc = kml.KML.from_string(open(kml_path, "rb").read())
    text = open(kml_path).read()
    assert doc is not None and text.count("<Placemark>") >= 4


def csv_header_and_one_row_per_tick():
    rows = list(csv.reader(open(csv_path, newline="")))
    header = rows[0]
    assert header[:3] == ["tick", "t_s", "time_utc"], header
    assert len(rows) - 1 == ticks, (len(rows) - 1, ticks)
    assert all(len(r) == len(header) for r in rows)
    assert [int(r[0]) for r in rows[1:]] == list(range(ticks))


checks = [
    mcap_channels_schemas_and_counts,
    mcap_truncated_still_reads,
    gpx_track_times_and_waypoints,
    kml_parses,
    csv_header_and_one_row_per_tick,
]
passed = failed = 0
for check in checks:
    try:
        check()
        passed += 1
        print(f"ok {check.__name__}")
    except Exception:
        failed += 1
        print(f"FAILED {check.__name__}")
        traceback.print_exc()
print(f"{passed} passed, {failed} failed")
sys.exit(1 if failed else 0)
