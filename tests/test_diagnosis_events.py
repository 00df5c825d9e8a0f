"""The fall diagnosis as timed events (app/diagnosis_events.py).

On short LOLA runs that fall: the late contacts written online are the list `FallDiagnosis.late_contacts` computes
after the run (its early-contact exclusion included); every closed tip and limit episode is written once, when it
ends; the fall writes `causes` as `why` events; the events come in time order. A recorded run carries them in the
.rrd and the MCAP at the writer's levels, with no duplicate early contacts, and `footlab run --json` gives `why`.

Does not test: the diagnosis itself (test_trace.py), the writers' other events (test_telemetry.py, test_mcap.py).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import pytest

from app import diagnosis_events, recording
from app.runner import LolaSession
from app.trace import limit_lines, tip_lines

ROOT = Path(__file__).resolve().parents[1]
STEP_OFF = {"platform.height": 0.05}  # ref and new fall at 9.22 / 9.40 s after a late contact (174 / 165 ms)


def _run(scenario: str, variant: str, sets: dict):
    s = LolaSession(scenario, variant, sets, seed=0)
    diag = diagnosis_events.attach(s)
    feed = s.observers[-1]
    res = s.run()
    return s, diag, feed, res


def _key(c: dict) -> tuple:
    return c["foot"], round(c["t_planned"], 6), round(c["delay_s"], 6)


@pytest.mark.parametrize("scenario, variant, sets", [("step_off", "ref", STEP_OFF), ("step_off", "new", STEP_OFF)])
def test_the_feed_writes_what_the_diagnosis_finds(scenario, variant, sets):
    s, diag, feed, res = _run(scenario, variant, sets)
    assert res["status"] == "fell"
    by_kind = defaultdict(list)
    for t, kind, text in s.events:
        by_kind[kind].append((t, text))
    late = [c for c in diag.late_contacts() if c["loaded"]]
    assert late, "the run should have a late contact"
    assert [_key(c) for c in feed.late] == [_key(c) for c in late]
    assert len(by_kind["late_contact"]) == len(late)
    for (t, text), c in zip(by_kind["late_contact"], late):
        assert t == pytest.approx(c["t_planned"] + c["delay_s"], abs=1e-9)  # written when the load arrived
        assert f"planned touchdown t={c['t_planned']:.3f} s" in text
    assert [x for _, x in by_kind["foot_on_edge"]] == tip_lines(diag.tips) and diag.tips
    closed = [e for e in diag.limits if e not in diag.open_limits()]
    assert [x for _, x in by_kind["at_limit"]] == limit_lines(closed)
    assert len(by_kind["early_contact"]) == len(diag.early)
    assert [x for _, x in by_kind["why"]] == diag.causes(res["fall_time_s"])
    assert by_kind["why"][0][0] == pytest.approx(res["fall_time_s"])
    times = [t for t, _, _ in s.events]
    assert times == sorted(times)


def test_a_recorded_fall_carries_the_diagnosis(tmp_path):
    cp = subprocess.run([sys.executable, "-m", "app.cli", "run", "--robot", "lola", "--scenario", "step_off",
                         "--variant", "ref", "--set", "platform.height=0.05", "--mcap", "--json"], cwd=ROOT,
                        capture_output=True, text=True, timeout=300,
                        env={**os.environ, "RERUN_ANALYTICS": "0", "FOOTLAB_RECORDINGS_DIR": str(tmp_path)})
    assert cp.returncode == 0, cp.stderr
    res = json.loads(cp.stdout.strip().splitlines()[-1])
    assert res["status"] == "fell" and res["why"]
    chunks, complete = recording.read_chunks(res["recording"])
    assert complete
    rrd = defaultdict(list)
    for ch in chunks:
        if ch.entity_path.startswith("/events/"):
            rb = ch.to_record_batch()
            for t, text, level in zip(recording.time_seconds(rb), rb.column("TextLog:text").to_pylist(),
                                      rb.column("TextLog:level").to_pylist()):
                rrd[ch.entity_path[len("/events/"):]].append((float(t), text[0], level[0]))
    assert [x for _, x, _ in rrd["why"]] == [f"why: {w}" for w in res["why"]]
    assert {lv for _, _, lv in rrd["why"]} == {"ERROR"}
    assert rrd["late_contact"] and {lv for _, _, lv in rrd["late_contact"]} == {"WARN"}
    assert rrd["late_contact"][0][1].startswith("late contact: right foot, planned touchdown")
    # Early contacts once each, from the diagnosis (with its ground truth), not again from the signal's rising edge.
    # On the stiff contact every touchdown is one (models/lola.xml); none met an obstacle, and the one after the
    # platform's end met ground below the planned one.
    early = rrd["early_contact"]
    assert early and all("no obstacle" in x for _, x, _ in early)
    assert any("below the planned ground" in x for _, x, _ in early)
    assert len({t for t, _, _ in early}) == len(early)

    from mcap.reader import make_reader
    from mcap_protobuf.decoder import DecoderFactory

    mc = defaultdict(list)
    with open(res["mcap"], "rb") as f:
        for _, _, msg, log in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=["/events"]):
            mc[log.name].append((msg.log_time / 1e9, log.message, log.level))
    for kind, level in (("late_contact", 3), ("foot_on_edge", 3), ("why", 4), ("early_contact", 2)):
        assert [x for _, x, _ in mc[f"footlab.{kind}"]] == [x for _, x, _ in rrd[kind]], kind
        assert {lv for _, _, lv in mc[f"footlab.{kind}"]} == {level}, kind
