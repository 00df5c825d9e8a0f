"""Smoke tests of `footlab reproduce` (app/reproduce.py) on synthetic results: the claim rows, their pass/miss
logic, table.md, results.json and the PNG figures. One very short real run checks that a worker returns the
series the figures read. Not tested here: the full scenario runs (that is `footlab reproduce` itself).
"""
from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from app import reproduce as rp

DT = 0.001


def fake_series(t_imp: float, fall: float | None, amp: float, foot: int = 1, t_end: float = 10.0) -> dict:
    """Tracker-like series: a bump of the sagittal inclination of height `amp` [deg] after the impact."""
    t = np.arange(6.0, fall if fall is not None else t_end, DT)
    n = len(t)
    bump = np.where(t >= t_imp, np.exp(-((t - t_imp - 0.3) / 0.15) ** 2), 0.0)
    incl = np.zeros((n, 2))
    incl[:, 1] = np.radians(amp) * bump
    incl[:, 0] = -np.radians(0.5 * amp) * bump
    fz = np.zeros((n, 2))
    fz[:, foot] = np.where(t >= t_imp, 600.0 * (1 - np.exp(-(t - t_imp) / 0.05)), 0.0)
    code = np.zeros((n, 2, 2), dtype=np.int8)
    code[t >= t_imp, foot, 0] = np.where(np.arange((t >= t_imp).sum()) % 50 < 25, 12, 4)
    code[t >= t_imp, foot, 1] = 12
    code[t >= t_imp + 0.5, foot, 1] = 15
    dw = np.zeros((n, 2, 3))
    dw[:, foot, 1] = 0.05 * bump
    a_ec = np.zeros((n, 2))
    a_ec[(t >= t_imp) & (t < t_imp + 0.2), foot] = 1.0
    b = np.zeros((n, 2))
    b[:, foot] = np.clip((t - t_imp) / 0.05, 0, 1)
    rho = np.zeros((n, 2))
    rho[:, foot] = np.clip((t - t_imp - 0.1) / 0.2, 0, 1)
    rho[:, 1 - foot] = 1 - rho[:, foot]
    w_id = -0.6 * np.sin(np.clip((t - t_imp + 0.1) / 0.3, 0, 1) * np.pi)
    ec = {"t": t, "a_ec": a_ec[:, foot], "w_id_z": w_id, "ff_raw_z": -a_ec[:, foot] * w_id,
          "ff_z": -a_ec[:, foot] * w_id * 0.9, "rho_planned": rho[:, foot], "rho_mod": rho[:, foot] * 0.9,
          "foot": foot}
    return {"t": t, "incl": incl, "fz": fz, "fz_d": fz * 0.9, "code": code, "dw": dw, "a_ec": a_ec, "b": b,
            "rho": rho, "ddz": np.zeros(n), "foot_z": np.zeros((n, 2)), "foot": foot,
            "zc": np.column_stack([0.92 + 0.03 * bump, np.full(n, 0.92), -0.01 * bump]),
            "touchdowns": np.array([[t_imp - 0.1, 1.0], [t_imp + 0.7, 0.0]]), "ec": ec}


def fake_run(key: str, fall: float | None = None, t_imp: float = 7.9, amp: float = 3.0, series=True, **metrics):
    res = {"status": "fell" if fall is not None else "ok", "fall_time_s": fall,
           "fall_reason": "torso inclination" if fall is not None else "", "steps": 11, "impact_time_s": t_imp,
           "max_abs_sagittal_incl_deg": amp, **metrics}
    sc, v = key.split("/")
    return {"key": key, "scenario": sc, "variant": v, "sets": {}, "error": None, "wall_s": 1.0, "result": res,
            "series": fake_series(t_imp, fall, amp) if series else None}


def paper_like_runs(with_sweep: bool = True) -> dict:
    """Synthetic results that reproduce every claim of the paper."""
    late = [{"foot": "left", "t_planned": 8.84, "delay_s": 0.25, "loaded": True, "liftoff_t": 9.0,
             "cp_forward": 0.15, "cp_outward": 0.02, "cp_excess_forward": 0.11, "cp_excess_outward": 0.036,
             "v_excess": 0.2, "dL_pitch_ds": 3.0, "gap_m": 0.036, "foot_vz": 0.03}]
    flat_lifts = [{"t": 1.8 + 0.8 * i, "cp_forward": 0.027, "cp_outward": -0.02, "cp_excess_forward": -0.014,
                   "cp_excess_outward": -0.004} for i in range(5)]
    runs = [
        dict(fake_run("flat/ref", series=False), liftoffs=flat_lifts),
        fake_run("flat/ref_as_heel_only", series=False),
        fake_run("flat/ref_as_toe_only", series=False),
        fake_run("early_contact/ref", amp=3.1, ec_delta_sagittal_deg=3.1, ec_delta_frontal_deg=3.7,
                 force_peaks_after_impact=2, impact_velocity_mps=0.6),
        fake_run("early_contact/new", amp=1.2, ec_delta_sagittal_deg=1.2, ec_delta_frontal_deg=1.6,
                 force_peaks_after_impact=1, impact_velocity_mps=0.6),
        fake_run("heel_only/ref", fall=8.253, amp=15.0),
        fake_run("heel_only/new", amp=4.0),
        dict(fake_run("step_down_6cm/ref", fall=9.5, amp=20.0), late=late),
        fake_run("step_down_6cm/new", amp=5.0),
        fake_run("step_down_4cm/ref", amp=8.0, max_forward_incl_deg=8.0, max_left_incl_deg=2.0),
        fake_run("step_down_4cm/new", amp=4.2, max_forward_incl_deg=4.24, max_left_incl_deg=1.6),
        fake_run("toe_only/ref", amp=5.0, max_abs_sagittal_incl_deg=5.0),
        fake_run("toe_only/new", amp=3.6, max_abs_sagittal_incl_deg=3.6),
        fake_run("uneven/ref", fall=7.0, series=False, plate_crossed=False),
        fake_run("uneven/new", series=False, plate_crossed=True),
        *(fake_run(f"step_down_{cm}cm/{v}", series=False) for cm in (1, 2, 3) for v in ("ref", "new")),
        # the step off alone (diagnostic rows): ref falls, new walks on, as the paper's ref and new on step_down
        dict(fake_run("step_off_4cm/ref", fall=9.8, t_imp=8.1, amp=8.0), late=[dict(late[0], t_planned=8.04)]),
        dict(fake_run("step_off_4cm/new", t_imp=8.1, amp=4.0), late=[dict(late[0], t_planned=8.04)]),
    ]
    if with_sweep:
        pts = [{"target_mps": 0.7, "impact_velocity_mps": 0.7, "status": "ok"},
               {"target_mps": 1.1, "impact_velocity_mps": 1.08, "status": "fell"}]
        runs += [fake_run("impact_sweep/ref", series=False, max_compensated_impact_velocity_mps=0.7,
                          max_contiguous_compensated_impact_velocity_mps=0.7, points=pts),
                 fake_run("impact_sweep/new", series=False, max_compensated_impact_velocity_mps=1.08,
                          max_contiguous_compensated_impact_velocity_mps=1.08)]
    return {r["key"]: r for r in runs}


IDS = ["ec_sagittal", "ec_frontal", "ec_force_peaks", "ec_impact_velocity", "heel_only", "step_down_6cm",
       "step_down_4cm_forward", "step_down_4cm_left", "toe_only_sagittal", "uneven", "uneven_plates",
       "impact_sweep", "step_down_ladder", "step_off_1cm", "step_off_2cm", "step_off_4cm", "step_off_6cm", "flat_ref"]


