"""Telemetry: the controller's named signals, batched into rerun (and MCAP) off the control path.

Capture: `Telemetry` is a session observer. Each servo tick it copies the signals that the robot's signal table
names from `session.controller.signals` into preallocated numpy buffers (one setitem per key, about 13 us a
tick for LOLA's 30 keys), plus the link poses (every 10th tick), boards and events. Every `flush_period_s` of
wall time (100 ms) it hands the batch to its sink. Writing: `StreamWriter` turns a batch into one rerun chunk
per entity (Arrow built directly, `ChunkSender`; flat runs of piecewise-constant series thinned,
`thin_flat_runs`) and into MCAP messages. app.recording runs the writer in a separate process, so the 1 kHz
loop never waits for rerun and never shares a GIL with it (with a writer thread, the loop time doubled on a
2-core machine).

The signal table is declared per robot (`SIGNAL_TABLES`): one `Signal` row per controller key (name, shape,
entity path, kind). Keys a table names but the controller does not expose are skipped; keys it exposes but no
table names are ignored; a value whose shape differs from the table's is not logged (one warning). Rows that
share an entity path become the series of one plot (e.g. F_z desired and measured).

Entities: torso/incl/{frontal,sagittal}, torso/..., feet/{left,right}/{F_z,T_x,T_y,a_ec,b,rho,code,pads,V/...,
sole/...}, com/..., gait/phase, timing/controller_step, world/robot/<link> (+ /mesh), world/boards/<name>,
events/<kind>, meta/... (app.recording). Time line "t": sim time (duration).

Also here: the robot's links as meshes (`RobotGeometry`, geoms by app.meshes), and `start_live_viewer` for
`footlab serve`.

See also: app.recording (files, metadata, the writer process, live viewer, reading back), app.mcap_writer,
layouts (blueprints).

The package, one concept per module: `signals` (the tables), `capture` (`Telemetry`, `Batch`), `writer`
(`StreamWriter`, `thin_flat_runs`), `chunks` (Arrow columns), `geometry` (link meshes), `live`
(`start_live_viewer`).
"""
from app.telemetry.capture import Batch, Telemetry
from app.telemetry.chunks import ChunkSender, tensor_column
from app.telemetry.geometry import Mesh, RobotGeometry, box_mesh, flat_shaded, smooth_shaded
from app.telemetry.live import start_live_viewer
from app.telemetry.signals import (COMMON_SIGNALS, FEET, HUME_SIGNALS, LOLA_SIGNALS, SCALAR_KINDS, SESSION_SOURCES,
                                   SIGNAL_TABLES, TIMELINE, Column, Entity, Kind, Signal, expand, signal_table)
from app.telemetry.writer import StreamWriter, foot_view, thin_flat_runs

__all__ = ["COMMON_SIGNALS", "FEET", "HUME_SIGNALS", "LOLA_SIGNALS", "SCALAR_KINDS", "SESSION_SOURCES",
           "SIGNAL_TABLES", "TIMELINE", "Batch", "ChunkSender", "Column", "Entity", "Kind", "Mesh", "RobotGeometry",
           "Signal", "StreamWriter", "Telemetry", "box_mesh", "expand", "flat_shaded", "foot_view", "signal_table",
           "smooth_shaded", "start_live_viewer", "tensor_column", "thin_flat_runs"]
