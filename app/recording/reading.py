"""Reading recordings back: chunks, scalar series, series names, and the metadata with the edits made during
the run (`read_recording`). Every failure is a one-line `RecordingError`.
"""
from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.recording.meta import RecordingError, RunMeta


@dataclass
class RecordingContents:
    """The metadata of a recording and the extent of its data. t_end: last sim time with data in [s]."""

    path: Path
    meta: RunMeta
    param_changes: list[tuple[float, str, float, float]]
    boards: list[tuple[float, dict]]
    result: dict | None
    t_end: float
    complete: bool


def read_chunks(path: str | Path) -> tuple[list, bool]:
    """All chunks of an .rrd and whether its footer is present. Raises RecordingError (one line)."""
    from rerun.chunk import RrdReader

    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"recording {p}: no such file")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            chunks = list(RrdReader(str(p)).stream().to_chunks())
        except Exception as e:  # the reader's own message names the byte offset
            reason = str(e).splitlines()[0] if str(e) else type(e).__name__
            reason = reason.replace(f"Failed to read RRD file at {p}: ", "")
            raise RecordingError(f"recording {p} is truncated or corrupt: {reason}") from None
    complete = not any("no footer" in str(w.message) for w in caught)
    return chunks, complete


def time_seconds(batch, timeline: str = "t") -> np.ndarray:
    """The timeline column of a record batch in [s] (empty if the chunk has no such timeline)."""
    import pyarrow as pa

    if timeline not in batch.schema.names:
        return np.zeros(0)
    return batch.column(timeline).cast(pa.int64()).to_numpy(zero_copy_only=False) / 1e9


def entity_components(chunks) -> dict[str, set[str]]:
    """Entity path -> the components logged on it (static or not), e.g. {"/feet/left/F_z": {"Scalars:scalars"}}."""
    out: dict[str, set[str]] = {}
    for ch in chunks:
        names = {n for n in ch.to_record_batch().schema.names if ":" in n}
        out.setdefault(ch.entity_path, set()).update(names)
    return out


def scalar_series(chunks, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(t (n,) [s], values (n, k)) of an entity's `Scalars`, in time order (rows of all its chunks)."""
    ts, vs = [], []
    for ch in chunks:
        if ch.entity_path != entity or ch.is_static:
            continue
        rb = ch.to_record_batch()
        if "Scalars:scalars" not in rb.schema.names:
            continue
        ts.append(time_seconds(rb))
        col = rb.column("Scalars:scalars")
        vs.append(np.array(col.to_pylist(), float).reshape(len(col), -1))
    if not ts:
        return np.zeros(0), np.zeros((0, 0))
    t, v = np.concatenate(ts), np.concatenate(vs)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def series_names(chunks, entity: str) -> list[str]:
    """The static `SeriesLines:names` of an entity (the last logged)."""
    names: list[str] = []
    for ch in chunks:
        if ch.entity_path == entity and ch.is_static:
            rb = ch.to_record_batch()
            if "SeriesLines:names" in rb.schema.names:
                names = rb.column("SeriesLines:names").to_pylist()[-1]
    return names


def _texts(chunk) -> list[tuple[float, str]]:
    rb = chunk.to_record_batch()
    ts = time_seconds(rb) if not chunk.is_static else np.zeros(rb.num_rows)
    col = rb.column("TextDocument:text").to_pylist()
    return [(float(t), v[0] if isinstance(v, list) else v) for t, v in zip(ts, col) if v]


def read_recording(path: str | Path) -> RecordingContents:
    """Metadata, parameter changes, boards, result and data extent of a recording. Raises RecordingError."""
    chunks, complete = read_chunks(path)
    meta_json, result, changes, boards, t_end = None, None, [], [], 0.0
    for ch in chunks:
        ep = ch.entity_path
        if ep == "/meta/run":
            meta_json = _texts(ch)[-1][1]
        elif ep == "/meta/result":
            result = json.loads(_texts(ch)[-1][1])
        elif ep == "/meta/param_change":
            changes += [(d["t"], d["name"], d["old"], d["new"]) for d in (json.loads(s) for _, s in _texts(ch))]
        elif ep == "/meta/board":
            boards += [(d.pop("t"), d) for d in (json.loads(s) for _, s in _texts(ch))]
        if not ch.is_static:
            ts = time_seconds(ch.to_record_batch())
            if len(ts):
                t_end = max(t_end, float(ts.max()))
    if meta_json is None:
        raise RecordingError(f"recording {path} has no Footlab metadata (meta/run); not made by footlab run/serve?")
    meta = RunMeta(**json.loads(meta_json))
    return RecordingContents(Path(path), meta, sorted(changes), sorted(boards, key=lambda x: x[0]), result,
                             t_end, complete)
