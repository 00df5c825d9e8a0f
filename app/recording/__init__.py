"""Recordings: `recordings/<time>-<robot>-<scenario>-<variant>.rrd`, their metadata, the writer process, the
live viewer's loopback servers, and reading recordings back.

A recording holds, besides the telemetry (app.telemetry), everything needed to rerun it:
- `meta/run` (static, JSON): robot, scenario, variant, seed, duration, model hash, the full parameter set at
  start, the boards at start, format version, command line;
- `meta/param_change` (at each change's sim time, JSON): name, old, new;
- `meta/board` (at each board added or moved, JSON): the board;
- `meta/result` (static, JSON, when the run ended cleanly or was interrupted): the run's own result;
- the scenario's blueprint (layouts/) as the default blueprint.

`footlab run --from-recording FILE` rebuilds the session from `meta/run` and replays the parameter changes and
the added boards at their recorded times (`session_from_recording`). Finished files are compacted with
`rerun rrd optimize` (about 40 % smaller); the LOLA signal set costs about 0.9 MB per simulated second.

See also: app.telemetry (the signals), app.mcap_writer (the MCAP twin), app.replay (scrubbing).

The package, one concept per module: `meta` (file names, `RunMeta`, `RecordingError`), `writer` (`Recorder`, the
writer process), `servers` (loopback rerun processes), `live` (`LiveViewer`), `reading` (reading back),
`from_recording` (`session_from_recording`), `samples` (the sample recordings).
"""
from app.recording.live import LiveViewer
from app.recording.meta import APP_ID, FORMAT_VERSION, RECORDINGS_DIR, RecordingError, RunMeta, recording_path
from app.recording.reading import (RecordingContents, entity_components, read_chunks, read_recording, scalar_series,
                                   series_names, time_seconds)
from app.recording.from_recording import ScheduledEdits, session_from_recording
from app.recording.samples import SAMPLES, SAMPLES_DIR, make_samples
from app.recording.servers import (grpc_uri, rerun_binary, start_rerun_server, start_rerun_server_for_file,
                                   stop_process, viewer_url)
from app.recording.writer import Recorder, optimize, writer_main

__all__ = ["APP_ID", "FORMAT_VERSION", "RECORDINGS_DIR", "SAMPLES", "SAMPLES_DIR", "LiveViewer", "Recorder",
           "RecordingContents", "RecordingError", "RunMeta", "ScheduledEdits", "entity_components", "grpc_uri",
           "make_samples", "optimize", "read_chunks", "read_recording", "recording_path", "rerun_binary",
           "scalar_series", "series_names", "session_from_recording", "start_rerun_server",
           "start_rerun_server_for_file", "stop_process", "time_seconds", "viewer_url", "writer_main"]
