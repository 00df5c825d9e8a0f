"""The paper's early-contact experiment at short duration: the impact is detected the same way for both
variants, and the method reduces the inclination change (paper Fig. 7: 3.1 -> 1.2 deg sagittal). Ref and new
differ only in the method switch. The full experiments run in `footlab reproduce`."""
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


def test_partial_foothold_estimator_sees_heel_only_contact():
    s = LolaSession("heel_only", "new", duration=8.1)
    s.run()
    tr = s.tracker.series()
    after = tr["t"] > 7.9
    codes_enh = tr["code"][after, 1, 1]
    assert (codes_enh == 12).any() or (codes_enh & 12 == 12).any()  # rear pads (heel) in the enhanced state
    assert not np.all(codes_enh == 15)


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
