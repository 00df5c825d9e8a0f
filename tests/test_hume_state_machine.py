"""Stepping state machine of Fig. 6a with Table II's timings: phase order, durations, landing ended by the contact
switch (not before min_land_fraction), the swing-time extension, the swap of the stance foot, and the failure when
no contact comes. Hand-computed timelines. Does not test the controller that runs in each phase."""
import pytest

from controllers.hume_state_machine import PARAMS, Phase, StepStateMachine

DT = 0.000667


def run(sm, t_end, contact_at=None, t0=0.0):
    """Tick the machine; the swing foot's switch closes from `contact_at` seconds into each landing."""
    seq, t = [], t0
    while t < t_end:
        land_t = sm.elapsed(t) if sm.phase == Phase.LAND else -1
        contact = contact_at is not None and land_t >= contact_at
        new = sm.update(t, contact)
        if new is not None:
            seq.append((round(t, 4), new, sm.stance))
        t += DT
    return seq


def first(seq):
    """Time of the first entry into each phase."""
    out = {}
    for tt, p, _ in seq:
        out.setdefault(p, tt)
    return out


def values(**kw):
    v = {p.name: p.default for p in PARAMS}
    v.update(kw)
    return v


def test_table_ii_timeline_and_stance_swap():
    sm = StepStateMachine(values())
    assert sm.phase == Phase.INIT and sm.stance == 0 and sm.swing == 1
    seq = run(sm, 0.8 + 0.45, contact_at=0.15)
    phases = [p for _, p, _ in seq]
    assert phases[:5] == [Phase.LIFT_TRANS, Phase.LIFT, Phase.LAND, Phase.LAND_TRANS, Phase.DUAL]
    t = first(seq)
    assert t[Phase.LIFT_TRANS] == pytest.approx(0.8, abs=DT)
    assert t[Phase.LIFT] - t[Phase.LIFT_TRANS] == pytest.approx(0.024, abs=DT)  # Table II transition
    assert t[Phase.LAND] - t[Phase.LIFT] == pytest.approx(0.145, abs=DT)  # lifting
    assert t[Phase.LAND_TRANS] - t[Phase.LAND] == pytest.approx(0.15, abs=DT)  # landing (contact at its end)
    assert t[Phase.DUAL] - t[Phase.LAND_TRANS] == pytest.approx(0.024, abs=DT)
    assert seq[4][2] == 1 and sm.steps == 1  # the landed left foot is the new stance foot
    # after 16 ms of dual support the right foot lifts
    assert phases[5] == Phase.LIFT_TRANS and seq[5][0] - seq[4][0] == pytest.approx(0.016, abs=DT)


def test_early_contact_ends_landing_but_not_before_min_fraction():
    sm = StepStateMachine(values(**{"sm.init": 0.0}))
    seq = run(sm, 0.5, contact_at=0.0)  # the switch is closed from the start of landing
    t = first(seq)
    assert t[Phase.LAND_TRANS] - t[Phase.LAND] == pytest.approx(0.4 * 0.15, abs=DT)


def test_swing_time_extension_and_failure():
    sm = StepStateMachine(values(**{"sm.init": 0.0}))
    run(sm, 0.024 + 0.1)  # into the lift phase
    sm.extend_landing(0.05)
    seq = run(sm, 0.6, contact_at=0.2, t0=0.124)
    t = first(seq)
    assert t[Phase.LAND_TRANS] - t[Phase.LAND] == pytest.approx(0.2, abs=DT)
    sm2 = StepStateMachine(values(**{"sm.init": 0.0}))
    run(sm2, 2.0)  # never a contact
    assert sm2.failed and sm2.phase == Phase.LAND
