"""The sample recordings under recordings/samples/ that the tests read (`python -m app.recording` rewrites them)."""
from __future__ import annotations

from pathlib import Path

from app.recording.meta import RECORDINGS_DIR
from app.recording.writer import Recorder

SAMPLES_DIR = RECORDINGS_DIR / "samples"
# The board under step 2 (touchdown at about 3.1 s) keeps a sample short: < 5 MB at the full 1 kHz rate.
SAMPLES = {"early_contact": ({"board.step": 2}, 4.6), "heel_only": ({"board.step": 2}, 4.6)}


def make_samples(out: Path = SAMPLES_DIR) -> list[Path]:
    """(Re)write recordings/samples/<scenario>-<variant>.rrd for the scenarios in `SAMPLES`."""
    from app.sessions import make_session

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for scenario, (sets, duration) in SAMPLES.items():
        session = make_session("lola", scenario, None, dict(sets), duration=duration)
        from app import diagnosis_events

        diagnosis_events.attach(session)  # as `footlab run` records: the diagnosis on the time line
        path = out / f"{scenario}-{session.variant}.rrd"
        rec = Recorder(session, path)
        while session.tick():
            pass
        rec.close(session.result())
        paths.append(path)
        print(f"{path}: {path.stat().st_size / 1e6:.1f} MB, {session.t:.2f} s, {session.result()['status']}")
    return paths
