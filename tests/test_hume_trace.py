"""`footlab trace --robot hume` (app/trace_hume.py): Hume's tick table and why lines."""
import json

import pytest

from app import cli
from app.sessions import make_session
from app.trace import format_table
from app.trace_hume import COLUMNS, MIN_EPISODE_S, _Episodes, trace_hume


def test_episodes_open_close_and_drop_the_short_ones():
    eps = _Episodes("x")
    dt = 0.005
    for k, on in enumerate([1, 1, 1, 1, 1, 0, 1, 0, 1, 1, 1, 1, 1, 1]):  # 25 ms, 5 ms, then 30 ms still open
        eps.update("j", bool(on), k * dt, dt, float(k))
    got = [(e.t_start, round(e.duration_s, 6), e.peak) for e in eps.all()]
    assert got == [(0.0, 0.025, 4.0), (0.04, 0.03, 13.0)]  # the 5 ms episode at 0.03 s is below MIN_EPISODE_S
    assert MIN_EPISODE_S == pytest.approx(0.02)


def test_a_torque_starved_hume_falls_and_the_trace_names_the_saturated_motor():
    """With the motors limited to 40 N m (default 150) Hume falls in its first step; the why line names the knee
    motor at its limit from the lift-off on, and the table covers the second before the fall."""
    s = make_session("hume", "balance", None, {"sea.torque_limit": 40.0}, duration=3.0)
    tr = trace_hume(s, every_ms=20.0)
    assert tr.result["status"] == "fell"
    assert tr.why[0].startswith("motor torque at its limit: r_knee from t=0.8")
    assert "at 40 N m = sea.torque_limit x sea.efficiency" in tr.why[0]
    assert tr.why[-1].startswith("in the last 1.0 s: estimator orientation error up to ")
    t_fall = tr.result["fall_time_s"]
    assert tr.rows and all(len(r) == len(COLUMNS) for r in tr.rows)
    assert t_fall - 1.0 - 1e-9 <= tr.rows[0][0] and tr.rows[-1][0] <= t_fall + 1e-9
    assert max(r[7] for r in tr.rows) == pytest.approx(100.0)  # sat [%]
    assert len(format_table(tr.rows, COLUMNS).splitlines()) == len(tr.rows) + 1
    # the same findings on the run's time line (recordings: events/<kind>), each the tick it is known
    ev = [(t, k, text) for t, k, text in s.events if k in ("at_limit", "foot_slip", "why")]
    why = [(t, text) for t, k, text in ev if k == "why"]
    assert [text for _, text in why] == tr.why and all(t == pytest.approx(t_fall) for t, _ in why)
    assert not [k for _, k, _ in ev if k == "at_limit"]  # the knee's episode is still open at the fall: not closed


def test_a_walking_hume_has_no_episode_lines(capsys):
    rc = cli.main(["trace", "--robot", "hume", "--duration", "2.5", "--every-ms", "100", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert out["result"]["status"] != "fell"
    assert len(out["why"]) == 1 and out["why"][0].startswith("in the last 1.0 s")
    assert out["columns"] == [c.name for c in COLUMNS]


def test_trace_refuses_a_scenario_of_the_other_robot(capsys):
    assert cli.main(["trace", "--robot", "hume", "--scenario", "step_down"]) == 2
    assert "scenario step_down is for robot lola, not hume" in capsys.readouterr().err


def test_the_slip_speed_is_the_foot_spheres_lowest_point_not_its_centre():
    """A rigid motion of the whole robot (joints still) moves each foot's lowest point at v + ω × (p_low − p_base);
    the observer's speed must match that independent computation, which for a pure pitch rate about the base differs
    from the sphere centre's speed by ω r."""
    import mujoco
    import numpy as np

    from app.trace_hume import HumeTraceObserver
    from controllers.hume import FOOT_RADIUS

    s = make_session("hume", "balance", None, {}, duration=0.01)
    obs = HumeTraceObserver(s)
    m, d = s.sim.model, s.sim.data
    d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]  # upright: the free joint's angular velocity is then in world axes too
    d.qvel[:] = 0.0
    d.qvel[0], d.qvel[1], d.qvel[4] = 0.3, -0.1, 2.0  # vx, vy [m/s], pitch rate [rad/s]
    mujoco.mj_forward(m, d)
    w, v, p_base = d.qvel[3:6].copy(), d.qvel[:3].copy(), d.qpos[:3].copy()
    low = d.site_xpos[s.sim.foot_sites] - [0.0, 0.0, FOOT_RADIUS]
    want = [np.hypot(*(v + np.cross(w, p - p_base))[:2]) for p in low]
    assert obs._contact_point_speeds(s.sim) == pytest.approx(want, rel=1e-9)
    v_low = v + np.cross(w, low[0] - p_base)
    v_centre = v + np.cross(w, d.site_xpos[s.sim.foot_sites][0] - p_base)
    assert v_centre[0] - v_low[0] == pytest.approx(2.0 * FOOT_RADIUS, rel=1e-9)  # omega_y r: rolling is not slip


def test_footlab_run_gives_hume_falls_their_why_lines(capsys):
    assert cli.main(["run", "--robot", "hume", "--scenario", "balance", "--set", "sea.torque_limit=40", "--duration", "2",
                     "--no-record",
                     "--json"]) == 0
    out = capsys.readouterr().out
    res = json.loads(out.strip().splitlines()[-1])
    assert res["status"] == "fell" and res["why"][0].startswith("motor torque at its limit: r_knee")
    assert f"why: {res['why'][0]}" in out


def test_a_closed_saturation_episode_is_an_event_the_tick_it_ends():
    """At 50 N m Hume survives its first steps with its knees saturating for a while: each episode goes on the time
    line once it has closed (kind at_limit), stamped at or after its own end, and no why lines without a fall."""
    from app.trace_hume import HumeTraceObserver

    s = make_session("hume", "balance", None, {"sea.torque_limit": 50.0}, duration=1.6)
    obs = HumeTraceObserver(s, every=None)
    s.observers.append(obs)
    assert s.run()["status"] != "fell"
    ev = [(t, text) for t, k, text in s.events if k == "at_limit"]
    assert ev and len(ev) == len(obs.saturated.done)
    for (t, text), e in zip(ev, obs.saturated.done):
        assert text.startswith(f"motor torque at its limit: {e.who} from t={e.t_start:.3f} s")
        assert t >= e.t_start + e.duration_s - 1e-6
    assert not [k for _, k, _ in s.events if k == "why"]