def test_rows_of_a_paper_like_result_all_pass():
    rows = {r["id"]: r for r in rp.build_rows(paper_like_runs())}
    assert list(rows) == IDS
    for rid in ("ec_sagittal", "ec_frontal", "ec_force_peaks", "heel_only", "step_down_6cm",
                "step_down_4cm_forward", "step_down_4cm_left", "toe_only_sagittal", "uneven", "flat_ref"):
        assert rows[rid]["result"] == "pass", rows[rid]
    for rid in ("ec_sagittal", "ec_frontal", "ec_force_peaks", "heel_only", "step_down_6cm", "toe_only_sagittal",
                "impact_sweep"):
        assert rows[rid]["direction_match"] is True, rid
    assert rows["ec_sagittal"]["paper_ref"] == "3.1°" and rows["ec_sagittal"]["paper_new"].startswith("1.2°")
    assert rows["ec_frontal"]["paper_ref"] == "3.7°" and rows["ec_frontal"]["paper_new"].startswith("1.6°")
    assert rows["ec_sagittal"]["values"]["change_pct"] == pytest.approx(100 * (1.2 - 3.1) / 3.1)
    assert rows["ec_force_peaks"]["note"].startswith("ref bounces")
    assert "8.253" in rows["heel_only"]["paper_ref"] and "8.253" in rows["heel_only"]["ours_ref"]
    assert rows["step_down_4cm_forward"]["paper_new"] == "-47 %"
    assert rows["step_down_4cm_forward"]["values"]["change_pct"] == pytest.approx(-47.0)
    assert rows["step_down_4cm_left"]["paper_new"] == "-20 %" and rows["toe_only_sagittal"]["paper_new"] == "-28 %"
    assert rows["impact_sweep"]["ours_new"] == "1.08 m/s (fastest that walked); every point walked up to 1.08 m/s"
    assert rows["impact_sweep"]["ours_ref"] == ("0.70 m/s (fastest that walked); every point walked up to 0.70 m/s, "
                                                "fell at 1.08 m/s")
    assert "1.08" in rows["impact_sweep"]["paper_new"]
    assert rows["impact_sweep"]["note"] == "ref points (impact m/s: status): 0.70 ok, 1.08 fell"


def test_the_impact_sweep_row_ranks_by_the_speed_up_to_which_every_point_walked():
    """The paper's "up to 1.08 m/s can be compensated" is a bound below which nothing fell. A sweep whose fastest
    walking point sits above a point that fell (our new: 0.55 ok, 0.76 fell, 0.84 ok) is shown with both figures,
    and the direction follows the bound, not the fastest point."""
    from app.scenarios_lola import contiguous_survival

    pts = [{"target_mps": v, "impact_velocity_mps": iv, "status": st}
           for v, iv, st in ((0.4, 0.34, "fell"), (0.6, 0.55, "ok"), (0.8, 0.76, "fell"), (0.9, 0.84, "ok"))]
    assert contiguous_survival(pts) is None  # the slowest fell
    assert contiguous_survival(pts[1:]) == 0.55 and contiguous_survival(pts[1:2] + pts[3:]) == 0.84
    assert contiguous_survival(list(reversed(pts[1:]))) == 0.55  # sorted by target speed, not by list order
    runs = paper_like_runs()
    runs["impact_sweep/ref"]["result"].update(max_compensated_impact_velocity_mps=0.55,
                                              max_contiguous_compensated_impact_velocity_mps=0.55)
    runs["impact_sweep/new"]["result"].update(max_compensated_impact_velocity_mps=0.84,
                                              max_contiguous_compensated_impact_velocity_mps=None)
    row = {r["id"]: r for r in rp.build_rows(runs)}["impact_sweep"]
    assert row["ours_new"] == "0.84 m/s (fastest that walked); none walked up to it: the slowest point fell"
    assert row["direction_match"] is False  # 0.84 > 0.55, but nothing is compensated "up to" a speed in new
    assert row["values"] == {"ref": 0.55, "new": 0.84, "ref_contiguous": 0.55, "new_contiguous": None}


def test_the_runs_table_lists_every_sweep_point_with_its_sets_and_why():
    runs = paper_like_runs()
    runs["impact_sweep/new"]["result"]["points"] = [
        {"target_mps": 0.8, "impact_velocity_mps": 0.763, "status": "fell", "fall_time_s": 9.499,
         "sets": {"pattern.h_step": 0.07, "pattern.fall_frac": 0.25634765625, "board.height": 0.035},
         "why": ["late contact: left foot, planned touchdown t=8.840 s, carried 100 N only 188 ms later"]},
        {"target_mps": 0.9, "impact_velocity_mps": 0.839, "status": "ok", "fall_time_s": None, "sets": {}, "why": []}]
    md = rp.format_table(rp.build_rows(runs), runs)
    assert ("| impact_sweep/new @ 0.76 m/s | pattern.h_step=0.07 pattern.fall_frac=0.256348 board.height=0.035 | "
            "fell | 9.499 | — | — | late contact: left foot") in md
    assert "| impact_sweep/new @ 0.84 m/s | — | ok | — | — | — | — |" in md


def test_rows_report_misses_and_missing_runs():
    runs = paper_like_runs(with_sweep=False)
    runs["early_contact/new"]["result"].update(ec_delta_sagittal_deg=2.0, force_peaks_after_impact=1)  # -35 %
    runs["early_contact/ref"]["result"]["force_peaks_after_impact"] = 1
    runs["heel_only/new"]["result"].update(status="fell", fall_time_s=9.0)
    runs["step_down_4cm/new"]["result"]["max_forward_incl_deg"] = 6.5  # -19 %: direction right, bar missed
    runs["uneven/new"]["result"]["plate_crossed"] = False
    runs["flat/ref"]["result"]["status"] = "fell"
    del runs["toe_only/new"]
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    assert rows["ec_sagittal"]["result"] == "miss" and rows["ec_sagittal"]["direction_match"] is True
    assert rows["ec_force_peaks"]["result"] == "pass" and rows["ec_force_peaks"]["note"].startswith("both show one")
    assert rows["ec_force_peaks"]["direction_match"] is None
    assert rows["heel_only"]["result"] == "miss" and "heel_only" in rows
    assert rows["step_down_4cm_forward"]["result"] == "miss"
    assert rows["step_down_4cm_forward"]["direction_match"] is True
    assert rows["uneven"]["result"] == "miss" and rows["flat_ref"]["result"] == "miss"
    assert rows["toe_only_sagittal"]["result"] == "n/a" and rows["toe_only_sagittal"]["ours_new"] == "n/a"
    assert rows["impact_sweep"]["ours_new"] == "not run" and rows["impact_sweep"]["note"] == "not run"


def test_a_run_that_raised_is_named_on_its_rows():
    runs = paper_like_runs()
    runs["toe_only/new"].update(result=None, series=None, error="RuntimeError: boom")
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    assert "toe_only/new: RuntimeError: boom" in rows["toe_only_sagittal"]["note"]
    assert "boom" not in rows["heel_only"]["note"]


