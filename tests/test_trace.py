"""app/trace.py (`footlab trace`): the table samples the controller's own signals, the window defaults to the
second before the fall, and the diagnosis finds a late contact. Checked against the session's signals and the
plan directly; does not judge the controller."""
import csv

import numpy as np
import pytest

from app import trace
from app.cli import main
from app.runner import LolaSession
from app.trace import FallDiagnosis

# The soft contact of the model up to f5e8807 (models/lola.xml), with the plain cart-table plan of the walking
# pattern (pattern.multibody_iters = 0), the contact-only c_z (4.1e7) and the time-only blend-out of b_f
# (hybrid.release_load = 0) of up to 5a959bf and the swing foot's horizontal travel over all of single support
# (pattern.swing_x_frac = 1, up to b008e5b), without MuJoCo's noslip solver (contact.noslip_iterations = 0, up to
# b008e5b), on which the episodes below were found and measured. These tests
# check the diagnosis against such an episode, not the contact, the plan or the force control; the model's own
# contact (d = 0.1) walks some of them (step_off 1 cm) or does not produce them (the bounce, the false CoP
# closure), and the later choices change the rest.
SOFT = {"contact.solimp_d": 0.9, "pattern.multibody_iters": 0, "hybrid.c_z": 4.1e7, "hybrid.release_load": 0.0,
        "pattern.swing_x_frac": 1.0, "contact.noslip_iterations": 0}


def test_rows_are_the_controllers_signals():
    s = LolaSession("flat", "new", {}, duration=1.0)
    seen = {}
    s.observers.append(lambda sess: seen.__setitem__(round(sess.controller.signals["t"], 6),
                                                     (np.array(sess.controller.signals["lambda"]),
                                                      sess.controller.com_accel.integral)))
    tr = trace.trace(s, every_ms=50.0)
    names = [c.name for c in trace.COLUMNS]
    assert tr.result["status"] == "ok" and tr.window == pytest.approx((0.0, 1.0), abs=1e-3)
    assert len(tr.rows) == 20
    for row in tr.rows:
        lam, integral = seen[round(row[0], 6)]
        assert row[names.index("FzL")] == lam[0, 2] and row[names.index("TyR")] == lam[1, 1]
        assert row[names.index("vca")] == integral
        assert abs(row[names.index("Lpit")]) < 6.0  # N m s, ground truth: finite and walking-sized on flat ground
        assert all(-3.0 < row[names.index(c)] < 1.0 for c in ("gapL", "gapR"))  # mm: standing in the first second
        for c in ("tiltL", "tiltR"):  # deg, pitch/roll: flat on the floor
            pitch, roll = (float(x) for x in row[names.index(c)].split("/"))
            assert abs(pitch) < 0.5 and abs(roll) < 0.5, row[names.index(c)]
    assert not tr.late_contacts and not tr.early_contacts and tr.saturation == {}


def test_step_off_diagnosis_names_the_late_contact(tmp_path):
    s = LolaSession("step_off", "ref", {"platform.height": 0.04})
    tr = trace.trace(s)
    assert tr.result["status"] == "fell"
    t_fall = tr.result["fall_time_s"]
    assert tr.window == pytest.approx((t_fall - 1.0, t_fall))
    assert all(t_fall - 1.0 - 1e-9 <= r[0] <= t_fall + 1e-9 for r in tr.rows)
    # the first planned touchdown on the floor (platform.step) is late, by more than 30 ms
    k = int(s.params["platform.step"])
    foot = "left" if int(s.pattern.footstep_foot[k]) == 0 else "right"
    first = tr.late_contacts[0]
    assert first["foot"] == foot and first["delay_s"] > trace.LATE_CONTACT_MIN_S
    text = "\n".join(tr.diagnosis())
    assert "late contact" in text and "fell" in text and "sole limit" in text
    out = tmp_path / "t.csv"
    trace.write_csv(str(out), tr.rows)
    with open(out) as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == [c.name for c in trace.COLUMNS] and len(rows) == len(tr.rows) + 1


def test_cli_errors_are_one_line(capsys):
    assert main(["trace", "--robot", "lola", "--scenario", "balance"]) == 2
    assert "scenario balance is for robot hume, not lola" in capsys.readouterr().err
    assert main(["trace", "--scenario", "flat", "--start", "5", "--end", "1", "--duration", "0.2"]) == 2
    assert "window is empty" in capsys.readouterr().err


