"""The paper's early-contact experiment at short duration: the impact is detected the same way for both
variants, and the method reduces the inclination change (paper Fig. 7: 3.1 -> 1.2 deg sagittal). Ref and new
differ only in the method switch. The full experiments run in `footlab reproduce`."""
import mujoco
import numpy as np
import pytest

from app.runner import LolaSession
from app.scenarios import get


@pytest.fixture(scope="module")
def early_contact_runs():
    out = {}
    for v in ("ref", "new"):
        s = LolaSession("early_contact", v, duration=8.45)
        out[v] = (s, s.run())
    return out


def test_variants_differ_only_in_the_method_switch(early_contact_runs):
    (s_ref, _), (s_new, _) = early_contact_runs["ref"], early_contact_runs["new"]
    diff = {k for k in s_ref.params.values if s_ref.params[k] != s_new.params[k]}
    assert diff == {"early_contact.enabled"}
    assert [b.as_dict() for b in s_ref.terrain.boards] == [b.as_dict() for b in s_new.terrain.boards]
    assert get("early_contact").variants["ref"]["early_contact.enabled"] == 0.0


def test_impact_detected_near_paper_speed(early_contact_runs):
    for v in ("ref", "new"):
        r = early_contact_runs[v][1]
        assert r["impact_time_s"] == pytest.approx(7.9, abs=0.1)
        assert r["impact_velocity_mps"] == pytest.approx(0.6, abs=0.15)


def test_early_contact_method_activates_and_reduces_inclination_change(early_contact_runs):
    s_new, r_new = early_contact_runs["new"]
    _, r_ref = early_contact_runs["ref"]
    tr = s_new.tracker.series()
    assert tr["a_ec"][:, 1].max() == 1.0  # detected on the right (board) foot
    assert r_new["ec_delta_sagittal_deg"] < 0.6 * r_ref["ec_delta_sagittal_deg"]  # >= 40 % reduction
    assert r_new["ec_delta_frontal_deg"] < r_ref["ec_delta_frontal_deg"]


def test_the_early_contact_load_survives_the_planned_touchdown():
    """Section "Early contacts": the early-contact foot's desired load is modified to F_z,ec = 30 N, not 0, until
    the plan catches up. The distribution's double-support shift recomputes the loads from the desired CoP, and
    used to erase that modification the tick the planned double support began (F_z,d 29 N -> 0 in one tick at
    8.040 s, found in review). Now: from t_ec + Δt_b until the module hands back, the right foot's F_z,d stays
    near F_z,ec, and it takes no step down at the planned touchdown."""
    s = LolaSession("early_contact", "new", duration=8.2)
    rows = []
    s.observers.append(lambda se: rows.append((se.controller.signals["t"], float(se.controller.signals["lambda_d"][1][2]),
                                               se.controller.early[1].rho_floor, bool(se.controller.signals["ds"]))))
    s.run()
    ec = s.controller.early[1]
    assert ec.detected and 7.8 < ec.t_ec < 8.04
    held = [(t, fz) for t, fz, floor, _ in rows if t >= ec.t_ec + 0.05 + 1e-9 and floor > 0.0]
    t_ds = min(t for t, _, _, ds in rows if ds and t > ec.t_ec)
    assert held and held[-1][0] > t_ds + 0.01  # the modification is still in force after the planned touchdown
    assert min(fz for _, fz in held) > 0.9 * s.params["early_contact.F_z_ec"]
    # where the modification binds (the plan's load below it), F_z,d is F_z,ec itself, also with the height law's
    # force in the total (com_accel off here): 30 N, not 30 N x (total distributed / total planned)
    binding = [fz for t, fz, floor, ds in rows if t >= ec.t_ec + 0.05 + 1e-9 and floor > 0.0 and not ds]
    assert binding and max(abs(fz - s.params["early_contact.F_z_ec"]) for fz in binding) < 1e-6
    around = [fz for t, fz, _, _ in rows if t_ds - 0.02 <= t <= t_ds + 0.02]
    assert min(np.diff(around)) > -5.0  # no step down across the planned touchdown
    # nor when the floor is handed back in the double support: it was handed back with ρ_f, by the plan's ρ,
    # while the shifted load lay below the floor (30 N -> 0 in one tick at 8.071 s, found in review)
    after = [fz for t, fz, _, _ in rows if t >= ec.t_ec + 0.05 + 1e-9]
    assert ec.rho_floor == 0.0 and min(np.diff(after)) > -5.0


def test_an_early_contact_is_forgotten_at_the_foot_s_next_lift_off():
    """One early contact per swing: the flag is cleared on the foot's planned lift-off tick, so the partial-
    foothold latch resets there as for any foot (it stayed set 65 ms into the next swing, until the early-contact
    window opened)."""
    s = LolaSession("early_contact", "new", duration=9.1)
    rows = []
    s.observers.append(lambda se: rows.append((se.controller.signals["t"], se.controller.early[1].detected,
                                               bool(se.pattern.contact[int(se.controller.signals["k"]), 1]))))
    s.run()
    t_lo = min(t for t, _, c in rows if t > 8.5 and not c)  # the right foot's planned lift-off after the board
    before = [d for t, d, _ in rows if 8.2 < t < t_lo]
    after = [d for t, d, _ in rows if t >= t_lo]
    assert all(before) and not any(after)


