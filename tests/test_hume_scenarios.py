"""Hume scenarios through app.sessions.make_session and the CLI: short, seeded runs (a few seconds of sim each).

Checks that every Hume scenario is registered with its variants, that the stepping scenarios take steps without
falling (estimator in the loop and ground truth), that the wedge hold tracks its CoM path and its internal force,
and that feedback beats feed-forward on the 20° wedges. The full-length figures (60 s balance, the platform walk,
the pushes) come from `footlab run` and are reported, not asserted here. Does not test the workbench."""
import json

import pytest

from app import scenarios
from app.sessions import make_session

HUME_KEYS = ("steps", "com_track_err_max_m", "internal_force_err_ratio", "orientation_err_max_rad",
             "planner_eigs_abs", "com_height_m", "step_period_s", "kappa", "t_prime")


def test_hume_scenarios_registered():
    names = {s.name: s for s in scenarios.for_robot("hume")}
    assert {"balance", "platform", "wedges45", "wedges20"} <= set(names)
    for w in ("wedges45", "wedges20"):
        v = names[w].variants
        assert set(v) == {"ref", "new"} and v["ref"] == {"internal.feedback": 0.0} and v["new"] == {"internal.feedback": 1.0}


@pytest.mark.parametrize("truth", [0, 1])
def test_balance_steps_without_falling(truth):
    s = make_session("hume", "balance", None, {"estimator.use_truth": truth}, duration=2.6)
    r = s.run()
    assert r["status"] == "ok", r["fall_reason"]
    assert r["steps"] >= 4
    assert all(k in r for k in HUME_KEYS)
    assert max(r["planner_eigs_abs"]) < 1.0  # the run's planner is stable by (21)-(25)
    assert r["com_track_err_max_m"] < 0.05
    if not truth:
        assert r["estimator_err_max_rad"] < 0.02


def test_platform_starts_walking_towards_the_goal():
    s = make_session("hume", "platform", None, {}, duration=3.0)
    r = s.run()
    assert r["status"] == "ok", r["fall_reason"]
    assert r["distance_m"] > 0.05 and r["steps"] >= 5
    assert [b["name"] for b in r["boards"]] == ["platform"]


def test_wedges45_tracks_the_com_and_the_internal_force():
    s = make_session("hume", "wedges45", "new", {}, duration=3.5)  # metrics from metrics.settle = 2 s
    r = s.run()
    assert r["status"] == "ok", r["fall_reason"]
    assert r["com_track_err_max_m"] < 0.02  # the paper's bound
    assert r["internal_force_err_ratio"] < 0.2
    sig = s.controller.signals
    assert sig["f_int_ref"] == pytest.approx(100.0)


def test_wedges20_feedback_beats_feedforward():
    ratios = {}
    for v in ("ref", "new"):
        s = make_session("hume", "wedges20", v, {"metrics.settle": 1.0}, duration=3.0)
        r = s.run()
        assert r["status"] == "ok", r["fall_reason"]
        ratios[v] = r["internal_force_err_ratio"]
    assert ratios["new"] < 0.2
    assert ratios["ref"] > 1.5 * ratios["new"]


def test_cli_json_has_the_hume_keys(capsys):
    from app.cli import main

    rc = main(["run", "--robot", "hume", "--scenario", "balance", "--duration", "1.0", "--json", "--no-record"])
    assert rc == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["robot"] == "hume" and res["scenario"] == "balance"
    for k in HUME_KEYS + ("rtf", "controller_step_us", "fall_time_s", "max_abs_frontal_incl_deg"):
        assert k in res