def test_workbench_sessions_carry_the_fall_diagnosis():
    """The workbench's session hook attaches a FallDiagnosis to LOLA sessions (read by the status line after a
    fall) and leaves Hume sessions alone."""
    from app.sessions import make_session
    from app.workbench.server import _attach_fall_diagnosis

    s = LolaSession("step_off", "ref", {"platform.height": 0.05})  # 4 cm now falls 1.63 s after its late contact
    _attach_fall_diagnosis(s)
    r = s.run()
    assert r["status"] == "fell"
    lines = s.diagnosis.summary(s.t, True, last=1)
    assert lines[0].startswith("late contact:") and any("sole limit" in ln for ln in lines[1:-1])
    # causes(): the summary's late-contact, limit and foot-on-an-edge lines only (what reproduce's Runs table
    # shows), the late contact's with the capture point at the planned end of its double support; this fall
    # follows its late contact within two steps
    want = [ln for ln in lines if ln.startswith("late contact")
            or " modification at its limit " in ln or " on an edge of its sole " in ln]
    got = s.diagnosis.causes(s.t)
    assert got[1:] == want[1:]
    assert got[0].startswith(want[0] + "; at the planned end of that double support (the left foot's lift-off")
    assert any(" on an edge of its sole " in ln for ln in lines)
    assert lines[-1].startswith("lift-off of the") and "capture point" in lines[-1]
    assert len([x for x in lines if x.startswith("late contact")]) == 1
    n_late = len(s.diagnosis.late_contacts())
    assert n_late >= 1
    assert len([x for x in s.diagnosis.summary(s.t, True, last=2) if x.startswith("late contact")]) == min(2, n_late)
    h = make_session("hume", "balance", None, {"sea.torque_limit": 40.0}, duration=3.0)
    _attach_fall_diagnosis(h)  # Hume's why lines (app/trace_hume.py), for the status line after a fall
    assert h.diagnosis in h.observers and h.diagnosis.summary(0.5, False) == []
    r = h.run()
    assert r["status"] == "fell"
    assert h.diagnosis.summary(h.t, True, last=2)[0].startswith("motor torque at its limit: r_knee")


def test_causes_name_only_what_happened_within_two_steps_of_the_fall():
    """The "why" must not blame a late contact or limit episode walked off seconds before the fall: only those
    within two step times (1.6 s) of it count; with neither, it gives the last lift-off's capture point and CoM
    speed against the plan's. Fed with a real session's diagnosis object and a synthetic history."""
    s = LolaSession("flat", "ref", duration=0.01)
    d = FallDiagnosis(s)
    assert d.cause_window_s == pytest.approx(1.6)
    late = [{"foot": "right", "t_planned": 3.24, "delay_s": 0.07, "loaded": True},
            {"foot": "left", "t_planned": 8.84, "delay_s": 0.19, "loaded": True}]
    d.late_contacts = lambda: late
    d.limits = [{"foot": "right", "what": "tilt", "param": "hybrid.max_tilt", "limit": 0.25, "t_start": 5.0,
                 "duration_s": 0.1}]
    d.liftoffs = [{"t": 9.0, "f": 1, "foot": "right", "stance": "left", "v": 0.46, "v_plan": 0.61,
                   "cp": [-0.004, -0.181], "cp_plan": [0.038, -0.017]}]
    assert d.causes(9.5) == ["late contact: left foot, planned touchdown t=8.840 s, carried 100 N only 190 ms later; "
                             "at the planned end of that double support (the right foot's lift-off, t=9.000 s) the "
                             "capture point was -0.4 cm forward, -18.1 cm left of the left TCP (plan +3.8, -1.7), CoM "
                             "0.46 m/s (plan 0.61)"]
    assert d.causes(8.95)[0].endswith("190 ms later")  # a fall before that lift-off: nothing to add
    late.pop()
    why = d.causes(9.5)  # the late contact at 3.24 s and the limit episode at 5.0 s are outside the window
    assert why == ["no late contact, no foot modification at a limit and no foot on an edge in the last 1.6 s; at "
                   "the last lift-off "
                   "(right foot, t=9.000 s) the capture point was -0.4 cm forward, -18.1 cm left of the left TCP "
                   "(plan +3.8, -1.7), CoM 0.46 m/s (plan 0.61)"]
    assert d.causes(6.0) == ["right foot tilt modification at its limit (hybrid.max_tilt 0.25) from t=5.000 s for "
                             "100 ms"]  # the late contact at 3.24 s is 2.8 s before this fall: no cause
    assert d.causes(4.5)[0] == "late contact: right foot, planned touchdown t=3.240 s, carried 100 N only 70 ms later"
    # a foot on an edge counts within the window too (here alone: the late contact at 3.24 s is outside it)
    d.tips = [{"foot": "right", "t_start": 5.6, "duration_s": 0.5, "fz_min": 120.0, "fz_max": 640.0,
               "pitch_deg": 4.3, "t_pitch": 5.9, "roll_deg": 5.7, "t_roll": 6.0}]
    assert d.causes(7.0) == ["right foot on an edge of its sole from t=5.600 s for 500 ms, carrying 120-640 N: "
                             "tilted 4.3 deg onto its toe (t=5.900 s) and 5.7 deg onto its outer edge (t=6.000 s) "
                             "against the ground"]
    assert not any("edge of its sole" in ln for ln in d.causes(9.5))  # ended 3.4 s before this one
    # of two in the window, the longest is named, not the latest (the foot rolling over as the robot goes down)
    d.tips.append({"foot": "left", "t_start": 6.8, "duration_s": 0.12, "fz_min": 105.0, "fz_max": 640.0,
                   "pitch_deg": 3.9, "t_pitch": 6.8, "roll_deg": -10.2, "t_roll": 6.9})
    assert d.causes(7.0)[0].startswith("right foot on an edge of its sole from t=5.600 s")
    d.tips[0]["duration_s"] = 0.1
    assert d.causes(7.0)[0].startswith("left foot on an edge of its sole from t=6.800 s for 120 ms")
    assert "10.2 deg onto its outer edge" in d.causes(7.0)[0]  # roll - : the left foot's left (outer) edge down


