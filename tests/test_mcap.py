"""MCAP twin of a recording (app/mcap_writer.py).

After `footlab run ... --mcap`, the MCAP file reads back with the `mcap` reader, every channel has a protobuf
schema (a self-describing FileDescriptorSet that names the message), the values equal those of the .rrd at
the same sim times, the link transforms are Foxglove FrameTransforms and the events Foxglove Logs, and rerun's
own MCAP reader decodes the channels (protobuf + foxglove decoders).

Does not test: Foxglove or PlotJuggler themselves (not installed here).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from app import recording

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    out = tmp_path_factory.mktemp("mcap")
    cp = subprocess.run([sys.executable, "-m", "app.cli", "run", "--scenario", "early_contact", "--set",
                         "board.step=2", "--duration", "3.3", "--mcap", "--json"], cwd=ROOT, capture_output=True,
                        text=True, timeout=300, env={**os.environ, "RERUN_ANALYTICS": "0",
                                                     "FOOTLAB_RECORDINGS_DIR": str(out)})
    assert cp.returncode == 0, cp.stderr
    res = json.loads(cp.stdout.strip().splitlines()[-1])
    msgs: dict[str, list] = defaultdict(list)
    with open(res["mcap"], "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        for _, channel, message, proto in reader.iter_decoded_messages():
            msgs[channel.topic].append((message.log_time, proto))
    chunks, _ = recording.read_chunks(res["recording"])
    return res, summary, msgs, chunks


def test_every_channel_has_a_protobuf_schema(run):
    _, summary, msgs, _ = run
    topics = {ch.topic for ch in summary.channels.values()}
    assert {"/lola/torso", "/lola/feet/left", "/lola/feet/right", "/lola/com", "/lola/tf", "/events"} <= topics
    for ch in summary.channels.values():
        assert ch.message_encoding == "protobuf"
        schema = summary.schemas[ch.schema_id]
        assert schema.encoding == "protobuf" and schema.data
        fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
        names = {f"{f.package}.{m.name}" for f in fds.file for m in f.message_type}
        assert schema.name in names, (ch.topic, schema.name)
        assert msgs[ch.topic], f"no messages on {ch.topic}"
    assert summary.schemas[[c for c in summary.channels.values() if c.topic == "/lola/tf"][0].schema_id].name \
        == "foxglove.FrameTransforms"


def _by_time(msgs, topic: str, field: str) -> dict[int, float]:
    return {t: getattr(p, field) for t, p in msgs[topic]}


@pytest.mark.parametrize("entity, col, topic, field", [
    ("/torso/incl/sagittal", 0, "/lola/torso", "incl_sagittal_measured"),
    ("/torso/incl/frontal", 0, "/lola/torso", "incl_frontal_measured"),
    ("/feet/right/F_z", 0, "/lola/feet/right", "F_z_desired"),
    ("/feet/right/F_z", 1, "/lola/feet/right", "F_z_measured"),
    ("/feet/left/T_y", 1, "/lola/feet/left", "T_y_measured"),
    ("/feet/right/code", 1, "/lola/feet/right", "code_enhanced"),
    ("/feet/right/a_ec", 0, "/lola/feet/right", "a_ec"),
    ("/com/height", 0, "/lola/com", "height_measured"),
])
def test_values_match_the_rrd(run, entity, col, topic, field):
    res, _, msgs, chunks = run
    t, v = recording.scalar_series(chunks, entity)
    assert len(t) > 10
    m = _by_time(msgs, topic, field)
    assert len(m) == round(res["sim_time_s"] / 0.001)
    t_ns = np.round(t * 1e9).astype(np.int64)
    got = np.array([m[int(x)] for x in t_ns])
    assert np.array_equal(got, v[:, col])


def test_transforms_and_events(run):
    _, _, msgs, chunks = run
    tf = msgs["/lola/tf"]
    torso = [(t, next(x for x in p.transforms if x.child_frame_id == "torso")) for t, p in tf]
    rrd = [ch for ch in chunks if ch.entity_path == "/world/robot/torso" and not ch.is_static]
    rb = rrd[0].to_record_batch()
    t0 = int(np.round(recording.time_seconds(rb)[0] * 1e9))
    xyz = np.array(rb.column("Transform3D:translation")[0].as_py()[0])
    mc = dict(torso)[t0].translation
    assert np.allclose([mc.x, mc.y, mc.z], xyz, atol=1e-6)  # the .rrd stores float32
    texts = [p.message for _, p in msgs["/events"]]
    assert any("early contact" in s for s in texts), texts


def test_rerun_decodes_the_mcap(run):
    from rerun.chunk import McapReader

    res, _, msgs, _ = run
    vals = []
    for ch in McapReader(res["mcap"], decoders=["protobuf", "foxglove"]).stream().to_chunks():
        if ch.entity_path == "/lola/torso":
            col = ch.to_record_batch().column("footlab.lola.Torso:message").to_pylist()
            vals += [row[0]["incl_sagittal_measured"] if isinstance(row, list) else row["incl_sagittal_measured"]
                     for row in col]
    want = [p.incl_sagittal_measured for _, p in sorted(msgs["/lola/torso"], key=lambda x: x[0])]
    assert sorted(vals) == sorted(want)
