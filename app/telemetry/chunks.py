"""Arrow columns for rerun built directly: `ChunkSender` (scalars, 2D points, colours, strips, transforms) and
`tensor_column` (a batch of tensors), sent as one chunk per entity and batch (rerun-sdk 0.41.x).
"""
from __future__ import annotations

import numpy as np
import rerun as rr

from app.telemetry.signals import TIMELINE


class _TimeColumn:
    """A ready Arrow duration array posing as an `rr.TimeColumn`."""

    def __init__(self, array):
        self.array = array

    def timeline_name(self) -> str:
        return TIMELINE

    def as_arrow_array(self):
        return self.array


class ChunkSender:
    """Sends prebuilt Arrow columns, one chunk per entity and batch.

    `rr.send_columns` spends about 90 us of Python per call converting and checking its inputs; the flush
    thread builds the Arrow arrays itself (one time column per batch, shared by all entities) and hands them
    to rerun's native `send_arrow_chunk` (rerun-sdk 0.41.x), or to `rr.send_columns` if that is missing.
    """

    def __init__(self, rec: rr.RecordingStream):
        import pyarrow as pa

        self.pa, self.rec = pa, rec
        sc = next(iter(rr.Scalars.columns(scalars=np.zeros((1, 1)))))
        tr, qu = rr.Transform3D.columns(translation=np.zeros((1, 3)), quaternion=np.array([[0.0, 0, 0, 1]]))
        self.d_scalars, self.d_trans, self.d_quat = (c.component_descriptor() for c in (sc, tr, qu))
        self.t_trans, self.t_quat = tr.as_arrow_array().type, qu.as_arrow_array().type
        pos = next(iter(rr.Points2D.columns(positions=np.zeros((1, 2)))))
        col = next(iter(rr.Boxes2D.columns(colors=np.zeros(1, np.uint32))))
        strips = next(iter(rr.LineStrips2D.columns(strips=[np.zeros((2, 2))])))
        self.d_pos, self.t_pos = pos.component_descriptor(), pos.as_arrow_array().type
        self.d_col, self.t_col = col.component_descriptor(), col.as_arrow_array().type
        self.d_strips, self.t_strips = strips.component_descriptor(), strips.as_arrow_array().type
        try:
            from rerun import bindings

            self._native, self._send = rec.to_native(), bindings.send_arrow_chunk
        except (ImportError, AttributeError):
            self._native = self._send = None

    def time(self, t_s: np.ndarray):
        """Sim times in [s] as a duration[ns] array (rounded to the nearest ns), built from the raw buffer."""
        ns = np.ascontiguousarray(np.round(np.asarray(t_s) * 1e9).astype(np.int64))
        return self.pa.Array.from_buffers(self.pa.duration("ns"), len(ns), [None, self.pa.py_buffer(ns)])

    def send(self, path: str, t, components: dict) -> None:
        if self._send is not None:
            self._send(path, timelines={TIMELINE: t}, components=components, recording=self._native)
        else:
            self.rec.send_columns(path, indexes=[_TimeColumn(t)], columns=[  # lists: one per row
                rr.ComponentColumn(d, _ArrowBatch(a.flatten(), d), offsets=np.asarray(a.offsets, np.int32))
                for d, a in components.items()])

    def _lists(self, values, n: int, k: int, typ=None):
        """n lists of k items each from the flat Arrow array `values`."""
        pa = self.pa
        offsets = pa.array(np.arange(n + 1, dtype=np.int32) * k)
        return pa.ListArray.from_arrays(offsets, values) if typ is None else \
            pa.ListArray.from_arrays(offsets, values, type=typ)

    def scalars(self, path: str, t, data: np.ndarray) -> None:
        """(n, k) values: k series of one entity."""
        n, k = data.shape
        self.send(path, t, {self.d_scalars: self._lists(self.pa.array(data.reshape(-1)), n, k)})

    def _fsl(self, values: np.ndarray, typ):
        """A fixed-size-list array of float32 rows from (m, k) values."""
        return self.pa.FixedSizeListArray.from_arrays(self.pa.array(values.astype(np.float32).reshape(-1)), type=typ)

    def _offsets(self, lengths: np.ndarray):
        return self.pa.array(np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32))

    def points2d(self, path: str, t, uv: np.ndarray, lengths: np.ndarray) -> None:
        """Positions (sum(lengths), 2), `lengths[i]` of them at time i (0 clears the entity there)."""
        fsl = self._fsl(uv, self.t_pos.value_type)
        self.send(path, t, {self.d_pos: self.pa.ListArray.from_arrays(self._offsets(lengths), fsl, type=self.t_pos)})

    def colors2d(self, path: str, t, rgba: np.ndarray, lengths: np.ndarray) -> None:
        arr = self.pa.array(rgba, self.pa.uint32())
        self.send(path, t, {self.d_col: self.pa.ListArray.from_arrays(self._offsets(lengths), arr, type=self.t_col)})

    def strips2d(self, path: str, t, strips: list[np.ndarray], lengths: np.ndarray) -> None:
        """`lengths[i]` line strips at time i, each (k, 2)."""
        pa = self.pa
        inner_t = self.t_strips.value_type
        pts = np.concatenate(strips) if strips else np.zeros((0, 2))
        inner = pa.ListArray.from_arrays(self._offsets(np.array([len(s) for s in strips], np.int64)),
                                         self._fsl(pts, inner_t.value_type), type=inner_t)
        self.send(path, t, {self.d_strips: pa.ListArray.from_arrays(self._offsets(lengths), inner,
                                                                    type=self.t_strips)})

    def transforms(self, path: str, t, xyz: np.ndarray, quat_xyzw: np.ndarray) -> None:
        pa = self.pa
        tr = pa.FixedSizeListArray.from_arrays(pa.array(xyz.astype(np.float32).reshape(-1)),
                                               type=self.t_trans.value_type)
        qu = pa.FixedSizeListArray.from_arrays(pa.array(quat_xyzw.astype(np.float32).reshape(-1)),
                                               type=self.t_quat.value_type)
        self.send(path, t, {self.d_trans: self._lists(tr, len(xyz), 1, self.t_trans),
                              self.d_quat: self._lists(qu, len(xyz), 1, self.t_quat)})