def test_an_early_contact_is_not_reported_late_unless_the_foot_bounced_off():
    """toe_only (new): the right foot meets the board before its planned touchdown and stays on it; the method
    holds its load at F_z,ec = 30 N (< 100 N) on purpose, so that touchdown is an early contact, not a late one.
    step_down (ref), on the soft contact: the right foot bounces off the board after its early contact and is in the
    air at the planned touchdown (8.040 s): it is timed like any touchdown, and is late by the time it carries
    100 N. flat (new): on the stiff contact every touchdown is an early contact whose foot hovers on the ground at
    0-10 N through the planned touchdown (no pad switch closed): none is late."""
    for scenario, variant, sets, bounced in (("toe_only", "new", SOFT, False), ("step_down", "ref", SOFT, True)):
        s = LolaSession(scenario, variant, sets, duration=8.4)
        pads = {}
        s.observers.append(lambda se: pads.__setitem__(round(se.controller.signals["t"], 3),
                                                       any(se.controller.signals["pads_raw"][1])))
        tr = trace.trace(s, every_ms=100.0)
        (ec,) = [e for e in tr.early_contacts if e["foot"] == "right" and e["t"] > 7.5]
        c = s.pattern.contact[:, 1]
        tds = (np.flatnonzero(~c[:-1] & c[1:]) + 1) * s.pattern.dt  # the right foot's planned touchdowns
        t_td = float(tds[tds > ec["t"]].min())  # the one the early contact came before
        assert ec["t"] < t_td
        assert pads[round(t_td, 3)] is not bounced  # in contact at the planned touchdown, or off the board
        late = [c for c in tr.late_contacts if c["foot"] == "right" and abs(c["t_planned"] - t_td) < 0.01]
        assert bool(late) == bounced, (scenario, late)
    flat = trace.trace(LolaSession("flat", "new", {}, duration=6.0), every_ms=1000.0)
    assert len(flat.early_contacts) >= 5 and flat.late_contacts == []


def test_capture_offset_against_hand_computation():
    """ξ = c + ċ/ω, ω = sqrt(g/h), expressed in the foot's frame: checked on numbers worked out by hand."""
    tcp = np.array([1.0, 2.0, 0.05])
    still = trace.capture_offset(np.array([1.1, 2.0, 0.97]), np.zeros(3), tcp, 0.0)
    assert still == pytest.approx([0.1, 0.0])
    omega = np.sqrt(9.81 / 0.92)
    moving = trace.capture_offset(np.array([1.0, 2.0, 0.97]), np.array([0.5, 0.0, 0.0]), tcp, 0.0)
    assert moving == pytest.approx([0.5 / omega, 0.0])
    # a foot turned 90 deg to the left: world +x is the foot's right (-y), world +y its forward
    turned = trace.capture_offset(np.array([1.0, 2.1, 0.97]), np.array([0.5, 0.0, 0.0]), tcp, np.pi / 2)
    assert turned == pytest.approx([0.1, -0.5 / omega])


def test_liftoff_capture_point_follows_the_plan_on_flat_and_not_after_a_late_contact():
    """On flat ground the measured capture point at each lift-off stays within 3 cm of the plan's and the torso
    pitches at under 5 deg/s; after the unplanned 1 cm step-down of step_off the capture point is more than 4 cm
    ahead of the plan's and the torso pitches forward at over 6 deg/s (the late contact's signature). The robot's
    forward angular momentum about its CoM grows by under 1.5 N m s in a flat double support and by over 2 in the
    late one (measured: +0.6 and +3.0). On the soft contact (SOFT): on the model's, step_off 1 cm walks."""
    flat = trace.trace(LolaSession("flat", "ref", SOFT, duration=8.3), every_ms=100.0)
    lifts = [c for c in flat.liftoffs if c["t"] > 2.0]
    assert len(lifts) >= 6
    for c in lifts:
        assert abs(c["cp"][0] - c["cp_plan"][0]) < 0.03 and abs(c["v"] - c["v_plan"]) < 0.1
        assert abs(c["pitch_rate_dps"]) < 5.0
        assert abs(c["dL_pitch_ds"]) < 1.5
    s = LolaSession("step_off", "ref", {**SOFT, "platform.height": 0.01}, duration=8.3)
    off = trace.trace(s, every_ms=100.0)
    late = off.late_contacts[0]
    after = [c for c in off.liftoffs if c["t"] > late["t_planned"]][0]
    assert after["stance"] == late["foot"]
    assert after["cp"][0] - after["cp_plan"][0] > 0.04 and after["v"] > after["v_plan"] + 0.1
    assert after["pitch_rate_dps"] > 6.0  # the trailing foot carried the robot on its toe: a forward pitch
    assert after["dL_pitch_ds"] > 2.0  # ... its ground force passed behind the CoM: angular momentum, forward
    assert any(line.startswith("lift-off of the") for line in off.diagnosis())


