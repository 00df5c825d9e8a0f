"""MCAP twin of a recording: the same signals as protobuf messages with self-describing FileDescriptorSet schemas.

Foxglove, PlotJuggler and rerun 0.41 (`rerun mcap convert`) decode protobuf channels (STACK.md; rerun does not
decode JSON ones). Channels:
- `/<robot>/<group>`: one flat message per tick for each group of the signal table (`torso`, `feet/left`,
  `feet/right`, `com`, `gait`, `timing`, ...): field `t` [s] then one double per series, named after the
  entity and series (`F_z_desired`, `incl_sagittal_measured`, ...). Few wide channels keep the per-message cost
  of the MCAP writer off the loop. The flat messages are encoded for a whole batch at once with numpy (every
  field is a double, so every message has the same length).
- `/<robot>/tf`: `foxglove.FrameTransforms`, world -> each link, at the 3D rate of the telemetry.
- `/events`: `foxglove.Log` (falls, early contacts, gain edits with old and new value, boards).
- metadata record `footlab.run`: the run's metadata as JSON (the same as the .rrd's `meta/run`).
The log time of every message is the sim time in [ns]. Not in the MCAP: meshes, the 2D foot views and the
boundary segments (variable size); the .rrd has them.

See also: app.telemetry (the batches this writes from).
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2
from mcap.writer import CompressionType, Writer

from app.telemetry.writer import ERROR_KINDS, WARN_KINDS, event_text

FDP = descriptor_pb2.FieldDescriptorProto


def _varint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


def flat_file(package: str, message: str, fields: list[str]) -> descriptor_pb2.FileDescriptorProto:
    """A proto3 file with one message of double fields numbered 1.. in order."""
    f = descriptor_pb2.FileDescriptorProto(name=f"{package.replace('.', '/')}/{message}.proto", package=package,
                                           syntax="proto3")
    m = f.message_type.add(name=message)
    for k, name in enumerate(fields, start=1):
        m.field.add(name=name, number=k, type=FDP.TYPE_DOUBLE, label=FDP.LABEL_OPTIONAL)
    return f


class FlatEncoder:
    """Encodes (n, k) float64 rows as n protobuf messages of k double fields (wire type 1), vectorised."""

    def __init__(self, n_fields: int):
        parts, self.tags = [], []
        for k in range(1, n_fields + 1):
            tag = _varint((k << 3) | 1)
            parts += [(f"g{k}", "u1", (len(tag),)), (f"v{k}", "<f8")]
            self.tags.append(np.frombuffer(tag, np.uint8))
        self.dtype = np.dtype(parts)
        self.n_fields = n_fields

    def encode(self, rows: np.ndarray) -> list[bytes]:
        a = np.empty(len(rows), self.dtype)
        for k in range(self.n_fields):
            a[f"g{k + 1}"] = self.tags[k]
            a[f"v{k + 1}"] = rows[:, k]
        raw, size = a.tobytes(), self.dtype.itemsize
        return [raw[i:i + size] for i in range(0, len(raw), size)]


def _foxglove_files() -> list[descriptor_pb2.FileDescriptorProto]:
    """Foxglove's well-known schemas Vector3, Quaternion, FrameTransform, FrameTransforms, Log (foxglove/schemas)."""
    def msg(file, name, fields):
        m = file.message_type.add(name=name)
        for num, fname, ftype, tname, label in fields:
            m.field.add(name=fname, number=num, type=ftype, type_name=tname or None,
                        label=label or FDP.LABEL_OPTIONAL)
        return m

    D, S, M, E, F32 = FDP.TYPE_DOUBLE, FDP.TYPE_STRING, FDP.TYPE_MESSAGE, FDP.TYPE_ENUM, FDP.TYPE_FIXED32
    ts = ".google.protobuf.Timestamp"
    files = []
    for name, fields in (("Vector3", [(1, "x", D, "", 0), (2, "y", D, "", 0), (3, "z", D, "", 0)]),
                         ("Quaternion", [(1, "x", D, "", 0), (2, "y", D, "", 0), (3, "z", D, "", 0),
                                         (4, "w", D, "", 0)])):
        f = descriptor_pb2.FileDescriptorProto(name=f"foxglove/{name}.proto", package="foxglove", syntax="proto3")
        msg(f, name, fields)
        files.append(f)
    f = descriptor_pb2.FileDescriptorProto(name="foxglove/FrameTransform.proto", package="foxglove", syntax="proto3",
                                           dependency=["foxglove/Quaternion.proto", "foxglove/Vector3.proto",
                                                       "google/protobuf/timestamp.proto"])
    msg(f, "FrameTransform", [(1, "timestamp", M, ts, 0), (2, "parent_frame_id", S, "", 0),
                              (3, "child_frame_id", S, "", 0), (4, "translation", M, ".foxglove.Vector3", 0),
                              (5, "rotation", M, ".foxglove.Quaternion", 0)])
    files.append(f)
    f = descriptor_pb2.FileDescriptorProto(name="foxglove/FrameTransforms.proto", package="foxglove",
                                           syntax="proto3", dependency=["foxglove/FrameTransform.proto"])
    msg(f, "FrameTransforms", [(1, "transforms", M, ".foxglove.FrameTransform", FDP.LABEL_REPEATED)])
    files.append(f)
    f = descriptor_pb2.FileDescriptorProto(name="foxglove/Log.proto", package="foxglove", syntax="proto3",
                                           dependency=["google/protobuf/timestamp.proto"])
    m = msg(f, "Log", [(1, "timestamp", M, ts, 0), (2, "level", E, ".foxglove.Log.Level", 0),
                       (3, "message", S, "", 0), (4, "name", S, "", 0), (5, "file", S, "", 0),
                       (6, "line", F32, "", 0)])
    lv = m.enum_type.add(name="Level")
    for i, n in enumerate(("UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL")):
        lv.value.add(name=n, number=i)
    files.append(f)
    return files