class _ArrowBatch:
    """A ready Arrow array posing as a component batch, for `rr.ComponentColumn`."""

    def __init__(self, array, descriptor):
        self.array, self.descriptor = array, descriptor

    def as_arrow_array(self):
        return self.array

    def component_descriptor(self):
        return self.descriptor

    def pair(self) -> tuple:
        return self.descriptor, self.array


_TENSOR: dict = {}


def _tensor_parts() -> dict:
    """Arrow type pieces of `Tensor:data`, built once (the empty union children are shared by all batches)."""
    import pyarrow as pa

    if not _TENSOR:
        proto = next(iter(rr.Tensor(np.zeros((1, 1)), dim_names=["a", "b"]).as_component_batches()))
        typ = proto.as_arrow_array().type
        ut = typ.field(2).type
        f64 = [i for i in range(ut.num_fields) if ut.field(i).name == "F64"][0]
        _TENSOR.update(desc=proto.component_descriptor(), typ=typ, ut=ut, f64=f64,
                       empty=[pa.array([], type=ut.field(i).type) for i in range(ut.num_fields)])
    return _TENSOR


def tensor_column(values: np.ndarray, dim_names: tuple[str, ...] = ("row", "col")) -> _ArrowBatch:
    """A `Tensor:data` column (one tensor per row) of n float64 tensors (n, *shape), built in Arrow directly.

    `rr.Tensor` does not batch (one `rr.log` per tensor costs about 1.3 ms); this builds the same Arrow type
    for a whole batch.
    """
    import pyarrow as pa

    tp = _tensor_parts()
    typ, ut, f64 = tp["typ"], tp["ut"], tp["f64"]
    n, shape = len(values), values.shape[1:]
    k, size = len(shape), int(np.prod(shape))
    f_shape, f_names, f_buf = typ.field(0), typ.field(1), typ.field(2)
    offs = lambda m: pa.array(np.arange(n + 1, dtype=np.int32) * m)  # noqa: E731
    shp = pa.ListArray.from_arrays(offs(k), pa.array(np.tile(np.array(shape, np.uint64), n)), type=f_shape.type)
    names = pa.ListArray.from_arrays(offs(k), pa.array(list(dim_names) * n, pa.string()), type=f_names.type)
    children = list(tp["empty"])
    children[f64] = pa.ListArray.from_arrays(offs(size), pa.array(values.reshape(-1), pa.float64()),
                                             type=ut.field(f64).type)
    buf = pa.UnionArray.from_buffers(ut, n, [None, pa.py_buffer(np.full(n, ut.type_codes[f64], np.int8).tobytes()),
                                             pa.py_buffer(np.arange(n, dtype=np.int32).tobytes())], children=children)
    data = pa.StructArray.from_arrays([shp, names, buf], fields=[f_shape, f_names, f_buf])
    return _ArrowBatch(pa.ListArray.from_arrays(pa.array(np.arange(n + 1, dtype=np.int32)), data), tp["desc"])