def test_angular_momentum_against_a_spinning_body():
    """GroundTruth.angular_momentum on a free rigid body spun about the world y axis (pitch) and x (roll): L = I ω,
    turned into a foot frame of heading 90 deg (its forward axis is world +y)."""
    import mujoco

    xml = """<mujoco><worldbody><body name="torso"><freejoint/>
      <inertial pos="0 0 0" mass="2" diaginertia="0.3 0.5 0.7"/>
      <site name="l_tcp" euler="0 0 90"/><site name="r_tcp"/></body></worldbody></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    d.qvel[3:6] = [0.2, -1.5, 0.0]  # body angular velocity (world-aligned at identity orientation)
    mujoco.mj_forward(m, d)

    class _Sim:
        model, data = m, d

    gt = trace.GroundTruth(_Sim())
    pitch, roll = gt.angular_momentum(1)  # heading 0: pitch about +y, roll about +x
    assert pitch == pytest.approx(0.5 * -1.5) and roll == pytest.approx(0.3 * 0.2)
    pitch, roll = gt.angular_momentum(0)  # heading 90 deg: forward is +y, lateral (pitch axis) is -x
    assert pitch == pytest.approx(-0.3 * 0.2) and roll == pytest.approx(0.5 * -1.5)
    cp, v, L_pitch, L_roll = gt.capture_and_momentum(0)  # one mj_subtreeVel for both: the same figures
    assert (L_pitch, L_roll) == (pitch, roll) and v == gt.capture(0)[1] and np.array_equal(cp, gt.capture(0)[0])


def test_late_contacts_under_a_held_plan_start_where_the_plan_reached_the_touchdown():
    """With pattern.hold_for_contact the plan's clock stops at the touchdown sample while the leading foot is not
    down: the late contact is timed from the tick the plan reached that sample (the tracker's sensor-clock
    touchdowns, the same mapping), not from the end of the hold. On the plain cart-table plan and contact-only
    c_z the episode was measured on (on the multi-body corrected plan the same contact is 42 ms late)."""
    s = LolaSession("step_down", "ref", {"pattern.hold_for_contact": 1.0, "board.height": 0.04,
                                         "pattern.multibody_iters": 0, "hybrid.c_z": 4.1e7,
                                         "hybrid.release_load": 0.0, "pattern.swing_x_frac": 1.0,
                                         "contact.noslip_iterations": 0}, duration=10.0)
    tr = trace.trace(s, every_ms=1000.0)
    assert s.controller.plan_hold > 0.05 and tr.late_contacts
    td = s.tracker.series()["touchdowns"]
    for c in tr.late_contacts:
        foot = 0 if c["foot"] == "left" else 1
        assert np.min(np.abs(td[td[:, 1] == foot, 0] - c["t_planned"])) < 1e-9
    # The hold itself is part of the lateness: the left foot's contact after the board is 70 ms late, 54 ms of
    # it held (timed from the end of the hold it would be 16 ms, under the 30 ms threshold, and not reported).
    assert max(c["delay_s"] for c in tr.late_contacts) > 0.05


def test_limit_episodes_count_the_ticks_a_foot_modification_sits_at_its_kinematic_limit():
    """After the 2 cm step-off (step_off, ref) the left foot touches with its toes and bounces off; its latched
    toe-only contact model turns the double support's load demand into toe-down tilt, and |sin γ| reaches
    hybrid.max_tilt at ~8.9 s (the latch wind-up of the README). The trace's episodes must cover exactly the
    ticks at the limit, counted here from the controller's own Δw; flat walking never reaches a limit."""
    s = LolaSession("step_off", "ref", {**SOFT, "platform.height": 0.02}, duration=9.05)
    at = []
    s.observers.append(lambda se: at.append((se.controller.signals["t"],
                                             float(np.max(np.abs(se.controller.signals["dw"][0][:2]))))))
    tr = trace.trace(s, every_ms=1000.0)
    lim = s.params["hybrid.max_tilt"]
    ticks = [t for t, v in at if v >= lim - 1e-12]
    eps = [e for e in tr.limits if e["foot"] == "left" and e["what"] == "tilt"]
    assert ticks and eps and 8.8 < eps[0]["t_start"] < 9.0
    assert eps[0]["t_start"] == pytest.approx(ticks[0])
    assert sum(e["duration_s"] for e in eps) == pytest.approx(len(ticks) * s.sim.dt, abs=1.5e-3 * len(eps))
    assert any("left foot tilt modification at its limit" in line for line in tr.diagnosis())
    flat = trace.trace(LolaSession("flat", "ref", duration=3.0), every_ms=1000.0)
    assert flat.limits == []