def test_impact_metrics_start_at_the_first_touch_of_the_board(early_contact_runs):
    """The foot touches its board ~5 ms before a pad switch closes (a switch needs ~30 N). The impact speed is the
    foot's downward speed at that touch (world z of its TCP, one tick's difference), and the force-peak window
    opens 5 ms before it, where F_z is still ~0, so the impact peak keeps its full rise (a window opened at the
    switch cut it: new read 2 peaks for its 3 contacts)."""
    from app.scenarios_lola import PEAK_LEAD_S

    for v in ("ref", "new"):
        s, r = early_contact_runs[v]
        tr = s.tracker
        t_touch = r["board_touch_s"]
        assert t_touch is not None and r["impact_time_s"] - 0.02 < t_touch < r["impact_time_s"]
        i = int(np.searchsorted(tr.t[: tr.n], t_touch))
        assert tr.t[i] == pytest.approx(t_touch)
        z = tr.foot_z[: tr.n, tr.foot]
        assert r["impact_velocity_mps"] == pytest.approx(-(z[i] - z[i - 1]) / s.sim.dt)
        assert r["impact_velocity_mps"] > 0.3
        w = tr.window(t_touch - PEAK_LEAD_S, 0.3 + PEAK_LEAD_S)
        assert abs(tr.fz[w.start, tr.foot]) < 20.0  # the window opens before the load rises


def test_partial_foothold_estimator_sees_heel_only_contact():
    s = LolaSession("heel_only", "new", duration=8.3)
    r = s.run()
    tr = s.tracker.series()
    after = tr["t"] > 7.9
    codes_enh = tr["code"][after, 1, 1]
    assert (codes_enh == 12).any() or (codes_enh & 12 == 12).any()  # rear pads (heel) in the enhanced state
    assert not np.all(codes_enh == 15)
    # the toes reach the floor only after the heel met the board (Fig. 12: 0.56 s later in the paper); ground
    # truth: a pad of the board foot in contact with the floor plane
    assert r["board_touch_s"] is not None and 0.05 < r["floor_after_board_s"] < 0.35
    s = LolaSession("step_down", "new", {"board.height": 0.04}, duration=8.3)
    assert s.run()["floor_after_board_s"] is None  # the board is under the whole foot


def test_step_off_starts_settled_on_the_platform():
    """step_off (diagnostic): the robot starts standing on the undetected platform, all pads closed, and the
    platform ends `platform.gap` behind the planned touchdown of `platform.step` (that foot lands on the floor)."""
    s = LolaSession("step_off", "new", {"platform.height": 0.03}, duration=0.6)
    r = s.run()
    assert r["status"] == "ok"
    assert s.sensors.pads.all()
    m, d = s.sim.model, s.sim.data
    for site in ("l_tcp", "r_tcp"):
        assert d.site_xpos[m.site(site).id][2] == pytest.approx(0.03, abs=0.004)
    (b,) = s.terrain.boards
    step_x = float(s.pattern.footsteps[int(s.params["platform.step"]), 0])
    assert b.x + b.length / 2 == pytest.approx(step_x - s.params["platform.gap"])
    assert s.terrain.start_height == 0.03


