"""`footlab serve`: start the workbench and the live rerun viewer, print the URLs, serve until Ctrl-C or SIGTERM."""
from __future__ import annotations

import logging
import signal
import threading
from typing import Any

from app.workbench.server import Workbench

log = logging.getLogger("footlab.workbench")


def main(cmd: Any) -> int:
    """`footlab serve`: start the workbench, print the URL, serve until Ctrl-C or SIGTERM."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    scenario = cmd.scenario or ("flat_long" if cmd.robot == "lola" else None)  # keeps walking for 2 min
    # SIGTERM as Ctrl-C (as `footlab replay` does), from before anything starts: without a handler it killed the
    # process past the cleanup below, and the rerun viewer child kept ports port+1 / port+2, so the next serve or
    # replay could not start its viewer ("the rerun web viewer exited at start (ports 8082/8081 in use?)", found
    # checking the README commands). A signal during start-up ends the wait at once.
    stop = threading.Event()
    old = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    wb, live = None, None
    try:
        wb = Workbench(cmd.robot, scenario, host=cmd.host, port=cmd.port, record=not cmd.no_record)
        wb.start()
        try:  # the rerun web viewer on loopback, fed live; it also writes the recording unless --no-record
            from app.telemetry import start_live_viewer

            live = start_live_viewer(None, grpc_port=cmd.port + 1, web_port=cmd.port + 2, record=not cmd.no_record)
            wb.add_session_hook(live.attach)
            wb.rerun_url = live.url
            print(f"footlab: rerun viewer at {live.url}", flush=True)
        except Exception as e:  # the workbench works without it
            log.warning("rerun live viewer not started: %s", e)
            live = None
        print(f"footlab workbench: {wb.url}  ({wb.robot} · {wb.scenario}; Ctrl-C to stop)", flush=True)
        if wb.host not in ("127.0.0.1", "localhost", "::1"):
            print(f"footlab: listening on {wb.host}, reachable from other machines", flush=True)
        while not stop.wait(0.5):
            pass
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if wb is not None:
            wb.stop()
        if live is not None:
            live.close()
    return 0