def test_the_saturation_figure_counts_the_stance_foot_only():
    """"stance-foot torque demand at the sole limit": one sample per tick, of the foot the robot stands on (the
    planned contact foot, in double support the leading one), never of the other loaded foot. It used to count
    every foot over 100 N, which diluted the figure with an early-contact foot held at 30 N (64 % against the
    stance foot's 100 % on step_off 4 cm)."""
    s = LolaSession("step_off", "ref", {"platform.height": 0.04})
    d = FallDiagnosis(s)
    feet = []
    s.observers.append(d)
    s.observers.append(lambda se: feet.append((se.controller.signals["t"],
                                               trace._stance_foot(se.pattern, int(se.controller.signals["k"])),
                                               [float(x[2]) for x in se.controller.signals["lambda"]])))
    s.run()
    loaded = {round(t, 6) for t, f, fz in feet if fz[f] > trace.LATE_CONTACT_FORCE_N}
    assert [round(x[0], 6) for x in d.sat] == sorted(loaded)  # one entry per tick the stance foot is loaded


def test_the_estimator_check_flags_a_cop_rule_closure_whose_pad_never_touches():
    """FallDiagnosis._check_estimator on a synthetic stream: a pad that rule (iii) closes (enhanced, not switched)
    and whose touch sensor stays at 0 for 0.1 s is one false closure; one whose pad touches within 0.1 s is none;
    a switched (raw) pad is never checked."""
    class _Sim:
        touch = np.zeros((2, 4))

        def pad_forces(self):
            return self.touch.copy()

    class _S:
        sim, params = _Sim(), {"partial.margin_d": 0.02}

    d = FallDiagnosis.__new__(FallDiagnosis)
    d.false_closures, d.rule_closures, d._closing, d._enh_prev = [], [], [], [0, 0]
    d._pad_names = ["front left", "front right", "rear left", "rear right"]
    s = _S()
    g = lambda enh, raw: {"code_enh": enh, "code_raw": raw}  # noqa: E731
    d._check_estimator(s, 1.000, g((12, 0), (12, 0)))  # heel pads switched: nothing to check
    assert d._closing == []
    d._check_estimator(s, 1.001, g((15, 0), (12, 0)))  # both front pads closed by the rule
    for k in range(2, 120):
        if k == 40:
            s.sim.touch[0, 1] = 50.0  # the front right pad touches 39 ms later
        d._check_estimator(s, 1.0 + k * 1e-3, g((15, 0), (12, 0)))
    assert d.rule_closures == [(1.001, 0, 0), (1.001, 0, 1)] and d.unconfirmed_closures() == []
    assert d.false_closures == [{"foot": "left", "foot_index": 0, "t": 1.001, "pads": ["front left"],
                                 "margin_d": 0.02}]
    assert trace._estimator_lines(d.false_closures) == [
        "contact estimator: left foot front left pad closed by the CoP rule (iii) at t=1.001 s without touching "
        "within 100 ms (ground truth; partial.margin_d 20 mm)"]


def test_trace_names_the_heel_only_false_closure_of_a_too_small_margin():
    """The finding behind partial.margin_d = 20 mm, through `footlab trace`'s own check: with d = 10 mm, heel_only/new
    closed both front pads at the CoP calculator's first tick (8.122 s), 140 ms before the toe touched. Since the
    CoP is computed in the foot's axes (2026-12-15) that takes d = 5 mm (8.11-8.13 s as the model changed);
    10 mm closes none falsely."""
    tr = trace.trace(LolaSession("heel_only", "new", {**SOFT, "partial.margin_d": 0.005}), end=8.3)
    assert [(c["foot"], c["pads"]) for c in tr.false_closures] == [("right", ["front left", "front right"])]
    assert 8.1 <= tr.false_closures[0]["t"] <= 8.15  # at the CoP calculator's first ticks, before the toe lands
    assert any(line.startswith("contact estimator: right foot front left and front right pads") for line in
               tr.diagnosis())


def test_a_late_contact_is_paired_with_the_liftoff_that_ends_its_double_support():
    """late_contact_aftermath: the first lift-off after the planned touchdown, its capture point outward of the
    stance foot (+y for a left stance foot, -y for a right one) and its excess over the plan's."""
    d = FallDiagnosis.__new__(FallDiagnosis)
    d.late_contacts = lambda: [{"foot": "right", "t_planned": 8.04, "delay_s": 0.136, "loaded": True},
                               {"foot": "left", "t_planned": 8.84, "delay_s": 0.2, "loaded": False}]
    lift = {"t": 8.2, "f": 0, "foot": "left", "stance": "right", "v": 0.78, "v_plan": 0.61, "cp": [0.098, -0.011],
            "cp_plan": [0.041, 0.016], "dL_pitch_ds": 3.1}
    d.liftoffs, d._pending = [dict(lift, t=7.4, stance="left"), lift], []
    first, second = d.late_contact_aftermath()
    assert first["liftoff_t"] == 8.2 and first["delay_s"] == 0.136
    assert first["cp_forward"] == 0.098 and first["cp_outward"] == pytest.approx(0.011)  # right foot: -y is out
    assert first["cp_excess_forward"] == pytest.approx(0.057) and first["cp_excess_outward"] == pytest.approx(0.027)
    assert first["v_excess"] == pytest.approx(0.17) and first["dL_pitch_ds"] == 3.1
    assert second["liftoff_t"] is None and second["cp_forward"] is None  # the run ended before the next lift-off
    assert trace.liftoff_capture(dict(lift, stance="left"))["cp_outward"] == -0.011


