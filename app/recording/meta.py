"""What a recording is: its file name under recordings/, its `meta/run` record and the error a bad file raises."""
from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

RECORDINGS_DIR = Path(__file__).resolve().parents[2] / "recordings"
APP_ID = "footlab"
FORMAT_VERSION = 1


class RecordingError(ValueError):
    """A recording file is missing, truncated, corrupt or not a Footlab recording (one-line message)."""


@dataclass
class RunMeta:
    """What `meta/run` holds. params: every parameter value at start; boards: Board.as_dict() at start."""

    robot: str
    scenario: str
    variant: str
    seed: int
    duration: float
    model_hash: str
    params: dict[str, float]
    boards: list[dict] = field(default_factory=list)
    created: str = ""
    argv: list[str] = field(default_factory=list)
    format: int = FORMAT_VERSION

    @classmethod
    def of(cls, session) -> "RunMeta":
        return cls(session.robot, session.scenario.name, session.variant, int(session.seed), float(session.duration),
                   str(session.model_hash), dict(session.params.values), [b.as_dict() for b in session.terrain.boards],
                   time.strftime("%Y-%m-%dT%H:%M:%S%z"), list(sys.argv))

    def to_json(self) -> str:
        return json.dumps(asdict(self))


def recording_path(session, root: Path | None = None, suffix: str = ".rrd", when: float | None = None) -> Path:
    """A new file `<root>/<YYYYmmdd-HHMMSS>-<robot>-<scenario>-<variant>.rrd` (a -2, -3 ... suffix if taken).

    `root` defaults to $FOOTLAB_RECORDINGS_DIR, else recordings/ of the checkout."""
    import os

    root = Path(root or os.environ.get("FOOTLAB_RECORDINGS_DIR") or RECORDINGS_DIR)
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    base = f"{stamp}-{session.robot}-{session.scenario.name}-{session.variant}"
    p, k = root / f"{base}{suffix}", 2
    while p.exists() or p.with_suffix(".mcap").exists():
        p, k = root / f"{base}-{k}{suffix}", k + 1
    return p
