"""Telemetry and recordings (app/telemetry/, app/recording/).

A short `footlab run --scenario early_contact` (the board moved to step 2, 3.6 s) must leave a recording that
passes `rerun rrd verify` and holds every signal the issue lists, with the values the controller computed
(checked against the run's own JSON). A session with a gain edit and a board added mid-run must record both
as events with old/new values, and `footlab run --from-recording` must rerun it to the same result.

Does not test: the rerun viewer's rendering (test_live_viewer_browser.py), MCAP (test_mcap.py), kills
(test_recording_kill.py), replay (test_replay.py).
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app import recording
from app.telemetry import expand, signal_table, thin_flat_runs

ROOT = Path(__file__).resolve().parents[1]
FEET = ("left", "right")


def footlab(*args: str, env: dict | None = None, timeout: float = 300) -> tuple[dict, subprocess.CompletedProcess]:
    cp = subprocess.run([sys.executable, "-m", "app.cli", *args], cwd=ROOT, capture_output=True, text=True,
                        timeout=timeout, env={**os.environ, "RERUN_ANALYTICS": "0", **(env or {})})
    assert cp.returncode == 0, cp.stderr
    return json.loads(cp.stdout.strip().splitlines()[-1]), cp


@pytest.fixture(scope="module")
def early(tmp_path_factory):
    out = tmp_path_factory.mktemp("rec")
    res, _ = footlab("run", "--robot", "lola", "--scenario", "early_contact", "--set", "board.step=2",
                     "--duration", "3.6", "--json", env={"FOOTLAB_RECORDINGS_DIR": str(out)})
    chunks, complete = recording.read_chunks(res["recording"])
    return res, chunks, complete


def test_recording_is_named_and_verifies(early):
    res, _, complete = early
    path = Path(res["recording"])
    assert path.name.endswith("-lola-early_contact-new.rrd") and path.name[:8].isdigit()
    cp = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True,
                        env={**os.environ, "RERUN_ANALYTICS": "0"})
    assert cp.returncode == 0, cp.stderr
    assert complete


def test_every_signal_is_recorded(early):
    _, chunks, _ = early
    comps = recording.entity_components(chunks)
    sc = "Scalars:scalars"
    want = {"/torso/incl/sagittal": sc, "/torso/incl/frontal": sc, "/com/ddz_c": sc, "/com/height": sc, "/com/offset": sc,
            "/timing/controller_step": sc, "/gait/phase": sc}
    for f in FEET:
        for q in ("F_z", "T_x", "T_y", "a_ec", "b", "rho", "code", "pads", "V/elements", "ec_detected",
                  "ec_window"):
            want[f"/feet/{f}/{q}"] = sc
        want[f"/feet/{f}/V/matrix"] = "Tensor:data"
        want[f"/feet/{f}/sole/cop"] = "Points2D:positions"
        want[f"/feet/{f}/sole/pads"] = "Boxes2D:colors"
        want[f"/feet/{f}/sole/boundaries"] = "LineStrips2D:strips"
        want[f"/feet/{f}/sole/outline"] = "LineStrips2D:strips"
    want["/world/robot/torso"] = "Transform3D:translation"
    want["/world/robot/r_foot"] = "Transform3D:quaternion"
    want["/world/boards/board0"] = "Mesh3D:vertex_positions"
    want["/meta/run"] = "TextDocument:text"
    want["/meta/result"] = "TextDocument:text"
    missing = {e: c for e, c in want.items() if c not in comps.get(e, set())}
    assert not missing, missing
    meshes = [e for e, c in comps.items() if e.startswith("/world/robot/") and "Mesh3D:vertex_positions" in c]
    assert {e.split("/")[3] for e in meshes} >= {"torso", "l_foot", "r_foot", "l_shank", "r_thigh"}
    for e, names in (("/torso/incl/sagittal", ["measured", "desired"]), ("/feet/left/F_z", ["desired", "measured"]),
                     ("/feet/right/code", ["raw", "enhanced"]), ("/com/height", ["measured", "reference"])):
        assert recording.series_names(chunks, e) == names
    assert any(e.startswith("/events/") for e in comps), "no events logged"


def test_the_blueprint_is_the_scenarios(early):
    from rerun.chunk import RrdReader

    res, _, _ = early
    reader = RrdReader(res["recording"])
    (bp,) = reader.blueprints()
    names = set()
    for ch in reader.stream(store=bp).to_chunks():
        rb = ch.to_record_batch()
        for col in (c for c in rb.schema.names if "display_name" in c):
            names.update(str(v) for v in rb.column(col).to_pylist())
    assert any("Fig. 7" in n for n in names) and any("Fig. 8" in n for n in names)  # layouts/lola.py::early_contact


def test_values_equal_what_the_controller_computed(early):
    res, chunks, _ = early
    t, incl_y = recording.scalar_series(chunks, "/torso/incl/sagittal")
    _, incl_x = recording.scalar_series(chunks, "/torso/incl/frontal")
    n_ticks = round(res["sim_time_s"] / 0.001)
    assert len(t) == n_ticks  # every tick (the measured inclination changes every tick)
    assert np.degrees(np.abs(incl_y[:, 0]).max()) == pytest.approx(res["max_abs_sagittal_incl_deg"], rel=1e-12)
    assert np.degrees(np.abs(incl_x[:, 0]).max()) == pytest.approx(res["max_abs_frontal_incl_deg"], rel=1e-12)
    assert np.all(incl_y[:, 1] == 0.0)  # φ_d = 0 (eq. 1)
    # The early contact of the board foot: detected after the first pad closes, with a_ec = 1.
    foot = FEET[1] if res["boards"][0]["y"] <= 0 else FEET[0]
    # On the stiff contact every flat touchdown is an early contact too (models/lola.xml): the board's is the first
    # rising edge of the board foot's detection at or after the impact.
    tt, v = recording.scalar_series(chunks, f"/feet/{foot}/ec_detected")
    on = v[:, 0] > 0.5
    rise = tt[1:][on[1:] & ~on[:-1]]
    after = rise[rise >= res["impact_time_s"] - 0.002]
    assert len(after), "no early contact detected at the board"
    assert after[0] <= res["impact_time_s"] + 0.1
    # ... inside its window (planned, and the foot sensed in the air since), which closes in the double support
    tw, win = recording.scalar_series(chunks, f"/feet/{foot}/ec_window")
    i = int(np.searchsorted(tw, after[0], side="right")) - 1  # the value in force then (logged on change or per tick)
    assert i >= 0 and win[i, 0] == 1.0 and win[:, 0].min() == 0.0
    _, a_ec = recording.scalar_series(chunks, f"/feet/{foot}/a_ec")
    assert a_ec.max() == 1.0
    _, code = recording.scalar_series(chunks, "/feet/left/code")
    assert set(np.unique(code[:, 0])) <= set(range(16)) and 15 in code[:, 0]


def test_the_result_is_stored(early):
    res, chunks, _ = early
    stored = recording.read_recording(res["recording"])
    assert stored.result["max_abs_sagittal_incl_deg"] == res["max_abs_sagittal_incl_deg"]
    assert stored.meta.scenario == "early_contact" and stored.meta.params["board.step"] == 2
    assert stored.t_end == pytest.approx(res["sim_time_s"], abs=0.0015)


def test_edits_are_recorded_and_rerun_from_the_recording(tmp_path):
    from app.sessions import make_session
    from models.terrain import Board

    s = make_session("lola", "flat", None, {}, duration=0.8)
    rec = recording.Recorder(s, tmp_path / "edits.rrd")
    while s.tick():
        if s.ticks == 200:
            s.set_param("balance.kp_x", 1800)
        if s.ticks == 300:
            s.add_board(Board(0.6, -0.1, 0.3, 0.3, 0.01, name="user0"))
    res = s.result()
    rec.close(res)
    c = recording.read_recording(rec.path)
    assert [(round(t, 3), n, o, v) for t, n, o, v in c.param_changes] == [(0.2, "balance.kp_x", 1500.0, 1800.0)]
    assert [(round(t, 3), d["name"]) for t, d in c.boards] == [(0.3, "user0")]
    chunks, _ = recording.read_chunks(rec.path)
    comps = recording.entity_components(chunks)
    assert "TextLog:text" in comps["/events/param"] and "Mesh3D:vertex_positions" in comps["/world/boards/user0"]
    again, _ = footlab("run", "--from-recording", str(rec.path), "--json", "--no-record")
    assert again["from_recording"] == str(rec.path)
    for k in ("max_abs_sagittal_incl_deg", "max_abs_frontal_incl_deg", "distance_m", "sim_time_s"):
        assert again[k] == res[k], k
    assert [b["name"] for b in again["boards"]] == ["user0"]


def test_table_rows_merge_into_plots_and_unknown_keys_are_ignored():
    ents, shapes = expand(signal_table("lola"))
    by_path = {e.path: e for e in ents}
    fz = by_path["feet/right/F_z"]
    assert [(c.key, c.flat, c.name) for c in fz.columns] == [("lambda_d", 5, "desired"), ("lambda", 5, "measured")]
    assert shapes["V"] == (2, 3, 3) and by_path["feet/left/V/matrix"].kind == "tensor"
    assert len(by_path["feet/left/V/elements"].columns) == 9

    from app.sessions import make_session
    from app.telemetry import Telemetry

    class Sink:
        def __init__(self):
            self.batches = []

        def submit(self, b, tel):
            self.batches.append(b.payload(tel.seen))
            tel.release(b)

    def mutate(session):  # runs before the telemetry observer
        sig = session.controller.signals
        sig["not_in_table"] = 1.0
        sig["a_contact"] = np.zeros(5)  # wrong shape from the start: never logged
        if session.ticks > 30:
            sig["rho"] = np.zeros(5)  # wrong shape later: gaps (NaN), no crash

    s = make_session("lola", "flat", None, {}, duration=0.05)
    sink = Sink()
    tel = Telemetry(s, sink, flush_period_s=1e9, capacity=20)
    s.observers += [mutate, tel]
    while s.tick():
        pass
    tel.close()
    got = sink.batches
    assert sum(p["n"] for p in got) == 50
    assert all("not_in_table" not in p["num"] and "a_contact" not in p["num"] for p in got)
    assert got[0]["num"]["incl"].shape == (20, 2)
    rho = np.concatenate([p["num"]["rho"] for p in got])
    assert np.isfinite(rho[:30]).all() and np.isnan(rho[31:]).all()
    assert {"a_contact", "rho"} <= tel.warned


def test_thinning_keeps_every_value_a_plot_needs():
    rng = np.random.default_rng(0)
    data = np.repeat(rng.integers(0, 3, (40, 2)).astype(float), rng.integers(1, 6, 40), axis=0)
    data[5:9] = np.nan
    keep = thin_flat_runs(data, None)
    kept_idx = np.flatnonzero(keep)
    # Latest-at reconstruction from the kept rows equals the original at every row.
    recon = data[kept_idx[np.searchsorted(kept_idx, np.arange(len(data)), side="right") - 1]]
    assert np.array_equal(np.nan_to_num(recon, nan=-1), np.nan_to_num(data, nan=-1))
    assert keep[-1] and keep.sum() < len(data)


def test_sample_recordings_are_small_and_open():
    samples = sorted((ROOT / "recordings" / "samples").glob("*.rrd"))
    if not samples:
        pytest.skip("no samples yet (python -m app.recording writes them)")
    assert {p.name.split("-")[0] for p in samples} >= {"early_contact", "heel_only"}
    for p in samples:
        assert p.stat().st_size < 5e6, p
        c = recording.read_recording(p)
        assert c.complete and c.meta.scenario in p.name and c.t_end > 3.0