def test_foot_gap_is_the_sole_height_over_the_terrain_under_it():
    """GroundTruth.foot_gap against the scene: standing on the step_off platform both soles sit at its surface
    (pressed in by the static sink, < 2 mm); lifted 5 cm, the gap is 5 cm more; carried past the platform's
    edge, the platform's 3 cm are added; the foot's own pads and the robot's legs never stop the ray."""
    import mujoco

    s = LolaSession("step_off", "ref", {"platform.height": 0.03})
    g = trace.GroundTruth(s.sim)
    m, d = s.sim.model, s.sim.data
    mujoco.mj_forward(m, d)
    g0 = [g.foot_gap(f)[0] for f in range(2)]
    assert all(-0.002 < x < 0.0005 for x in g0), g0
    d.qpos[2] += 0.05
    mujoco.mj_forward(m, d)
    assert [g.foot_gap(f)[0] for f in range(2)] == pytest.approx([x + 0.05 for x in g0], abs=2e-4)
    edge = min(b.x + b.length / 2 for b in s.terrain.boards)  # the platform's front edge
    d.qpos[0] += edge + 0.3 - float(d.site_xpos[m.site("l_tcp").id][0])
    mujoco.mj_forward(m, d)
    assert [g.foot_gap(f)[0] for f in range(2)] == pytest.approx([x + 0.08 for x in g0], abs=2e-4)


def test_a_late_contact_line_gives_the_foot_height_at_the_planned_touchdown():
    """step_off 4 cm, ref: the first floor touchdown is reported with the sole's height over the floor then."""
    s = LolaSession("step_off", "ref", {**SOFT, "platform.height": 0.04})
    tr = trace.trace(s)
    first = tr.late_contacts[0]
    assert 0.02 < first["gap_m"] < 0.08  # the platform's 4 cm, give or take the force control's modifications
    line = next(x for x in tr.diagnosis() if x.startswith(f"late contact: {first['foot']}"))
    assert f"({100 * first['gap_m']:.1f} cm above the ground and " in line


def test_the_gap_text_names_the_foot_and_the_com_motion():
    assert trace._gap_text({"gap_m": 0.036, "foot_vz": 0.03, "com_vz": 0.02}) == \
        " (3.6 cm above the ground and rising 3 cm/s then, the CoM rising 2 cm/s)"
    assert trace._gap_text({"gap_m": 0.012, "foot_vz": -0.002, "com_vz": 0.001}) == \
        " (1.2 cm above the ground and still then)"
    assert trace._gap_text({"gap_m": 0.012, "foot_vz": -0.08, "com_vz": -0.01}) == \
        " (1.2 cm above the ground and descending 8 cm/s then, the CoM descending 1 cm/s)"
    assert trace._gap_text({"gap_m": -0.002, "foot_vz": 0.03}) == \
        " (pressed 0.2 cm into the ground and rising 3 cm/s then)"
    assert trace._gap_text({"gap_m": 0.0001, "foot_vz": 0.0}) == " (on the ground and still then)"
    assert trace._gap_text({"gap_m": None, "foot_vz": None}) == "" and trace._gap_text({}) == ""


def test_foot_tilt_signs_against_a_known_rotation():
    """GroundTruth.foot_tilt on the start pose turned about the world axes by a known angle: pitching the whole
    robot +3 deg about y (x toward -z) puts the toes down, +3 deg about x (y toward +z) the right edges down; the
    start pose itself stands flat."""
    s = LolaSession("flat", "ref", duration=0.01)
    g = trace.GroundTruth(s.sim)
    bp, bq, j = s.controller.initial_configuration()
    for f in range(2):
        assert np.degrees(np.abs(g.foot_tilt(f))).max() < 0.2
    a = np.radians(3.0)
    for axis, expect in ((1, (0.0, 3.0)), (0, (3.0, 0.0))):
        q = np.zeros(4)
        q[0], q[1 + axis] = np.cos(a / 2), np.sin(a / 2)  # w-x-y-z; the start pose's own quaternion is identity
        assert np.allclose(bq, [1, 0, 0, 0], atol=1e-9)
        s.sim.set_configuration(bp, q, j)
        for f in range(2):
            assert np.degrees(g.foot_tilt(f)) == pytest.approx(expect, abs=0.05)
    assert trace.edge_names("right", 3.0, -1.0) == ("heel", "outer edge")
    assert trace.edge_names("left", 3.0, 1.0) == ("toe", "inner edge")