def _timestamp_file() -> descriptor_pb2.FileDescriptorProto:
    f = descriptor_pb2.FileDescriptorProto()
    timestamp_pb2.DESCRIPTOR.CopyToProto(f)
    return f


def descriptor_set(files: list[descriptor_pb2.FileDescriptorProto]) -> bytes:
    return descriptor_pb2.FileDescriptorSet(file=files).SerializeToString()


def _ident(s: str) -> str:
    s = re.sub(r"\W", "_", s).strip("_")
    return s if s and not s[0].isdigit() else f"f_{s}"


def group_of(path: str) -> tuple[str, str]:
    """(group, rest) of an entity path: the group is its first segment, with the foot if the second is one."""
    parts = path.split("/")
    k = 2 if len(parts) > 2 and parts[1] in ("left", "right") else 1
    return "/".join(parts[:k]), "_".join(parts[k:])


class Group(list):
    """Columns (entity, column index) of one flat channel, with the encoder and channel id."""

    names: list[str]
    encoder: FlatEncoder
    channel: int


class McapWriter:
    """Writes the telemetry batches (from the flush thread) into an MCAP file. `close()` writes the summary."""

    def __init__(self, path: str | Path, meta):
        self.path = Path(path)
        self.robot = meta.robot
        self._f = open(self.path, "wb")
        self.w = Writer(self._f, compression=CompressionType.ZSTD)
        self.w.start(profile="", library="footlab")
        self.w.add_metadata("footlab.run", {"json": meta.to_json(), "robot": meta.robot, "scenario": meta.scenario,
                                            "variant": meta.variant, "seed": str(meta.seed),
                                            "model_hash": meta.model_hash})
        self.pool = descriptor_pool.DescriptorPool()
        self._files = {f.name: f for f in [_timestamp_file(), *_foxglove_files()]}
        for f in self._files.values():
            self.pool.Add(f)
        self.FrameTransforms = self._cls("foxglove.FrameTransforms")
        self.Log = self._cls("foxglove.Log")
        self.ch_tf = self._channel(f"/{self.robot}/tf", "foxglove.FrameTransforms", [
            "google/protobuf/timestamp.proto", "foxglove/Vector3.proto", "foxglove/Quaternion.proto",
            "foxglove/FrameTransform.proto", "foxglove/FrameTransforms.proto"])
        self.ch_log = self._channel("/events", "foxglove.Log", ["google/protobuf/timestamp.proto",
                                                                "foxglove/Log.proto"])
        self.groups: dict[str, Group] | None = None
        self.seq = 0
        self.closed = False

    def _cls(self, full_name: str):
        return message_factory.GetMessageClass(self.pool.FindMessageTypeByName(full_name))

    def _channel(self, topic: str, schema: str, files: list[str]) -> int:
        sid = self.w.register_schema(name=schema, encoding="protobuf",
                                     data=descriptor_set([self._files[f] for f in files]))
        return self.w.register_channel(topic=topic, message_encoding="protobuf", schema_id=sid)

    def _register(self, writer, p: dict) -> None:
        """Build the flat channels from the signal columns present in the first batch."""
        self.groups = {}
        for e in writer.scalar_entities:
            g, rest = group_of(e.path)
            for c in e.columns:
                if c.key not in p["num"]:
                    continue
                if not rest:
                    name = c.name
                elif not c.name or rest == c.name or rest.endswith("_" + c.name):
                    name = rest
                else:
                    name = f"{rest}_{c.name}"
                grp = self.groups.setdefault(g, Group())
                grp.append((e, c, _ident(name)))
        for g, grp in self.groups.items():
            names, seen = ["t"], set()
            for _, _, n in grp:
                while n in seen or n == "t":
                    n += "_"
                seen.add(n)
                names.append(n)
            msg = "".join(p.capitalize() for p in re.split(r"[/_]", g))
            f = flat_file(f"footlab.{self.robot}", msg, names)
            self._files[f.name] = f
            grp.names, grp.encoder = names, FlatEncoder(len(names))
            grp.channel = self._channel(f"/{self.robot}/{g}", f"footlab.{self.robot}.{msg}", [f.name])

    def write_payload(self, writer, p: dict) -> None:
        """One batch payload (see app.telemetry.Batch.payload) from the StreamWriter `writer`."""
        if self.closed:
            return
        if self.groups is None:
            self._register(writer, p)
        n = p["n"]
        if n:
            t_ns = np.round(p["t"] * 1e9).astype(np.int64)
            for grp in self.groups.values():
                rows = np.full((n, len(grp.names)), np.nan)
                rows[:, 0] = p["t"]
                for j, (e, c, _) in enumerate(grp, start=1):
                    if c.key in p["num"]:
                        rows[:, j] = p["num"][c.key].reshape(n, -1)[:, c.flat]
                for ti, data in zip(t_ns.tolist(), grp.encoder.encode(rows)):
                    self.w.add_message(grp.channel, log_time=ti, data=data, publish_time=ti, sequence=self.seq)
                    self.seq += 1
        self._write_tf(writer, p)
        self._write_events(p)

    def _write_tf(self, writer, p: dict) -> None:
        names = [path.rsplit("/", 1)[-1] for path in writer.body_paths]
        for j in range(p["n3d"]):
            msg = self.FrameTransforms()
            ns = int(round(p["t3d"][j] * 1e9))
            for k, name in enumerate(names):
                tr = msg.transforms.add(parent_frame_id="world", child_frame_id=name)
                tr.timestamp.FromNanoseconds(ns)
                x, y, z = p["xpos"][j, k]
                tr.translation.x, tr.translation.y, tr.translation.z = float(x), float(y), float(z)
                w, qx, qy, qz = p["xquat"][j, k]
                tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w = float(qx), float(qy), float(qz), float(w)
            self.w.add_message(self.ch_tf, log_time=ns, data=msg.SerializeToString(), publish_time=ns)

    def _write_events(self, p: dict) -> None:
        items = [(t, kind, event_text(kind, text)) for t, kind, text in p["events"] if kind != "param"]
        items += [(t, "param", f"param {name}: {old:g} -> {new:g}") for t, name, old, new in p["params"]]
        for t, kind, text in items:
            self.log(t, kind, text)

    def log(self, t: float, kind: str, text: str) -> None:
        """One `foxglove.Log` on /events at sim time `t` [s]; levels as the .rrd's (`ERROR_KINDS`, `WARN_KINDS`)."""
        ns = int(round(t * 1e9))
        level = 4 if kind in ERROR_KINDS else 3 if kind in WARN_KINDS else 2
        m = self.Log(level=level, message=text, name=f"footlab.{kind}")
        m.timestamp.FromNanoseconds(ns)
        self.w.add_message(self.ch_log, log_time=ns, data=m.SerializeToString(), publish_time=ns)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        self.w.finish()
        self._f.close()
