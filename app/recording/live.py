"""The live rerun web viewer of `footlab serve`: one loopback server, one recorder per session."""
from __future__ import annotations

from app.recording.meta import recording_path
from app.recording.servers import grpc_uri, start_rerun_server, stop_process, viewer_url
from app.recording.writer import Recorder


class LiveViewer:
    """The live rerun web viewer of `footlab serve`, on loopback, across sessions.

    One rerun server (gRPC proxy + web viewer, both on 127.0.0.1) lives as long as the viewer; `attach`
    starts a recorder for a session that streams to it (and to recordings/ when `record`), closing the
    previous session's. Each session is its own recording in the viewer.

    Attributes:
        url: the page to open or embed: http://127.0.0.1:<web_port>/?url=<grpc uri>.
        grpc_uri: where SDK streams connect.
        recorder: the current session's app.recording.Recorder (None before the first attach).
    """

    def __init__(self, grpc_port: int = 9876, web_port: int = 9090, record: bool = True, mcap: bool = False):
        import threading

        self.grpc_uri = grpc_uri(grpc_port)
        self.url = viewer_url(web_port, self.grpc_uri)
        self.record, self.mcap = record, mcap
        self.recorder = None
        self._lock = threading.Lock()
        self.server = start_rerun_server(grpc_port, web_port)

    @property
    def recording_path(self):
        return None if self.recorder is None else self.recorder.path

    def attach(self, session) -> None:
        """Record and stream `session` (use as a workbench session hook); ends the previous session's."""
        with self._lock:
            old = self.recorder
            self.recorder = Recorder(session, recording_path(session) if self.record else None,
                                     mcap=self.mcap and self.record, grpc_url=self.grpc_uri)
        if old is not None:
            old.close(old.session.result())

    def close(self) -> None:
        with self._lock:
            rec, self.recorder = self.recorder, None
        if rec is not None:
            rec.close(rec.session.result())
        stop_process(self.server)