def test_step_off_names_the_edge_the_stance_foot_stood_on_and_the_early_contact_without_obstacle():
    """step_off 1 cm (ref): after the late contact the right stance foot rolls onto its outer edge; the diagnosis's
    episode is checked against the pads' touch sensors at its most tilted instant (the outer pads carry the foot,
    the inner ones do not). The next (left) foot meets the floor early, below a 1 cm step-down: no obstacle, the
    ground 1 cm under the planned ground and the foot below its planned height."""
    s = LolaSession("step_off", "ref", {**SOFT, "platform.height": 0.01}, duration=9.0)
    touch = {}
    s.observers.append(lambda se: touch.__setitem__(round(se.sim.data.time, 3), se.sim.pad_forces()))
    tr = trace.trace(s, every_ms=100.0)
    right = [e for e in tr.tips if e["foot"] == "right" and 8.2 < e["t_start"] < 8.5]
    assert right, tr.tips
    ep = right[0]
    assert ep["roll_deg"] > 3.0 and ep["duration_s"] > 0.3  # + right edge down: the right foot's outer edge
    pads = touch[round(ep["t_roll"], 3)][1]  # right foot's pads: front left, front right, rear left, rear right
    centres = s.controller.layout.centres
    outer, inner = centres[:, 1] < 0, centres[:, 1] > 0
    assert pads[outer].sum() > 200.0 and pads[inner].sum() < 0.05 * pads[outer].sum()
    assert any("right foot on an edge of its sole" in ln and "onto its outer edge" in ln for ln in tr.diagnosis())
    (ec,) = [e for e in tr.early_contacts if e["foot"] == "left"]
    assert ec["ground_dz_m"] == pytest.approx(-0.01, abs=0.002)
    assert ec["foot_dz_m"] < -0.01  # the foot came down lower than its plan by more than the step-down
    line = next(ln for ln in tr.diagnosis() if ln.startswith("early contact detected: left"))
    assert "no obstacle: the ground there 1.0 cm below the planned ground" in line


def test_early_contact_on_the_board_is_an_obstacle():
    """early_contact (new): the right foot meets the undetected 4 cm board: the ground under it is 4 cm above the
    planned ground (the board's height, read from the scene). Every flat touchdown before it is an early contact
    too on the stiff contact (models/lola.xml), each on ground at the planned height: no obstacle."""
    s = LolaSession("early_contact", "new", {}, duration=8.1)
    tr = trace.trace(s, every_ms=100.0)
    t_board = s.tracker.t_impact
    (ec,) = [e for e in tr.early_contacts if e["foot"] == "right" and e["t"] >= t_board - 0.002]
    flat = [e for e in tr.early_contacts if e["t"] < t_board - 0.002]
    assert flat and all(abs(e["ground_dz_m"]) < 0.002 for e in flat)
    board = max(b.height for b in s.terrain.boards)
    assert ec["ground_dz_m"] == pytest.approx(board, abs=0.002)
    head = f"early contact detected: right foot at t={ec['t']:.3f} s"
    line = next(ln for ln in tr.diagnosis() if ln.startswith(head))
    assert f"on an obstacle {100 * board:.1f} cm above the planned ground" in line


def test_a_swing_contact_outside_the_early_contact_window_is_named():
    """uneven seed 5 (new): the right foot, planned to lift off at 9.000 s, still stands on a sole edge when the
    window's planned part opens (9.064 s), unloading but never under F_air with its pads open, so its window stays
    shut: at 9.065 s it carries 109 N with a pad closed, which the trace names as a contact the method did not see
    (the plan's clock alone had taken it for an early contact). The early_contact run (every early contact seen) has
    no such line; the episode's fields are checked against the controller's own signals tick by tick."""
    s = LolaSession("uneven", "new", {"plate.seed": 5}, duration=9.2)
    ticks = []
    s.observers.append(lambda ss: ticks.append((ss.controller.signals["t"],
                                                ss.controller.signals["swing"] if
                                                ss.controller.pattern.swing_s[ss.controller.signals["k"]] > 0.1
                                                else -1,  # the window's planned part
                                                bool(ss.controller.signals["ec_window"][1]),
                                                bool(ss.controller.signals["ec_detected"][1]),
                                                float(ss.controller.signals["lambda"][1, 2]),
                                                bool(np.any(ss.controller.signals["pads_raw"][1])))))
    tr = trace.trace(s, every_ms=100.0)
    (ep,) = [e for e in tr.unseen if e["foot"] == "right" and 9.0 < e["t_start"] < 9.2]
    hit = [t for t, sw, win, det, fz, pad in ticks if sw == 1 and not win and not det and fz > 100.0 and pad
           and 9.0 < t < 9.2]
    assert hit and ep["t_start"] == pytest.approx(hit[0]) and ep["t_liftoff"] == pytest.approx(9.0, abs=1e-6)
    assert ep["max_fz"] > 100.0
    line = next(ln for ln in tr.diagnosis() if ln.startswith("right foot loaded in its swing outside"))
    assert f"t={ep['t_start']:.3f} s" in line and "not sensed in the air" in line
    s2 = LolaSession("early_contact", "new", {}, duration=8.4)
    assert trace.trace(s2, every_ms=100.0).unseen == []