@pytest.mark.parametrize("after", [0.0, 1.0])
def test_planned_blend_ramps(after):
    """b_f of (5): 0 -> 1 over t_blend after the planned touchdown; 1 -> 0 over t_blend before the planned
    lift-off (default) or after it (hybrid.blend_out_after_liftoff)."""
    s = LolaSession("flat", "ref", {"hybrid.blend_out_after_liftoff": after}, duration=0.01)
    ctl, pat = s.controller, s.pattern
    tb, n_tb = s.params["hybrid.t_blend"], int(round(s.params["hybrid.t_blend"] / pat.dt))
    c = pat.contact[:, 1]  # right foot: swings first
    lo = int(np.flatnonzero(c[:-1] & ~c[1:])[1]) + 1  # first air sample of its second swing
    td = int(np.flatnonzero(~c[:-1] & c[1:])[1]) + 1  # first contact sample of its second touchdown
    b = np.array([ctl.planned_blend(k)[1] for k in range(len(c))])
    assert b[td] == 0.0 and b[td + n_tb // 2] == pytest.approx(0.5, abs=0.03) and b[td + n_tb] == 1.0
    if after:
        assert b[lo - 1] == 1.0 and b[lo] == 1.0
        assert b[lo + n_tb // 2] == pytest.approx(0.5, abs=0.03) and b[lo + n_tb] == 0.0
    else:
        assert b[lo - n_tb - 1] == 1.0 and b[lo - 1] == pytest.approx(pat.dt / tb)
        assert b[lo] == 0.0
    assert np.all((b >= 0.0) & (b <= 1.0))


@pytest.mark.parametrize("name", ["heel_only", "toe_only", "step_down"])
def test_board_lies_in_the_right_foot_lane_only(name):
    """The partial-foothold and step-down boards cover the right sole (with margin for where the feet really
    land: y = -0.09..-0.10 right, +0.077..+0.087 left) and stay clear of the left foot's lane."""
    s = LolaSession(name, duration=0.01)
    (board,) = s.terrain.boards
    half_w = 0.065  # sole half width
    y_lo, y_hi = board.y - board.width / 2, board.y + board.width / 2
    assert y_hi < 0.077 - half_w - 0.015  # >= 1.5 cm clear of the left sole's inner edge
    assert y_lo < -0.10 - half_w - 0.05 and y_hi > -0.09 + half_w + 0.01  # covers the right sole


def test_board_contact_is_reported(early_contact_runs):
    """board_touched_by / board_touch_s come from MuJoCo's contacts (pads against the board geom): the
    impacting foot touches the board within 10 ms of the pad-switch impact; a board moved out of both lanes is
    touched by no foot."""
    r = early_contact_runs["new"][1]
    assert r["board_foot"] == "right" and "right" in r["board_touched_by"]
    assert abs(r["board_touch_s"] - r["impact_time_s"]) <= 0.011
    far = LolaSession("heel_only", "new", {"board.dy": 0.5}, duration=8.3).run()
    assert far["board_touched_by"] == [] and far["board_touch_s"] is None


def test_push_is_an_impulse_of_mass_times_dv_and_nothing_else():
    """The push scenario: a force M dv / duration on the torso for `push.duration` from `push.dt` after the
    planned touchdown of `push.step`. Its impulse is M dv; at its end the CoM moves dv faster than in the same
    run unpushed (within 15 %: the ground pushes back); with dv = 0 the run is the flat walk, bit for bit."""
    from app.scenarios_lola import planned_touchdown_time

    sets = {"push.step": 3, "push.dvx": 0.3, "push.dvy": -0.1, "push.duration": 0.04}
    runs = {}
    for name, s in (("pushed", sets), ("still", {**sets, "push.dvx": 0.0, "push.dvy": 0.0})):
        sess = LolaSession("push", "ref", s, duration=4.3)
        com = {}
        sess.observers.append(lambda se, com=com: com.__setitem__(round(se.t, 3), se.sim.com_world()))
        runs[name] = (sess.run(), com, sess)
    r, com, sess = runs["pushed"]
    t0 = planned_touchdown_time(sess.pattern, 3)
    mass = float(sess.sim.model.body_subtreemass[sess.sim.model.body("torso").id])
    assert r["push_t_s"] == pytest.approx(t0) and r["push_dv_mps"] == [0.3, -0.1]
    assert r["push_impulse_Ns"] == pytest.approx([mass * 0.3, mass * -0.1], rel=1e-9)
    still = runs["still"][1]

    def dv(t):  # CoM velocity, pushed minus unpushed, by a 1 ms difference
        a, b = round(t, 3), round(t + 0.001, 3)
        return ((com[b] - com[a]) - (still[b] - still[a]))[:2] / 0.001

    assert dv(t0 - 0.005) == pytest.approx([0.0, 0.0], abs=1e-9)
    assert dv(t0 + 0.04) == pytest.approx([0.3, -0.1], rel=0.15)
    flat = LolaSession("flat", "ref", {"pattern.n_steps": 12}, duration=4.3)
    flat.run()
    assert np.array_equal(runs["still"][2].sim.data.qpos, flat.sim.data.qpos)


def test_push_step_must_be_planned():
    with pytest.raises(ValueError, match="push.step 25 is not a planned step"):
        LolaSession("push", "ref", {"push.step": 25})


def test_hold_for_contact_stops_the_plan_clock_only_while_the_leading_foot_is_off_the_ground():
    """pattern.hold_for_contact (our choice, not in the paper). Off: the plan sample is round(t / dt) at every
    tick. On: the plan's clock stops in double support only while the leading foot has no pad closed, for at
    most hold_max per double support; after the 1 cm step-off it holds for tens of ms and the foot then
    carries the robot; on flat ground it holds for under 25 ms per step."""
    def ticks(scenario, sets, until):
        s = LolaSession(scenario, "ref", sets)
        out = []

        def obs(se):
            g, pat = se.controller.signals, se.pattern
            c = pat.contact[g["k"]]
            since = pat.since_touchdown[g["k"]]
            lead = 0 if since[0] < since[1] else 1
            out.append((g["t"], g["k"], g["plan_hold"], bool(c[0] and c[1]), lead, any(g["pads_raw"][lead])))
        s.observers.append(obs)
        s.run(until=until)
        return s, out

    _, off = ticks("flat", {}, 3.0)
    assert all(k == round(t / 0.001) and h == 0.0 for t, k, h, *_ in off)
    s, on = ticks("step_off", {"platform.height": 0.01, "pattern.hold_for_contact": 1}, 8.6)
    held = [(t, ds, pads) for (t, k, h, ds, lead, pads), prev in zip(on[1:], on) if h > prev[2]]
    assert held and all(ds and not pads for _, ds, pads in held), "holds only in DS with the leading foot up"
    at_step = [t for t, *_ in held if 8.0 < t < 8.5]
    assert 0.02 < len(at_step) * 0.001 <= s.params["pattern.hold_max"] + 1e-9
    _, flat = ticks("flat", {"pattern.hold_for_contact": 1}, 6.0)
    # on flat ground ~16 ms per step: the pads close a few ms after touchdown, and reopen for a few ms while
    # the light foot rebounds on MuJoCo's mass-scaled contact
    assert 0.0 < flat[-1][2] < 0.025 * 6


def _pad_contacts(session: LolaSession) -> set[str]:
    """Names of the pad geoms in contact (penetrating) in the simulator's current state."""
    m, d = session.sim.model, session.sim.data
    names = set()
    for c in d.contact[: d.ncon]:
        for g in (c.geom1, c.geom2):
            name = m.geom(g).name
            if "_pad" in name and c.dist < 0.0:
                names.add(name)
    return names


def test_the_start_pose_has_every_pad_in_contact_and_is_not_left_to_rounding():
    """The start pose sinks every pad by the static sink; a 1e-10 m change of it stays a 1e-10-sized change.

    With the pads exactly at the surface (as before), each pad's first contact was decided by rounding: a 1e-13 m
    change of the start pose moved the first FT reading by 37 N and the joint targets by 2e-5 rad at once."""
    a, b = LolaSession("flat", "ref", duration=0.06), LolaSession("flat", "ref", duration=0.06)
    assert _pad_contacts(a) == {f"{f}_pad{i}" for f in "lr" for i in range(4)}
    assert a.sim.static_sink() == pytest.approx(60.0 * 9.81 / (2 * 326.9e3), rel=0.05)  # ~0.9 mm
    b.sim.data.qpos[2] += 1e-10
    mujoco.mj_forward(b.sim.model, b.sim.data)
    worst_ft, worst_q = 0.0, 0.0
    for _ in range(60):
        a.tick(), b.tick()
        worst_ft = max(worst_ft, float(np.abs(a.sensors.ft_force_foot - b.sensors.ft_force_foot).max()))
        worst_q = max(worst_q, float(np.abs(a.command.q_des - b.command.q_des).max()))
    assert a.ticks == b.ticks == 60
    assert worst_ft < 1e-3  # N
    assert worst_q < 1e-7  # rad


def test_planned_events_move_to_the_sensor_clock_by_the_plan_hold():
    """With the plan's clock held for 50 ms at t = 0.3 s, a touchdown planned at 0.5 s happens at 0.55 s."""
    from app.scenarios_lola import planned_on_sensor_clock

    dt = 0.001
    t = np.arange(1000) * dt
    k = np.arange(1000)
    k[300:] -= np.minimum(np.arange(700), 50)  # k stays at 300 for 50 ticks
    events = np.array([[0.2, 0], [0.5, 1], [2.0, 0]])
    out = planned_on_sensor_clock(events, t, k, dt)
    np.testing.assert_allclose(out, [[0.2, 0], [0.55, 1], [2.05, 0]], atol=1e-12)  # the last: never reached
    np.testing.assert_allclose(planned_on_sensor_clock(events, t, np.arange(1000), dt), events, atol=1e-12)
    assert events[1, 0] == 0.5  # the input is not modified


def test_tracker_touchdowns_include_the_hold_of_a_held_plan():
    """step_down with pattern.hold_for_contact: the tracker's touchdowns are the plan's, later by the hold."""
    s = LolaSession("step_down", "ref", {"pattern.hold_for_contact": 1.0}, duration=10.0)
    s.run()
    hold = s.controller.plan_hold
    assert hold > 0.02  # the late contact held the clock
    td = s.tracker.series()["touchdowns"]
    plan = s.pattern.touchdowns()
    assert td.shape == plan.shape
    shift = td[:, 0] - plan[:, 0]
    assert shift.min() >= -1e-9 and shift.max() == pytest.approx(hold, abs=1e-9)
    assert np.all(np.diff(shift) >= -1e-9)  # the hold only accumulates


def test_per_model_values_are_rebuilt_for_a_new_model_only():
    """app.sim.PerModel: ids cached per model object; a recompiled model (a dropped board) gets fresh ones."""
    from app.sim import PerModel

    s = LolaSession("flat", "ref", duration=0.01)
    calls = []
    ids = PerModel(lambda m: calls.append(m) or m.body("torso").id)
    first = ids.get(s.sim.model)
    assert ids.get(s.sim.model) == first and len(calls) == 1
    other = s.spec.compile()
    assert ids.get(other) == other.body("torso").id and len(calls) == 2


def _early_contact_landing(sets: dict) -> tuple[list, float]:
    """step_off 1 cm (ref) to 8.9 s: per tick (t, λ_d (2, 3), λ (2, 3), Δw (2, 3)); and the hybrid tilt limit."""
    s = LolaSession("step_off", "ref", {"platform.height": 0.01, **sets})
    rows = []
    s.observers.append(lambda se: rows.append((se.controller.signals["t"], se.controller.signals["lambda_d"],
                                               se.controller.signals["lambda"], se.controller.signals["dw"])))
    s.run(until=8.9)
    return rows, s.params["hybrid.max_tilt"]


def test_an_early_contact_on_one_pad_does_not_wind_the_foot_tilt_up():
    """balance.foot_torques (default: the measured-load torques clipped to the sole times the desired load).
    After the 1 cm step-off the left foot, tilted with the torso, meets the floor early (~8.74 s) on one front
    pad and its desired load drops to F_z,ec = 30 N. Every tick's desired wrench must put its CoP on the sole
    (|T_d| / F_z,d within the pads' box), and the left foot's tilt must stay clear of its limit through that
    landing, with the pad load under 2 x body weight (measured: tilt 0.024, 395 N). With unclipped
    measured-load torques (the first choice) the CoP demand was metres off the sole, the tilt hit 0.25 on both
    axes within 30 ms, the load reached 2.6-2.8 kN and the robot left the ground."""
    rows, max_tilt = _early_contact_landing({})
    half_x, half_y = 0.11, 0.065  # pads' box: x ±(0.085 + 0.025), y ±(0.045 + 0.02)
    for t, lam_d, _, _ in rows:
        for f in range(2):
            tx, ty, fz = (float(v) for v in lam_d[f])
            if fz > 1.0:
                assert abs(ty) / fz <= half_x + 1e-9 and abs(tx) / fz <= half_y + 1e-9, (t, f, lam_d[f])
    landing = [(lam, dw) for t, _, lam, dw in rows if 8.7 <= t <= 8.9]
    assert max(abs(float(dw[0][i])) for _, dw in landing for i in (0, 1)) < 0.6 * max_tilt
    assert max(float(lam[0][2]) for lam, _ in landing) < 2 * 62 * 9.81


def test_force_peaks_count_a_bounce_whatever_else_the_window_holds():
    """count_force_peaks (Fig. 8's bouncing): an absolute prominence of 10 % of body weight. Synthetic 1 kHz
    series over 0.3 s: a lone impact spike followed by the planned load build-up is 1 peak; a 960 N spike with a
    300 N re-contact on its tail is 2 (the old 25 %-of-maximum rule called it 1); ±20 N chatter is no peak."""
    from app.scenarios_lola import count_force_peaks

    t = np.arange(0.0, 0.3, 0.001)
    w = 60.0 * 9.81

    def bump(t0, width, height):
        return height * np.exp(-0.5 * ((t - t0) / width) ** 2)

    ramp = np.clip((t - 0.2) / 0.1, 0.0, 1.0) * 550.0  # planned load build-up, rising to the window end
    assert count_force_peaks(bump(0.04, 0.012, 960.0) + ramp, w) == 1
    bounce = bump(0.04, 0.03, 960.0) + bump(0.12, 0.01, 300.0)  # the re-contact on the spike's tail
    assert count_force_peaks(bounce, w) == 2
    from scipy.signal import find_peaks
    assert len(find_peaks(bounce, prominence=0.25 * bounce.max())[0]) == 1  # the old rule
    chatter = 300.0 + 20.0 * np.sin(2 * np.pi * 40.0 * t)  # 40 N peak to trough
    assert count_force_peaks(chatter, w) == 0


def test_an_impact_sweep_point_is_rerun_exactly_by_trace_with_its_sets(capsys):
    """Every sweep point carries its --set values and, if it fell, the short diagnosis; `footlab trace --scenario
    impact_sweep --set ...` with those values is the same run (same fall time), so a fallen point can be opened."""
    import json

    from app.cli import main
    from app.scenarios_lola import SWEEP_KEYS, contiguous_survival, run_impact_sweep, sweep_point

    res = run_impact_sweep("new", {}, speeds=(0.4,), beyond=())
    (pt,) = res["points"]
    assert pt["sets"] == sweep_point(0.4, 0.8 * (1 - 0.2)) and set(pt["sets"]) == set(SWEEP_KEYS)
    assert res["max_contiguous_compensated_impact_velocity_mps"] == contiguous_survival(res["points"])
    assert bool(pt["why"]) == (pt["status"] == "fell")
    args = ["trace", "--scenario", "impact_sweep", "--variant", "new", "--json"]
    for k, v in pt["sets"].items():
        args += ["--set", f"{k}={v!r}"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["result"]
    assert out["status"] == pt["status"] and out["fall_time_s"] == pt["fall_time_s"]
    assert out["impact_velocity_mps"] == pytest.approx(pt["impact_velocity_mps"])
    assert main(["trace", "--scenario", "impact_sweep"]) == 2  # without --set: which of its runs?
    assert "trace one of them with its --set values" in capsys.readouterr().err


def test_the_impact_sweep_goes_on_above_its_grid_until_the_first_fall(monkeypatch):
    """Above the grid a point is run only while the last one walked: the sweep stops at the first fall, which
    bounds the result (`limit_found`); a variant that walks every point reports a lower bound. The sessions are
    stand-ins whose outcome depends on the point's descent (fall_frac), so only the stopping rule is tested here
    (the real runs are `test_an_impact_sweep_point_is_rerun_exactly_by_trace_with_its_sets` and reproduce)."""
    import app.runner
    import app.trace
    from app import scenarios_lola as sl

    ran = []

    class FakeSession:
        def __init__(self, sc, variant, sets, seed=0, duration=None):
            self.sets, self.observers = sets, []

        def run(self):
            v = 1.875 * self.sets["pattern.h_step"] / (self.sets["pattern.fall_frac"] * 0.64)  # its impact speed
            ran.append(round(v, 2))
            fell = v > limit
            return {"impact_velocity_mps": v, "status": "fell" if fell else "ok",
                    "fall_time_s": 9.0 if fell else None, "ec_delta_sagittal_deg": 1.0}

    class FakeDiagnosis:
        def __init__(self, s):
            pass

    monkeypatch.setattr(app.runner, "LolaSession", FakeSession)
    monkeypatch.setattr(app.trace, "FallDiagnosis", FakeDiagnosis)
    monkeypatch.setattr("app.reproduce.why_lines", lambda diag, r: ["fell"] if r["status"] == "fell" else [])
    limit = 2.1
    res = sl.run_impact_sweep("new", {}, speeds=(0.6, 1.4), beyond=(1.6, 2.0, 2.4, 2.8))
    assert ran == [0.6, 1.4, 1.6, 2.0, 2.4]  # 2.8 not run: 2.4 fell
    assert [p["beyond_grid"] for p in res["points"]] == [False, False, True, True, True]
    assert res["limit_found"] and res["max_compensated_impact_velocity_mps"] == pytest.approx(2.0)
    assert res["max_contiguous_compensated_impact_velocity_mps"] == pytest.approx(2.0)
    ran.clear()
    limit = 0.5  # the grid's slowest point falls: every grid point is still run, none above it
    res = sl.run_impact_sweep("ref", {}, speeds=(0.6, 1.4), beyond=(1.6, 2.0))
    assert ran == [0.6, 1.4] and res["limit_found"] and res["max_compensated_impact_velocity_mps"] is None
    ran.clear()
    limit = 9.0  # walks everywhere: the figure is a lower bound
    res = sl.run_impact_sweep("new", {}, speeds=(0.6,), beyond=(1.6, 2.0))
    assert ran == [0.6, 1.6, 2.0] and not res["limit_found"] and "a lower bound" in res["summary"]
    # the fastest descent the registry allows reaches the grid's top point
    assert sl.sweep_point(max(sl.SWEEP_BEYOND), 0.64)["pattern.fall_frac"] >= 0.1


def test_the_plate_counts_as_crossed_only_when_the_feet_stood_on_it():
    """uneven: a foot standing loaded within the plate's x extent must stand within its y extent too; a robot
    that walks beside the plate has not crossed it, whatever its x. Here the real walk onto the plate (first
    plate step at ~4.2 s) loads both feet on it; the same walk judged against a plate moved 1 m to the left has
    every one of those ticks beside it."""
    from app.scenarios_lola import PlateTracker

    s = LolaSession("uneven", "new", duration=6.3)
    tr = s.tracker
    assert isinstance(tr, PlateTracker)
    shifted = PlateTracker(s)
    shifted._y = (tr._y[0] + 1.0, tr._y[1] + 1.0)
    s.observers.append(shifted.update)
    s.run()
    assert min(tr.on_plate) > 0 and tr.off_plate == 0
    assert shifted.on_plate == [0, 0] and shifted.off_plate == sum(tr.on_plate)
    assert s.tracker.result()["plate_crossed"] is False  # not past the plate's end at 6.3 s


def test_a_foot_blends_out_of_force_control_only_once_unloaded():
    """hybrid.release_load (controllers/lola.py, LolaController._gate_release): in its blend-out phase (the last
    t_blend of planned contact, then the swing before the early-contact window) a foot carrying more than the
    threshold keeps b_f = 1; from its last loaded tick b_f ramps out over t_blend; an unloaded foot gets the
    planned b_f; 0 switches the gate off."""
    s = LolaSession("flat", "ref", {}, duration=0.01)
    ctl, pat, p = s.controller, s.pattern, s.params.values
    tb, dt = p["hybrid.t_blend"], pat.dt
    c = pat.contact[:, 1]
    lo = int(np.flatnonzero(c[:-1] & ~c[1:])[1]) + 1  # the right foot's second lift-off (first air sample)

    def run(loads: dict[int, float], release: float) -> dict[int, float]:
        ctl._loaded_at = [None, None]
        out = {}
        for k in range(lo - 2 * int(tb / dt), lo + 100):
            b = ctl.planned_blend(k)
            rows = [(0.0, 0.0, 600.0), (0.0, 0.0, loads.get(k, 0.0))]
            ctl._gate_release({**p, "hybrid.release_load": release}, pat.to_liftoff[k].tolist(), k * dt, b,
                              int(pat.swing[k]), bool(pat.swing_s[k] > 0.1), rows)
            out[k] = float(b[1])
        return out

    planned = {k: float(ctl.planned_blend(k)[1]) for k in range(lo - 80, lo + 100)}
    loaded = {k: 400.0 for k in range(lo - 80, lo + 20)}  # still carrying 400 N 20 ms after the lift-off
    b = run(loaded, 100.0)
    assert all(b[k] == 1.0 for k in range(lo - 30, lo + 20))  # held: planned falls from 1 to 0 over these
    assert planned[lo - 10] < 0.3 and planned[lo + 10] == 0.0
    last = lo + 19
    assert b[last + int(tb / dt / 2)] == pytest.approx(0.5, abs=0.03)  # then out over t_blend
    assert b[last + int(tb / dt) + 1] == 0.0 and b[lo + 99] == 0.0
    free = run({}, 100.0)
    assert all(free[k] == planned[k] for k in range(lo - 80, lo + 100))  # unloaded: the plan's b_f
    off = run(loaded, 0.0)
    assert all(off[k] == planned[k] for k in range(lo - 80, lo + 100))


def test_releasing_the_trailing_foot_by_load_walks_an_unplanned_3_cm_step_down():
    """The reason for hybrid.release_load: stepping off an undetected 3 cm platform (late contact of the leading
    foot), the trailing foot still carries the robot at its planned lift-off. Released by time (0), position
    control (10) extends it by the leading foot's search depth and it pushes the robot over; released by load
    (the default, 100 N), ref walks on."""
    from app.trace import FallDiagnosis

    out = {}
    for release in (100.0, 0.0):
        s = LolaSession("step_off", "ref", {"platform.height": 0.03, "hybrid.release_load": release})
        diag = FallDiagnosis(s, every=1000)
        s.observers.append(diag)
        r = s.run()
        after_board = [lo["push_off_n"] for lo in diag.all_liftoffs() if 8.1 < lo["t"] < 8.3]  # the left foot
        out[release] = (r["status"], max(after_board))
    assert out[100.0][0] == "ok" and out[0.0][0] == "fell", out
    assert out[100.0][1] < 0.5 * out[0.0][1], out


def _step_up_shortfall(x_frac: float) -> tuple[float, bool]:
    """step_down 6 cm/new at 8.5 s: how far the right (board) foot's TCP stands behind its planned footprint [m],
    and whether its heel pads lie on the board."""
    s = LolaSession("step_down", "new", {"board.height": 0.06, "pattern.swing_x_frac": x_frac}, duration=8.5)
    s.run()
    m, d = s.sim.model, s.sim.data
    k = s.controller.plan_index(s.t)
    short = float(s.controller.pattern.foot_pos[k, 1, 0] - d.site_xpos[m.site("r_tcp").id][0])
    board = s.terrain.boards[0]
    heel_x = min(d.geom_xpos[m.geom(f"r_pad{i}").id][0] for i in range(4))
    return short, bool(heel_x > board.x - board.length / 2)


def test_a_foot_stepping_up_early_lands_on_its_planned_footprint():
    """pattern.swing_x_frac: step_down's 6 cm board meets the right swing foot early, in its descent. With the
    horizontal travel complete at 0.8 of single support the foot stands on its footprint (measured 2.0 cm ahead
    of it: the walk runs ~2 cm ahead of the plan by step 8), its heel pads on the 0.3 m board; with the travel
    over all of single support (the plan up to b008e5b; 10 % of it left at 6 cm) it stands 4.7 cm further back
    (2.7 cm short; 8.8 cm short, the heel pads off the board, with the creeping friction of then)."""
    (short_new, heel_on), (short_old, _) = _step_up_shortfall(0.8), _step_up_shortfall(1.0)
    assert abs(short_new) < 0.03 and heel_on, (short_new, heel_on)
    assert 0.03 < short_old - short_new < 0.09, (short_old, short_new)


def test_the_com_height_does_not_drift_on_flat_ground():
    """(25) is the paper's answer to "drifting effects ... when the feet are force-controlled": with z_c the
    measured CoM height over the loaded feet (the default) the combined scheme holds it on flat ground; read as the
    method's own offset (com_accel.own_offset = 1) nothing holds it and it climbs ~2.6 mm/s (module notes of
    controllers/com_acceleration.py), the feet's height modification running towards hybrid.max_dz."""
    def height_error(sets: dict) -> tuple[float, float]:
        s = LolaSession("flat", "new", sets, duration=12.0)
        errs, dz = [], 0.0
        while s.tick():
            sig = s.controller.signals
            dz = max(dz, abs(sig["dw"][0][2]), abs(sig["dw"][1][2]))
            if s.t > 8.0:
                errs.append(sig["com_height"] - sig["com_height_ref"])
        assert s.status != "fell"
        return float(np.max(np.abs(errs))), dz

    err, dz = height_error({})
    assert err < 0.006 and dz < 0.01
    err_own, dz_own = height_error({"com_accel.own_offset": 1})
    assert err_own > 0.015 and dz_own > 0.02


def test_a_run_whose_height_control_railed_says_so():
    """A run can walk on with a foot's height modification clamped at hybrid.max_dz (the drift above, on the
    own-offset reading); result() reports the largest modification and warns then, and not otherwise."""
    s = LolaSession("flat", "new", {}, duration=0.2)
    s.run()
    r = s.result()
    assert 0.0 <= r["max_abs_dz_m"] < 0.01 and abs(r["com_height_error_m"]) < 0.01 and "warnings" not in r
    s.controller.max_abs_dz = float(s.params["hybrid.max_dz"])
    (w,) = s.result()["warnings"]
    assert "hybrid.max_dz" in w


def test_the_sagittal_maximum_is_split_at_the_board_foot_s_planned_lift_off():
    """ImpactTracker._board_phase_maxima: the board touch comes early (in the planned swing), the split is the
    first planned lift-off after the planned stance that follows; a maximum after it is the step off."""
    from types import SimpleNamespace

    from app.scenarios_lola import ImpactTracker

    dt = 0.001
    t = np.arange(0.0, 3.0, dt)
    k = np.arange(len(t))
    swing = np.full(len(t), -1)
    swing[(t >= 0.5) & (t < 1.0)] = 1  # right foot swings, meets the board at 0.9 s (early), stands 1.0-2.0 s
    swing[(t >= 2.0) & (t < 2.5)] = 1  # and lifts off the board at 2.0 s
    incl = np.zeros((len(t), 2))
    incl[1500, 1] = 1.0   # t = 1.5 s, on the board
    incl[2300, 1] = -2.0  # t = 2.3 s, after the lift-off (backward counts: absolute)
    tr = object.__new__(ImpactTracker)
    tr.n, tr.foot, tr.t, tr.k = len(t), 1, t, k
    tr.s = SimpleNamespace(pattern=SimpleNamespace(swing=swing))
    tr.board_touch = {1: 0.9}
    out = tr._board_phase_maxima(incl)
    assert out["board_liftoff_planned_s"] == pytest.approx(2.0)
    assert out["max_abs_sagittal_t_s"] == pytest.approx(2.3)
    assert out["max_abs_sagittal_on_board_deg"] == 1.0 and out["max_abs_sagittal_after_board_deg"] == 2.0
    tr.board_touch = {}  # the foot never met its board: no split
    out = tr._board_phase_maxima(incl)
    assert out["board_liftoff_planned_s"] is None and out["max_abs_sagittal_on_board_deg"] is None
    assert out["max_abs_sagittal_t_s"] == pytest.approx(2.3)


def test_tilt_sensitive_switches_miss_the_toe_and_the_cop_rule_closes_it():
    """contact.switch_max_tilt_deg (models/contact.py): a pad switch closes only for a pad meeting the ground within
    that angle. heel_only/new at 8.3 s: the right foot stands ~13° toe-down (heel on the board's edge, toe on the
    floor). The model's switches (0: any contact) report the toe pad; with 10° none of that foot's switches is
    closed although the toe pad carries its load, and the estimator's CoP rule (iii) has closed the toe pads: the
    paper's Fig. 12 ("the switches ... are unable to detect this contact because of the high inclination of the
    foot. The enhanced state, however, reflects this state change")."""
    out = {}
    for a in (0.0, 10.0):
        s = LolaSession("heel_only", "new", {"contact.switch_max_tilt_deg": a}, duration=8.3)
        s.run()
        out[a] = (s.sim.pad_forces()[1], s.sensors.pads[1].copy(), int(s.controller.signals["code_enh"][1]),
                  s.sim.pads_flat(10.0)[1])
    touch, sw, enh, flat = out[0.0]
    assert touch[0] > 30.0 and sw[0] and enh & 1  # the toe pad touches and its switch says so
    assert not flat.any()  # every loaded pad of the foot meets its ground (floor, board top) tilted over 10°
    touch, sw, enh, _ = out[10.0]
    assert touch[0] > 30.0 and not sw.any()  # loaded, but no switch closed
    assert enh == 15  # closed by the CoP rule: the estimator latched the heel pads and the CoP put the toes down
