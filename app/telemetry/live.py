"""The live view of `footlab serve`: the rerun web viewer on loopback, fed with the session's telemetry."""
from __future__ import annotations


def start_live_viewer(session=None, grpc_port: int = 9876, web_port: int = 9090, record: bool = True,
                      mcap: bool = False):
    """Serve the rerun web viewer on 127.0.0.1:web_port, fed from a loopback gRPC proxy on grpc_port, and
    stream `session` to it (and to recordings/ unless `record` is False), with the scenario's blueprint.

    Returns an app.recording.LiveViewer: `.url` is the page to open or embed; `.attach(new_session)` switches
    to a new session (use it as a workbench session hook); `.close()` ends the recording and the viewer.
    """
    from app.recording import LiveViewer

    lv = LiveViewer(grpc_port, web_port, record, mcap)
    if session is not None:
        try:
            lv.attach(session)
        except Exception:
            lv.close()
            raise
    return lv