def test_step_down_board_foot_side_overhang_against_the_pads():
    """ImpactTracker's board_side_overhang_s (step_down 4 cm, ref): the right foot stands loaded on the board with
    a pad centre beyond the board's inner edge for a good part of its stance. Checked against an independent
    count of the ticks on which the board foot carries > 100 N, touches the board, and has a pad centre at
    y > the board's inner edge (the board is axis-aligned, right of the walk)."""
    s = LolaSession("step_down", "ref", {**SOFT, "board.height": 0.04}, duration=8.9)
    (board,) = s.terrain.boards
    inner = board.y + board.width / 2
    m = s.sim.model
    pads = [m.geom(f"r_pad{j}").id for j in range(4)]
    bid = m.geom(board.name).id
    count = [0]

    def obs(se):
        d = se.sim.data
        on = any(bid in (g1, g2) and (g1 in pads or g2 in pads) for g1, g2 in d.contact.geom[: d.ncon].tolist())
        if on and se.controller.signals["lambda"][1][2] > 100.0 and max(d.geom_xpos[g][1] for g in pads) > inner:
            count[0] += 1

    s.observers.append(obs)
    r = s.run()
    assert r["board_side_overhang_edge"] == "inner" and r["board_side_overhang_s"] > 0.3
    assert r["board_side_overhang_s"] == pytest.approx(count[0] * s.sim.dt, abs=0.01)
    assert 0.0 < r["board_side_overhang_max_m"] < 0.06


def test_the_workbench_warns_while_a_foot_height_modification_stands_at_its_limit():
    """The status line's live warning (app.workbench.status.limit_warnings) reads the session's FallDiagnosis: a
    foot whose height modification the clip holds at hybrid.max_dz is named with the CoM height error; none below
    it or before the first tick (and a tilt episode is not a height warning)."""
    from app.workbench.status import limit_warnings

    p = {"hybrid.max_tilt": 0.25, "hybrid.max_dz": 0.10}
    sig = {"com_height": 1.019, "com_height_ref": 0.920}
    diag = FallDiagnosis(LolaSession("flat", "new", duration=0.01))
    assert limit_warnings(diag.open_limits(), sig) == []  # before the first tick
    diag._track_limits(p, 1.0, np.array([[0.0, 0.25, -0.1], [0.0, 0.0, -0.05]]))
    (w,) = limit_warnings(diag.open_limits(), sig)
    assert w.startswith("left foot height modification at its limit hybrid.max_dz (0.1 m)") and "+9.9 cm" in w
    diag._track_limits(p, 1.001, np.array([[0.0, 0.25, -0.09], [0.0, 0.0, -0.05]]))
    assert limit_warnings(diag.open_limits(), sig) == []


def test_stance_feet_of_the_whole_plan_match_stance_foot():
    """FallDiagnosis reads the stance foot of every plan sample from one list (`_stance_feet`, computed once)."""
    from app.runner import LolaSession

    se = LolaSession("flat", "new", {"pattern.n_steps": 4}, duration=0.01)
    pat = se.pattern
    assert trace._stance_feet(pat) == [trace._stance_foot(pat, k) for k in range(pat.n)]


def test_touch_sums_on_floats_match_numpys_row_sums():
    """FallDiagnosis sums each foot's four pad forces left to right on Python floats: the same sums as numpy's
    sum(axis=1) of the (2, 4) pad_forces array (cancellation-prone magnitudes included)."""
    rng = np.random.default_rng(3)
    crafted = [np.array([[1e16, 1.0, 1.0, -1e16], [5.0, 1e-17, -0.0, 0.0]])]
    for x in crafted + [rng.standard_normal((2, 4)) * 10.0 ** rng.integers(-3, 5, (2, 4)) for _ in range(5000)]:
        (a0, a1, a2, a3), (c0, c1, c2, c3) = x.tolist()
        assert [a0 + a1 + a2 + a3, c0 + c1 + c2 + c3] == x.sum(axis=1).tolist()


def test_limit_episodes_open_exactly_when_at_limit_says_so():
    """_track_limits (its max() written as a comparison, and its early return when nothing is at a limit) opens an
    episode exactly for at_limit(max(|sx|, |sy|), lim_t) and at_limit(dz, lim_z) of each foot, NaN included."""
    from app.runner import LolaSession
    from controllers.hybrid_control import at_limit

    p = {"hybrid.max_tilt": 0.25, "hybrid.max_dz": 0.10}
    vals = [0.0, 0.25, -0.25, 0.25 - 5e-13, 0.24, 0.1, -0.1, 0.1 - 2e-12, float("nan"), 0.3]
    rng = np.random.default_rng(1)
    diag = FallDiagnosis(LolaSession("flat", "new", duration=0.01))
    for _ in range(2000):
        dw = rng.choice(vals, size=(2, 3))
        diag._open, diag.limits = {}, []  # no episode open before this tick
        diag._track_limits(p, 1.0, dw)
        want = [(f, w) for f, (sx, sy, dz) in enumerate(dw.tolist())
                for w, at in (("tilt", at_limit(max(abs(sx), abs(sy)), 0.25)), ("height", at_limit(dz, 0.10))) if at]
        assert [(0 if e["foot"] == "left" else 1, e["what"]) for e in diag.limits] == want