def test_outputs_table_json_and_figures(tmp_path):
    runs = paper_like_runs()
    rows = rp.build_rows(runs)
    paths = rp.write_outputs(runs, rows, tmp_path, quick=True, jobs=rp.plan_jobs(True, {"flat": None}))
    table = (tmp_path / "table.md").read_text()
    claims = [ln for ln in table.splitlines() if ln.startswith("| ") and ln[2].isdigit()]
    assert len(claims) == len(IDS)
    assert "| 3.1° |" in table and "| pass |" in table and "toe_only/new" in table
    raw = json.loads((tmp_path / "results.json").read_text())
    assert raw["runs"]["early_contact/new"]["result"]["ec_delta_sagittal_deg"] == 1.2
    assert "series" not in raw["runs"]["early_contact/new"] and len(raw["rows"]) == len(IDS)
    names = sorted(p.split("/")[-1] for p in paths["figures"])
    assert names == sorted(rp.FIGURES)
    for name in names:
        data = (tmp_path / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000, name


def test_the_late_contact_figure_needs_a_late_contact_with_its_liftoff(tmp_path):
    runs = paper_like_runs()
    assert rp._fig_late_contacts(rp.pyplot(), {k: dict(r, late=[]) for k, r in runs.items()}) is None
    no_liftoff = [dict(runs["step_down_6cm/ref"]["late"][0], liftoff_t=None, cp_forward=None, cp_outward=None)]
    assert rp._fig_late_contacts(rp.pyplot(), {"step_down_6cm/ref": dict(runs["step_down_6cm/ref"],
                                                                          late=no_liftoff)}) is None
    written = rp.write_figures({"step_down_6cm/ref": runs["step_down_6cm/ref"]}, tmp_path)
    assert [p.name for p in written] == ["fig16_step_down_sagittal.png", "fig16b_step_down_com_height.png",
                                         "fig_late_contacts.png"]
    # The CoP limit line: sole half length 11 cm minus balance.cop_margin, the runs' --set value when there is one.
    fig = rp._fig_late_contacts(rp.pyplot(), {"step_down_6cm/ref": runs["step_down_6cm/ref"]})
    assert fig.axes[1].lines[0].get_ydata()[0] == pytest.approx(9.0)
    # The first panel: the gap at the planned touchdown [cm] against the delay [ms].
    assert fig.axes[0].collections[0].get_offsets().tolist() == [[pytest.approx(3.6), pytest.approx(250.0)]]
    fig = rp._fig_late_contacts(rp.pyplot(), {"step_down_6cm/ref": dict(runs["step_down_6cm/ref"],
                                                                          sets={"balance.cop_margin": "0.01"})})
    assert fig.axes[1].lines[0].get_ydata()[0] == pytest.approx(10.0)
    # results.json of an older reproduce has no gap: the panel stays empty, the others are drawn
    old = [{k: v for k, v in c.items() if k not in ("gap_m", "foot_vz")} for c in runs["step_down_6cm/ref"]["late"]]
    fig = rp._fig_late_contacts(rp.pyplot(), {"step_down_6cm/ref": dict(runs["step_down_6cm/ref"], late=old)})
    assert not fig.axes[0].collections and fig.axes[1].collections


def test_the_step_down_com_height_figure_plots_the_height_error_and_the_other_foot():
    """fig16b: left, z_c - z_c,ref [cm] of each variant over the step (the bump of the synthetic series: 3 cm at
    most); right, the other foot's TCP height [cm]; a results.json from before the series had "zc" draws nothing."""
    runs = {k: v for k, v in paper_like_runs().items() if k.startswith("step_down_6cm/")}
    fig = rp._fig16_com_height(rp.pyplot(), runs)
    ax_z, ax_f = fig.axes[:2]
    ys = [ln.get_ydata() for ln in ax_z.lines if len(ln.get_ydata()) > 2]
    assert len(ys) == 3 and all(max(y) == pytest.approx(3.0, abs=0.05) and min(y) >= 0.0 for y in ys[:2])
    assert min(ys[2]) == pytest.approx(-1.0, abs=0.02)  # new's own offset, dashed
    assert any(len(ln.get_ydata()) > 2 and max(abs(np.asarray(ln.get_ydata()))) == 0.0 for ln in ax_f.lines)
    old = {k: dict(r, series={n: v for n, v in r["series"].items() if n != "zc"}) for k, r in runs.items()}
    assert rp._fig16_com_height(rp.pyplot(), old) is None


def test_the_step_off_figure_aligns_each_run_on_its_own_step_off():
    """fig16c: every run against the time from the planned touchdown of its late contact with the largest gap
    (step_down's step up can be a late contact of a few mm too); runs without a late contact are left out."""
    runs = paper_like_runs()
    fig = rp._fig16c(rp.pyplot(), runs)
    lines = [ln for ln in fig.axes[0].lines if len(ln.get_xdata()) > 2]
    assert len(lines) == 2 and all(min(ln.get_xdata()) == pytest.approx(-1.0, abs=2e-3) for ln in lines)
    step_up = dict(runs["step_off_4cm/new"]["late"][0], t_planned=7.24, gap_m=0.003)
    assert rp._step_off_touchdown(dict(runs["step_off_4cm/new"],
                                       late=[step_up, *runs["step_off_4cm/new"]["late"]])) == 8.04
    assert rp._step_off_touchdown({"late": []}) is None
    assert rp._fig16c(rp.pyplot(), {k: dict(r, late=[]) for k, r in runs.items()}) is None


def test_figures_skip_missing_runs(tmp_path):
    runs = {k: v for k, v in paper_like_runs().items() if k.startswith("toe_only/")}
    written = rp.write_figures(runs, tmp_path)
    assert [p.name for p in written] == ["fig17_toe_only_sagittal.png"]


def test_plan_jobs_and_the_optional_sweep():
    def custom_run(variant, sets, seed=0, duration=None, speeds=(0.4, 0.6, 0.8, 0.9, 1.0, 1.1, 1.2)):
        return {}

    sweep = SimpleNamespace(custom_run=custom_run)
    names = {"flat", "early_contact", "heel_only", "toe_only", "step_down", "uneven"}
    jobs = rp.plan_jobs(False, dict.fromkeys(names))
    keys = [j.key for j in jobs]
    assert len(keys) == 38 and len(set(keys)) == 38 and "flat/ref" in keys and "flat/new" not in keys
    plates = {j.key: j.sets for j in jobs if j.key.startswith("uneven_plate")}  # 9 plates besides seed 1's
    assert plates == {f"uneven_plate{s}/{v}": {"plate.seed": str(s)} for s in (0, 2, 3, 4, 5, 6, 7, 8, 9)
                      for v in ("ref", "new")}
    sd = {j.key: j.sets for j in jobs if j.scenario == "step_down"}
    assert sd["step_down_6cm/ref"] == {"board.height": "0.06"} and sd["step_down_4cm/new"] == {"board.height": "0.04"}
    assert {k: v["board.height"] for k, v in sd.items() if k.split("/")[0] in ("step_down_1cm", "step_down_3cm")} == {
        "step_down_1cm/ref": "0.01", "step_down_1cm/new": "0.01", "step_down_3cm/ref": "0.03",
        "step_down_3cm/new": "0.03"}
    quick = rp.plan_jobs(True, {**dict.fromkeys(names), "impact_sweep": sweep})
    qk = {j.key: j for j in quick}
    assert len(quick) == 21 and qk["impact_sweep/new"].quick and quick[0].scenario == "impact_sweep"
    assert rp._sweep_kwargs(sweep, qk["impact_sweep/new"]) == {"speeds": (0.4, 0.9, 1.2)}
    assert rp._sweep_kwargs(sweep, rp.Job("impact_sweep/new", "impact_sweep", "new")) == {}
    assert all(j.sets["pattern.n_steps"] == "10" for j in quick)
    assert qk["early_contact/new"].extras and not qk["heel_only/new"].extras
    so = {j.key: j.sets for j in rp.plan_jobs(False, dict.fromkeys(names | {"step_off"})) if j.scenario == "step_off"}
    assert so == {f"step_off_{cm}cm/{v}": {"platform.height": f"{cm / 100:g}"} for cm in (1, 2, 4, 6) for v in ("ref", "new")}


def test_step_off_rows_are_information():
    """The diagnostic step_off rows show both outcomes and never pass or miss (not a paper claim)."""
    runs = paper_like_runs(with_sweep=False)
    runs["step_off_1cm/ref"] = {"key": "step_off_1cm/ref", "result": {"status": "fell", "fall_time_s": 9.41}}
    runs["step_off_1cm/new"] = {"key": "step_off_1cm/new", "result": {"status": "ok", "steps": 13}}
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    r1, r2 = rows["step_off_1cm"], rows["step_off_2cm"]
    assert r1["ours_ref"] == "falls at t = 9.410 s" and r1["ours_new"] == "walks on (13 steps)"
    assert r1["result"] == "n/a" and r2["result"] == "n/a" and r2["ours_ref"] == "not run"
    assert r1["note"].startswith("new walks on where ref falls") and r2["note"] == ""
    runs["step_off_4cm/ref"] = {"key": "step_off_4cm/ref", "result": {"status": "ok", "max_abs_sagittal_incl_deg": 2.7}}
    runs["step_off_4cm/new"] = {"key": "step_off_4cm/new", "result": {"status": "ok", "max_abs_sagittal_incl_deg": 2.0}}
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    assert rows["step_off_4cm"]["note"] == "max sagittal inclination 2.70° (ref) -> 2.00° (new), -26 %"
    assert rows["step_off_4cm"]["result"] == "n/a" and "4 cm" in rows["step_off_4cm"]["bar"]
    assert rows["step_down_4cm_forward"]["note"].endswith("the step off alone (step_off 4 cm): ref walks on, new walks on")
    assert "step_off 6 cm" not in rows["step_down_6cm"]["note"]  # not run
    assert "6 cm" in rows["step_off_6cm"]["bar"] and rows["step_off_6cm"]["ours_new"] == "not run"


def test_hume_without_its_module_exits_2(monkeypatch, capsys):
    real = rp.importlib.util.find_spec
    monkeypatch.setattr(rp.importlib.util, "find_spec",
                        lambda name, *a: None if name == "app.hume_reproduce" else real(name, *a))
    cmd = SimpleNamespace(robot="hume", out="unused", json=False, quick=True)
    assert rp.main(cmd) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "hume" in err[0]


def test_one_short_worker_run_returns_the_figure_series():
    out = rp.run_job(rp.Job("early_contact/new", "early_contact", "new", {"pattern.n_steps": "10"}, duration=0.5,
                            extras=True))
    assert out["error"] is None, out["error"]
    s = out["series"]
    assert out["result"]["status"] == "ok" and len(s["t"]) >= 490
    for k in ("incl", "fz", "code", "dw", "a_ec", "b", "rho"):
        assert len(s[k]) == len(s["t"]), k
    assert set(s["ec"]) >= {"t", "a_ec", "w_id_z", "ff_raw_z", "ff_z", "rho_planned", "rho_mod", "foot"}
    assert len(s["ec"]["t"]) == len(s["t"]) and np.all(np.isfinite(s["ec"]["rho_planned"]))
    assert s["touchdowns"].shape[1] == 2 and len(s["touchdowns"]) > 5
    assert out["tips"] == [] and out["early"] == []  # standing 0.5 s: no foot on an edge, no early contact


def test_a_reduction_measured_up_to_a_fall_is_a_miss():
    """toe_only/new falling (it walks on in the paper) turns a lower maximum into a miss, named in the note."""
    runs = paper_like_runs(with_sweep=False)
    assert {r["id"]: r for r in rp.build_rows(runs)}["toe_only_sagittal"]["result"] == "pass"
    runs["toe_only/new"]["result"].update(status="fell", fall_time_s=10.1)
    row = {r["id"]: r for r in rp.build_rows(runs)}["toe_only_sagittal"]
    assert row["result"] == "miss" and row["direction_match"] is True
    assert "walks on in the paper" in row["note"]
    runs["step_down_4cm/ref"]["result"].update(status="fell", fall_time_s=10.0)
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    assert rows["step_down_4cm_forward"]["result"] == "miss" and rows["step_down_4cm_left"]["result"] == "miss"
    assert rows["step_down_4cm_forward"]["direction_match"] is True  # ref fell, new walked lower: a direction
    # both fell: both maxima are the fall threshold; a few hundredths of a degree decide nothing
    for key, name, rid in (("step_down_4cm", "max_forward_incl_deg", "step_down_4cm_forward"),
                           ("toe_only", "max_abs_sagittal_incl_deg", "toe_only_sagittal")):
        why = "torso inclination 20.0 deg > 20 deg"
        runs[f"{key}/ref"]["result"].update(status="fell", fall_time_s=9.6, fall_reason=why, **{name: 20.02})
        runs[f"{key}/new"]["result"].update(status="fell", fall_time_s=9.7, fall_reason=why, **{name: 20.01})
        row = {r["id"]: r for r in rp.build_rows(runs)}[rid]
        assert row["result"] == "miss" and row["direction_match"] is None
        assert "both fell: their maxima are the fall threshold, no direction" in row["note"]
        # a ref that fell only after its maximum was taken (3.5 deg, below the threshold) still compares
        runs[f"{key}/ref"]["result"][name] = 3.54
        row = {r["id"]: r for r in rp.build_rows(runs)}[rid]
        assert row["direction_match"] is False and "no direction" not in row["note"]


def test_a_run_that_walked_past_its_board_is_a_miss():
    """A board run whose board foot never touched the board (the robot drifted past it) proves nothing: the
    rows that use it are misses, named in the note, even where the numbers would pass."""
    runs = paper_like_runs(with_sweep=False)
    for key in ("heel_only/ref", "heel_only/new", "step_down_4cm/ref", "step_down_4cm/new"):
        runs[key]["result"].update(board_foot="right", board_touched_by=["right"])
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    assert rows["heel_only"]["result"] == "pass" and rows["step_down_4cm_forward"]["result"] == "pass"
    runs["heel_only/new"]["result"]["board_touched_by"] = []
    runs["step_down_4cm/new"]["result"]["board_touched_by"] = ["left"]
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    assert rows["heel_only"]["result"] == "miss" and "new never touched the board" in rows["heel_only"]["note"]
    assert rows["step_down_4cm_forward"]["result"] == "miss" and rows["step_down_4cm_left"]["result"] == "miss"
    assert "right foot" in rows["step_down_4cm_left"]["note"]


def test_step_down_ladder_row_reports_the_largest_board_walked():
    """Fig. 16 in one row: the paper's ref walks 4 cm and falls at 6 cm, new walks 6 cm. A run that missed its
    board walked nothing; a variant none of whose runs ran is "not run"."""
    rows = {r["id"]: r for r in rp.build_rows(paper_like_runs())}
    lad = rows["step_down_ladder"]
    assert (lad["ours_ref"], lad["ours_new"], lad["direction_match"]) == ("4 cm", "6 cm", True)
    assert lad["result"] == "n/a" and lad["values"] == {"ref_cm": 4, "new_cm": 6}
    assert lad["paper_ref"].startswith("4 cm") and lad["paper_new"] == "6 cm"
    assert "ref: 1 cm walks on, 2 cm walks on, 3 cm walks on, 4 cm walks on, 6 cm falls" in lad["note"]
    runs = paper_like_runs()
    runs["step_down_6cm/new"]["result"].update(board_foot="right", board_touched_by=[])
    runs["step_down_4cm/new"]["result"].update(status="fell", fall_time_s=9.1)
    lad = {r["id"]: r for r in rp.build_rows(runs)}["step_down_ladder"]
    assert lad["ours_new"] == "3 cm" and lad["direction_match"] is False and "6 cm board missed" in lad["note"]
    for cm in (1, 2, 3, 4, 6):
        runs[f"step_down_{cm}cm/ref"]["result"].update(status="fell", fall_time_s=9.0)
        del runs[f"step_down_{cm}cm/new"]
    lad = {r["id"]: r for r in rp.build_rows(runs)}["step_down_ladder"]
    assert (lad["ours_ref"], lad["ours_new"], lad["direction_match"]) == ("none (every height fell)", "not run", None)
    runs["step_down_6cm/ref"]["result"].update(status="ok", fall_time_s=None, board_foot="right", board_touched_by=[])
    lad = {r["id"]: r for r in rp.build_rows(runs)}["step_down_ladder"]
    assert lad["ours_ref"] == "none (every height fell or missed its board)" and "6 cm board missed" in lad["note"]


def test_set_reaches_every_run_and_the_table_says_so():
    """`footlab reproduce --set`: robot parameters only, checked before anything runs; they go into every job
    (next to the job's own scenario values) and the table's title names them."""
    sets = rp.robot_sets(["pattern.hold_for_contact=1", "balance.kp_x = 1600"])
    assert sets == {"pattern.hold_for_contact": "1", "balance.kp_x": "1600"}
    names = {"flat", "early_contact", "heel_only", "toe_only", "step_down", "uneven"}
    jobs = rp.plan_jobs(False, dict.fromkeys(names), sets)
    assert all(j.sets.items() >= sets.items() for j in jobs)
    assert {j.key: j.sets["board.height"] for j in jobs if j.key.startswith("step_down_6cm/")} == {
        "step_down_6cm/ref": "0.06", "step_down_6cm/new": "0.06"}
    for bad, why in ((["board.height=0.02"], "not a LOLA robot parameter"), (["balance.kp_x=1e9"], "range"),
                     (["pattern.hold_for_contact"], "KEY=VALUE")):
        with pytest.raises(ValueError, match=why):
            rp.robot_sets(bad)
    title = rp.format_table(rp.build_rows(paper_like_runs()), sets=sets).splitlines()[0]
    assert "--set pattern.hold_for_contact=1 --set balance.kp_x=1600" in title and "not the defaults" in title
    assert "--set" not in rp.format_table(rp.build_rows(paper_like_runs())).splitlines()[0]


def test_cli_refuses_a_bad_set_before_running(capsys):
    """`footlab reproduce --set` with a scenario key, a bad value or no '=': one line on stderr, exit 2, and no
    run started (this returns at once)."""
    from app.cli import main

    for bad, why in (("board.height=0.02", "not a LOLA robot parameter"), ("pattern.hold_for_contact=3",
                                                                           "not a boolean"), ("bogus", "KEY=VALUE")):
        assert main(["reproduce", "--set", bad, "--out", "/nonexistent/never-written"]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("footlab: error: reproduce:") and why in err[0]


def test_an_early_contact_row_is_void_when_a_run_falls_inside_its_window():
    """Δ inclination is taken within 0.5 s of the impact: a run that falls inside that window has its Δ run into
    the fall, and the rows must not pass on it (ref falling 0.2 s after the impact with Δ 19.9° against new's 11°
    read as a -45 % pass)."""
    runs = paper_like_runs()
    runs["early_contact/ref"]["result"].update(status="fell", fall_time_s=8.1, impact_time_s=7.9,
                                               ec_delta_sagittal_deg=19.9, ec_delta_frontal_deg=19.9)
    runs["early_contact/new"]["result"].update(impact_time_s=7.9, ec_delta_sagittal_deg=11.0,
                                               ec_delta_frontal_deg=11.0)
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    for rid in ("ec_sagittal", "ec_frontal"):
        assert rows[rid]["result"] == "miss" and rows[rid]["direction_match"] is True
        assert "ref fell within 0.5 s of the impact: Δ runs into the fall: miss" in rows[rid]["note"]
    runs["early_contact/ref"]["result"]["fall_time_s"] = 9.2  # after the window: the Δ stands
    assert {r["id"]: r for r in rp.build_rows(runs)}["ec_sagittal"]["result"] == "pass"


def test_the_fall_mark_sits_at_the_fall_or_says_it_came_later():
    """Figures: × at the last sample at or before the fall when the fall is in the plotted window; > at the
    window's end (and "after this window" in the legend) when the run fell later."""
    plt = rp.pyplot()
    fig, ax = plt.subplots()
    s = {"t": np.arange(0.0, 3.0, 0.001)}
    y = np.sin(s["t"])
    m = s["t"] <= 2.0
    rp._mark_fall(ax, s, y, {"status": "fell", "fall_time_s": 1.5}, s["t"] <= 2.0, "k")
    rp._mark_fall(ax, s, y, {"status": "fell", "fall_time_s": 2.7}, m, "r")
    rp._mark_fall(ax, s, y, {"status": "ok", "fall_time_s": None}, m, "b")
    (x1, y1), (x2, y2) = [(ln.get_xdata()[0], ln.get_ydata()[0]) for ln in ax.lines]
    assert [ln.get_marker() for ln in ax.lines] == ["x", ">"]
    assert x1 == pytest.approx(1.5) and y1 == pytest.approx(np.sin(1.5)) and x2 == pytest.approx(2.0)
    assert rp._fell_label("ref", {"status": "fell", "fall_time_s": 2.7}, 2.0) == \
        "ref (fell at 2.70 s, after this window: >)"
    assert rp._fell_label("ref", {"status": "fell", "fall_time_s": 1.5}, 2.0) == "ref (fell at 1.50 s: ×)"
    plt.close(fig)


def test_only_runs_the_selected_runs_and_the_table_says_so(tmp_path, capsys):
    """`--only PREFIX ...` keeps the runs whose key starts with a prefix (repeated flags merge), refuses a prefix that
    matches no run before anything runs, and the table's title names the subset; rows left out read n/a."""
    from app.cli import main

    jobs = rp.plan_jobs(True)
    keys = [j.key for j in rp.select_jobs(jobs, ["step_down_6cm", "early_contact/new"])]
    assert keys == ["step_down_6cm/ref", "early_contact/new", "step_down_6cm/new"]  # plan order kept
    assert rp.select_jobs(jobs, []) == jobs
    with pytest.raises(ValueError, match="--only step_down_5cm: matches no run; the runs are impact_sweep/ref"):
        rp.select_jobs(jobs, ["step_down_5cm"])
    assert main(["reproduce", "--only", "nope", "--out", "/nonexistent/never-written"]) == 2
    assert "matches no run" in capsys.readouterr().err
    out = tmp_path / "sub"
    assert main(["reproduce", "--quick", "--only", "step_off_1cm/ref", "--only", "flat/ref_as_heel", "--out",
                 str(out)]) == 0
    table = (out / "table.md").read_text()
    assert table.splitlines()[0] == ("# footlab reproduce --robot lola --quick (shortened runs: not the paper's setup)"
                                     " --only step_off_1cm/ref flat/ref_as_heel (a subset: the rows of runs left out "
                                     "read not run / n/a)")
    runs = [ln.split(" | ")[0].lstrip("| ") for ln in table.splitlines()
            if ln.startswith("| ") and " | " in ln and ln.split(" | ")[0].lstrip("| ") not in ("run", "#")
            and not ln.split(" | ")[0].lstrip("| ").isdigit()]
    assert runs == ["flat/ref_as_heel_only", "step_off_1cm/ref"]


def test_every_reference_walks_flat_with_its_own_method_switches():
    """Issue 3: "every ref walks flat". Besides all-off (early_contact's and uneven's ref), reproduce walks flat
    ground with heel_only's ref switches (early contact only) and toe_only's (early contact + partial footholds;
    step_down's ref is the same set); one of them falling is a miss of the flat row, named in our ref column."""
    from app import scenarios

    sets = rp.reference_switch_sets(scenarios.SCENARIOS)
    assert set(sets) == {"heel_only", "toe_only"}
    assert sets["heel_only"] == {"early_contact.enabled": "1", "partial.enabled": "0", "com_accel.enabled": "0"}
    assert sets["toe_only"] == {"early_contact.enabled": "1", "partial.enabled": "1", "com_accel.enabled": "0"}
    jobs = {j.key: j for j in rp.plan_jobs(sets={"balance.kp_x": "1600"})}
    j = jobs["flat/ref_as_toe_only"]
    assert (j.scenario, j.variant) == ("flat", "ref")
    assert j.sets == {**sets["toe_only"], "balance.kp_x": "1600"}
    from app.runner import LolaSession

    s = LolaSession("flat", "ref", j.sets, duration=0.01)
    assert (s.params["early_contact.enabled"], s.params["partial.enabled"], s.params["com_accel.enabled"]) == (1, 1, 0)

    runs = paper_like_runs()
    runs["flat/ref_as_heel_only"] = fake_run("flat/ref", series=False)
    runs["flat/ref_as_toe_only"] = fake_run("flat/ref", fall=6.2, series=False)
    row = {r["id"]: r for r in rp.build_rows(runs)}["flat_ref"]
    assert row["result"] == "miss"
    assert "toe_only and step_down's ref switches: falls at t = 6.200 s" in row["ours_ref"]
    assert "heel_only's ref switches: walks on" in row["ours_ref"]
    runs["flat/ref_as_toe_only"] = fake_run("flat/ref", series=False)
    assert {r["id"]: r for r in rp.build_rows(runs)}["flat_ref"]["result"] == "pass"
    del runs["flat/ref_as_toe_only"]  # not run (--only): every ran ref walked, but not every reference ran
    row = {r["id"]: r for r in rp.build_rows(runs)}["flat_ref"]
    assert row["result"] == "n/a" and row["note"] == "not run: toe_only and step_down's ref switches"
    assert "toe_only and step_down's ref switches: not run" in row["ours_ref"]


def test_the_runs_table_says_why_a_run_fell():
    """run_job attaches a FallDiagnosis; a fallen run keeps its `causes()` (the last late contact and the last foot
    modification at a kinematic limit: the lift-off and saturation lines are left to `footlab trace`), and the
    Runs table shows them; a run that walks has none."""
    class _Diag:
        t_fall = None

        def causes(self, t_fall):
            _Diag.t_fall = t_fall
            return ["late contact: right foot, planned touchdown t=8.040 s, carried 100 N only 155 ms later",
                    "left foot tilt modification at its limit (hybrid.max_tilt 0.25) from t=8.821 s for 30 ms"]

    why = rp.why_lines(_Diag(), {"status": "fell", "fall_time_s": 9.4})
    assert [w[:12] for w in why] == ["late contact", "left foot ti"] and _Diag.t_fall == 9.4
    assert rp.why_lines(_Diag(), {"status": "ok", "fall_time_s": None}) == []
    out = rp.run_job(rp.Job("step_off_5cm/ref", "step_off", "ref", {"platform.height": "0.05"}))
    assert out["error"] is None and out["result"]["status"] == "fell"
    assert out["why"] and out["why"][0].startswith("late contact: ")
    runs = paper_like_runs()
    runs["step_off_5cm/ref"] = out
    md = rp.format_table(rp.build_rows(runs), runs)
    assert "| why |" in md and "late contact: " in md
    key = "toe_only/new"  # a run that walked on with its height control railed: the warning is its why
    runs[key] = {**runs[key], "result": {**runs[key]["result"],
                                         "warnings": ["a foot's height modification reached its limit"]}}
    md = rp.format_table(rp.build_rows(runs), runs)
    (row,) = [ln for ln in md.splitlines() if ln.startswith(f"| {key} |")]
    assert "warning: a foot's height modification reached its limit" in row


def test_vary_tables_every_claim_at_every_value(tmp_path, monkeypatch, capsys):
    """`footlab reproduce --vary KEY=a,b`: the whole job list once per value, the value in every job next to the
    --set ones, each value's outputs in DIR/KEY=VALUE/, and sensitivity.md counting passes and directions over
    the values. The runs are synthetic (run_all replaced): at 0.02 heel_only's new falls too."""
    from app import reproduce_vary
    from app.cli import main

    seen = []

    def fake_run_all(jobs, workers=2, show_progress=True):
        seen.append(jobs)
        runs = paper_like_runs()
        if jobs[0].sets.get("pattern.zmp_shift") == "0.02":
            runs["heel_only/new"]["result"].update(status="fell", fall_time_s=9.0)
        return runs

    monkeypatch.setattr(rp, "run_all", fake_run_all)
    assert main(["reproduce", "--vary", "pattern.zmp_shift=0,0.02", "--set", "balance.kp_x=1600",
                 "--out", str(tmp_path)]) == 0
    assert [{j.sets["pattern.zmp_shift"] for j in jobs} for jobs in seen] == [{"0"}, {"0.02"}]
    assert all(j.sets["balance.kp_x"] == "1600" for jobs in seen for j in jobs)
    for v in ("0", "0.02"):
        assert (tmp_path / f"pattern.zmp_shift={v}" / "table.md").exists()
        assert f"--set pattern.zmp_shift={v}" in (tmp_path / f"pattern.zmp_shift={v}" / "table.md").read_text()
    md = (tmp_path / "sensitivity.md").read_text()
    assert "pattern.zmp_shift=0 (default)" in md and "pattern.zmp_shift=0.02 |" in md
    row = next(ln for ln in md.splitlines() if ln.startswith("| 5 |"))
    assert "pass: falls 8.25 / walks" in row and "miss: falls 8.25 / falls 9.00" in row
    assert row.endswith("| 1/2 | 1/2 |")
    data = json.loads((tmp_path / "sensitivity.json").read_text())
    heel = next(r for r in data["rows"] if r["id"] == "heel_only")
    assert (heel["passes"], heel["misses"], data["default"]) == (1, 1, "0")
    assert ("Passes per value, of the claims judged there (the n/a rows are information): "
            "pattern.zmp_shift=0: 10/10, pattern.zmp_shift=0.02: 9/10") in md  # heel_only
    assert (tmp_path / "fig_sensitivity.png").stat().st_size > 10_000
    capsys.readouterr()
    for bad, why in (("board.height=0,1", "--vary board.height: not a LOLA robot parameter"),
                     ("pattern.zmp_shift=0,0.5", "out of range"), ("pattern.zmp_shift=0,0", "given twice"),
                     ("pattern.zmp_shift", "KEY=a,b,c")):
        assert main(["reproduce", "--vary", bad, "--out", str(tmp_path / "never")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and why in err[0], err
    assert main(["reproduce", "--vary", "balance.kp_x=1500,1600", "--set", "balance.kp_x=1600"]) == 2
    assert "vary it or hold it" in capsys.readouterr().err
    assert len(seen) == 2 and not (tmp_path / "never").exists()  # nothing ran for a refused --vary
    # the default is marked however the value is written (1.65e7 is hybrid.c_z's, read back as 16500000)
    assert main(["reproduce", "--vary", "hybrid.c_z=1.65e7,5e7", "--out", str(tmp_path / "cz")]) == 0
    assert "hybrid.c_z=16500000 (default)" in (tmp_path / "cz" / "sensitivity.md").read_text()
    assert reproduce_vary.short("falls at t = 9.351 s") == "falls 9.35"


def test_vary_with_sets_a_second_parameter_value_for_value(tmp_path, monkeypatch, capsys):
    """`--vary servo.kp=... --vary-with hybrid.c_z=...`: every job of a value carries both of its pair, the heads
    and columns name both, the defaults' pair alone is marked default; refused: unequal counts, the same key, a
    --vary-with without --vary, and a Hume run (synthetic runs, as above)."""
    from app.cli import main

    seen = []

    def fake_run_all(jobs, workers=2, show_progress=True):
        seen.append(jobs)
        return paper_like_runs()

    monkeypatch.setattr(rp, "run_all", fake_run_all)
    assert main(["reproduce", "--vary", "servo.kp=2e4,1e5", "--vary-with", "hybrid.c_z=1.65e7,3.01e7",
                 "--out", str(tmp_path)]) == 0
    assert [{(j.sets["servo.kp"], j.sets["hybrid.c_z"]) for j in jobs} for jobs in seen] == [
        {("20000", "16500000")}, {("100000", "30100000")}]
    md = (tmp_path / "sensitivity.md").read_text()
    assert md.startswith("# footlab reproduce --robot lola --vary servo.kp=20000,100000 --vary-with "
                         "hybrid.c_z=16500000,30100000")
    assert "servo.kp=20000 hybrid.c_z=16500000 (default) |" in md and "servo.kp=100000 hybrid.c_z=30100000 |" in md
    assert "--set servo.kp=100000 --set hybrid.c_z=30100000" in (tmp_path / "servo.kp=100000" / "table.md").read_text()
    data = json.loads((tmp_path / "sensitivity.json").read_text())
    assert data["vary_with"] == {"20000": {"hybrid.c_z": "16500000"}, "100000": {"hybrid.c_z": "30100000"}}
    # kp at its default but paired with another c_z: not the defaults' run
    assert main(["reproduce", "--vary", "servo.kp=2e4,1e5", "--vary-with", "hybrid.c_z=3e7,3.01e7",
                 "--out", str(tmp_path / "b")]) == 0
    assert "(default)" not in (tmp_path / "b" / "sensitivity.md").read_text()
    capsys.readouterr()
    n = len(seen)
    for args, why in ((["--vary", "servo.kp=2e4,1e5", "--vary-with", "hybrid.c_z=1.65e7"], "1 values for"),
                      (["--vary", "servo.kp=2e4,1e5", "--vary-with", "servo.kp=3e4,4e4"], "already varies"),
                      (["--vary", "servo.kp=2e4,1e5", "--vary-with", "hybrid.c_z=1.65e7,9e7"], "out of range"),
                      (["--vary-with", "hybrid.c_z=1.65e7,3e7"], "give --vary too"),
                      (["--robot", "hume", "--vary-with", "hybrid.c_z=1.65e7"], "for LOLA's runs")):
        assert main(["reproduce", *args, "--out", str(tmp_path / "never")]) == 2, args
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and why in err[0], err
    assert len(seen) == n and not (tmp_path / "never").exists()


def test_a_step_down_foot_over_the_boards_side_edge_is_named():
    """step_down rows name a board foot that stood partly off the side of its board (information: the result is
    not changed), and only above 50 ms."""
    runs = paper_like_runs(with_sweep=False)
    runs["step_down_4cm/ref"]["result"].update(board_side_overhang_s=0.911, board_side_overhang_max_m=0.031,
                                                board_side_overhang_edge="inner")
    runs["step_down_4cm/new"]["result"].update(board_side_overhang_s=0.02, board_side_overhang_max_m=0.004,
                                                board_side_overhang_edge="inner")
    rows = {r["id"]: r for r in rp.build_rows(runs)}
    note = rows["step_down_4cm_forward"]["note"]
    assert "ref's board foot stood 0.91 s with a pad centre up to 3.1 cm over the board's inner edge" in note
    assert "new's board foot" not in note and rows["step_down_4cm_forward"]["result"] == "pass"
    assert "over the board" not in rows["step_down_6cm"]["note"]


def test_whatif_probes_every_fallen_single_run_and_the_table_shows_it(monkeypatch):
    """`reproduce --whatif`: the fallen single runs, and only they, are probed at their planned lift-offs in the
    window before the fall (all four components each); the verdict goes into a "what if" column. The probes are
    replaced by a stand-in (pitch rescues) and run in this process."""
    from app import whatif

    seen = []

    def fake_probe(job):
        source, probe = job
        seen.append((source[1], source[2], probe.t, probe.component))
        ok = probe.component == "pitch" and probe.t == 8.2
        return {"t": probe.t, "component": probe.component, "status": "ok" if ok else "fell",
                "fall_time_s": None if ok else 9.9, "steps": 11, "removed_dps": [0.0, 10.0, 0.0], "pivot": "left"}

    monkeypatch.setattr(whatif, "run_probe", fake_probe)
    runs = {k: fake_run(k, fall) for k, fall in (("step_off_1cm/ref", 9.7), ("flat/ref", None),
                                                  ("heel_only/new", 9.8))}
    runs["step_off_1cm/ref"].update(cause_window_s=1.6, liftoffs=[{"t": 7.4}, {"t": 8.2}, {"t": 9.0}, {"t": 9.8}])
    runs["heel_only/new"].update(cause_window_s=1.6, liftoffs=[{"t": 7.0}])  # none in the window
    runs["flat/ref"].update(cause_window_s=1.6, liftoffs=[{"t": 8.2}])
    runs["toe_only/new"] = fake_run("toe_only/new", 9.4)
    runs["toe_only/new"].update(cause_window_s=1.6, liftoffs=[{"t": 8.0}])  # probed, never rescued
    jobs = [rp.Job("step_off_1cm/ref", "step_off", "ref", {"platform.height": 0.01}), rp.Job("flat/ref", "flat", "ref"),
            rp.Job("heel_only/new", "heel_only", "new"), rp.Job("toe_only/new", "toe_only", "new")]
    n = whatif.add_to_runs(runs, jobs, workers=1, progress=False)
    assert n == 12 and "whatif" not in runs["flat/ref"]
    assert runs["toe_only/new"]["whatif"]["cell"] == "not rescued (4 probes)"
    assert seen[0] == ("step_off", "ref", 8.2, "roll") and {(t, c) for sc, _, t, c in seen if sc == "step_off"} == {
        (t, c) for t in (8.2, 9.0) for c in ("roll", "pitch", "yaw", "rotation")}
    assert runs["step_off_1cm/ref"]["whatif"]["verdict"] == "rescued by: pitch at 8.200 s"
    assert runs["heel_only/new"]["whatif"]["verdict"] == "no lift-off to probe"
    table = rp.format_table([], runs)
    assert "| run | --set | status | fall t [s] | steps | wall [s] | why | what if |" in table
    line = next(ln for ln in table.splitlines() if ln.startswith("| step_off_1cm/ref |"))
    assert line.endswith("| rescued by pitch at 8.200 s |")
    assert runs["step_off_1cm/ref"]["whatif"]["cell"] == "rescued by pitch at 8.200 s"
    assert runs["heel_only/new"]["whatif"]["cell"] == "no lift-off to probe"
    assert "what if" not in rp.format_table([], {k: v for k, v in runs.items() if k == "flat/ref"})


def test_the_plates_row_counts_the_plates_each_variant_crossed():
    """uneven over plate.seed 0-9: the scenario's own plate (seed 1) is uneven/{v}, the others
    uneven_plate{seed}/{v}; a plate counts as crossed only with plate_crossed and no fall; plates not run are
    left out of the count, and with equal counts there is no direction."""
    runs = {"uneven/ref": fake_run("uneven/ref", fall=6.0, series=False, plate_crossed=False),
            "uneven/new": fake_run("uneven/new", series=False, plate_crossed=True)}
    for seed in (0, 2, 3):
        runs[f"uneven_plate{seed}/ref"] = fake_run(f"uneven_plate{seed}/ref", fall=5.5, series=False,
                                                   plate_crossed=False)
        runs[f"uneven_plate{seed}/new"] = fake_run(f"uneven_plate{seed}/new", series=False,
                                                   plate_crossed=seed != 2)
    runs["uneven_plate3/new"]["result"].update(status="fell", fall_time_s=11.0)  # crossed, then fell: no
    row = {r["id"]: r for r in rp.build_rows(runs)}["uneven_plates"]
    assert row["ours_ref"] == "0 of 4" and row["ours_new"] == "2 of 4 (plate.seed 0, 1)"
    assert row["direction_match"] is True and row["result"] == "n/a"
    assert row["values"] == {"ref_crossed": [], "new_crossed": [0, 1], "ref_of": 4, "new_of": 4}
    for seed in (0, 2, 3):
        runs[f"uneven_plate{seed}/ref"]["result"].update(status="ok", fall_time_s=None, plate_crossed=True)
    runs["uneven/ref"]["result"].update(status="ok", fall_time_s=None, plate_crossed=True)
    runs["uneven_plate0/ref"]["result"]["plate_crossed"] = False
    runs["uneven_plate2/ref"]["result"]["plate_crossed"] = False
    row = {r["id"]: r for r in rp.build_rows(runs)}["uneven_plates"]
    assert row["ours_ref"] == "2 of 4 (plate.seed 1, 3)" and row["direction_match"] is None
    plt = rp.pyplot()
    fig = rp._fig_uneven_plates(plt, runs)  # one cell per run: 4 plates x 2 variants
    assert fig is not None and len(fig.axes[0].patches) == 8
    assert "crossed by ref 2, new 2 of 10" in fig.axes[0].get_title()
    plt.close(fig)
    assert rp._fig_uneven_plates(plt, {"toe_only/new": runs["uneven/new"]}) is None


def test_the_two_minute_walk_reports_the_height_of_the_combined_scheme():
    """flat_long/new runs first (the longest run) in a full reproduce, not in --quick, and its row reports the
    force control's largest height modification and the CoM height error, saying when the limit was reached."""
    names = {"flat", "flat_long", "early_contact"}
    assert rp.plan_jobs(False, dict.fromkeys(names))[0].key == "flat_long/new"
    assert "flat_long/new" not in [j.key for j in rp.plan_jobs(True, dict.fromkeys(names))]
    ok = {"status": "ok", "steps": 148, "max_abs_dz_m": 0.0041, "com_height_error_m": 0.0012}
    row = rp._height_row(ok)
    assert row["result"] == "n/a" and "walks on (148 steps)" in row["ours_new"]
    assert "0.41 cm" in row["ours_new"] and "+0.1 cm" in row["ours_new"] and "at its limit" not in row["ours_new"]
    railed = {**ok, "max_abs_dz_m": 0.1, "com_height_error_m": 0.099, "warnings": ["..."]}
    assert "10.00 cm" in rp._height_row(railed)["ours_new"] and "at its limit" in rp._height_row(railed)["ours_new"]
    runs = {"flat_long/new": {"result": ok, "error": None, "early": [{"foot": "right", "t": 1.59}] * 3}}
    (row,) = [r for r in rp.build_rows(runs) if r["id"] == "flat_long_height"]
    assert "early contacts detected on this flat ground at 3 of 148 touchdowns" in row["ours_new"]
    assert row["values"]["flat_early_contacts"] == 3


def test_the_toe_only_note_says_which_phase_its_maxima_came_from():
    runs = paper_like_runs()
    runs["toe_only/ref"]["result"].update(board_liftoff_planned_s=9.0, max_abs_sagittal_t_s=9.19,
                                          max_abs_sagittal_on_board_deg=1.2, max_abs_sagittal_after_board_deg=5.0)
    runs["toe_only/new"]["result"].update(board_liftoff_planned_s=9.0, max_abs_sagittal_t_s=8.5,
                                          max_abs_sagittal_on_board_deg=3.6, max_abs_sagittal_after_board_deg=2.0)
    note = {r["id"]: r for r in rp.build_rows(runs)}["toe_only_sagittal"]["note"]
    assert "ref at 9.19 s (after), new at 8.50 s (before) the board foot's planned lift-off at 9.00 s" in note
    assert "up to that lift-off: ref 1.20°, new 3.60° (+200 %)" in note
    runs["toe_only/new"]["result"].update(max_abs_sagittal_t_s=8.7)
    runs["toe_only/ref"]["result"].update(max_abs_sagittal_t_s=8.6)  # both on the board: no second comparison
    note = {r["id"]: r for r in rp.build_rows(runs)}["toe_only_sagittal"]["note"]
    assert "(before)" in note and "up to that lift-off" not in note


def test_fig12_s_tilt_switch_run_is_planned_and_its_toe_closures_read():
    keys = [j.key for j in rp.plan_jobs()]
    assert "heel_only/new_tilt_switches" in keys
    job = next(j for j in rp.plan_jobs() if j.key == "heel_only/new_tilt_switches")
    assert job.variant == "new" and job.sets["contact.switch_max_tilt_deg"] == f"{rp.TILT_SWITCH_DEG:g}"
    assert "heel_only/new_tilt_switches" not in [j.key for j in rp.plan_jobs(sets={"contact.switch_max_tilt_deg": "5"})]
    t = np.arange(0.0, 3.0, DT)
    code = np.zeros((len(t), 2, 2), dtype=np.int8)
    code[t >= 0.5, 1, 0] = 12  # the heel pads (bits 2, 3) from 0.5 s
    code[t >= 0.5, 1, 1] = 12
    code[t >= 1.2, 1, 1] = 15  # the toe pads closed by the estimator at 1.2 s, never by the switches on the board
    code[t >= 2.5, 1, 0] = 15  # the next flat landing, after the planned lift-off at 2.0 s
    series = {"t": t, "code": code, "foot": 1}
    raw, enh = rp.toe_pad_closures(series, 0.5, 2.0)
    assert raw is None and enh == pytest.approx(1.2)
    assert rp.toe_pad_closures(series, 0.5, None)[0] == pytest.approx(2.5)
