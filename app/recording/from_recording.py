"""`footlab run --from-recording FILE`: a new session from a recording's `meta/run`, replaying its parameter
changes and added boards at their recorded sim times.
"""
from __future__ import annotations

import sys
from pathlib import Path

from app.recording.reading import read_recording


class ScheduledEdits:
    """Session observer that applies recorded edits (parameter changes, added boards) at their sim times."""

    def __init__(self, session, edits: list[tuple[float, str, object]]):
        self.edits = sorted(edits, key=lambda e: e[0])
        self.i = 0
        self(session)

    def __call__(self, session) -> None:
        while self.i < len(self.edits) and self.edits[self.i][0] <= session.t + 1e-9:
            _, kind, what = self.edits[self.i]
            if kind == "param":
                session.set_param(*what)
            else:
                from models.terrain import Board

                session.add_board(Board(**what))
            self.i += 1


def session_from_recording(path: str | Path, duration: float | None = None, sets: dict | None = None):
    """A new session with the robot, scenario, variant, seed and parameters stored in `path`, replaying the
    recorded parameter changes and added boards at their times. Returns (session, contents)."""
    from app.sessions import make_session

    c = read_recording(path)
    m = c.meta
    session = make_session(m.robot, m.scenario, m.variant, {**m.params, **(sets or {})}, seed=m.seed,
                           duration=duration if duration is not None else m.duration)
    if session.model_hash != m.model_hash:
        print(f"footlab: warning: recording {path} was made with model {m.model_hash}, this checkout has "
              f"{session.model_hash}; the rerun may differ", file=sys.stderr)
    start = {b["name"] for b in m.boards}
    edits: list[tuple[float, str, object]] = [(t, "param", (name, new)) for t, name, _, new in c.param_changes]
    seen = set(start)
    for t, d in c.boards:
        if d["name"] not in seen:
            seen.add(d["name"])
            edits.append((t, "board", d))
    if edits:
        session.observers.append(ScheduledEdits(session, edits))
    return session, c
