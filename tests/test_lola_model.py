"""LOLA model: MuJoCo (scene) and pinocchio (bare robot file) describe the same robot; the ground is sized to
the paper's stiffness. Does not test the controller."""
import math

import mujoco
import numpy as np
import pytest

from app.calibration import measure_foot_stiffness
from app.sim import FOOT_STIFFNESS_N_PER_M, LolaSim
from controllers.hybrid_control import PARAMS as HYBRID_PARAMS
from models import LOLA_ROBOT, LOLA_SCENE

from _parity import assert_rigid_body_parity, load_models

SITES = ("l_tcp", "r_tcp", "l_ft", "r_ft")


@pytest.fixture(scope="module")
def models():
    return load_models(LOLA_SCENE, LOLA_ROBOT)


def random_configs(m, n=6, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.zeros(m.nq)
        q[:3] = rng.uniform(-1, 1, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(-0.6, 0.6, m.nq - 7)
        yield q


def test_total_mass(models):
    m, _, pm, _ = models
    mj = float(m.body_mass.sum())
    assert mj == pytest.approx(60.0, abs=3.0)  # paper: about 60 kg
    assert sum(i.mass for i in pm.inertias) == pytest.approx(mj, rel=1e-12)


def test_height_about_1_8_m(models):
    m, d, _, _ = models
    mujoco.mj_forward(m, d)
    top = max(d.geom_xpos[g][2] + (m.geom_size[g][0] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else 0)
              for g in range(m.ngeom))
    assert top == pytest.approx(1.8, abs=0.08)


def test_mass_matrix_gravity_and_frames(models):
    assert_rigid_body_parity(models, random_configs(models[0]), SITES)


def test_foot_has_four_pads_with_touch_sensors(models):
    m, _, _, _ = models
    for f in "lr":
        for i in range(4):
            assert m.geom(f"{f}_pad{i}").contype == 1
            assert m.sensor(f"{f}_pad{i}").type == mujoco.mjtSensor.mjSENS_TOUCH
        assert m.sensor(f"{f}_ft_force").type == mujoco.mjtSensor.mjSENS_FORCE


def test_ground_stiffness_matches_paper_and_cz_default():
    """Paper: total nominal ground stiffness 652,000 N/m, i.e. 326 kN/m per foot. The c_z default is the
    stiffness the force control moves the foot against: that ground in series with the leg servos (at the
    torso, whose height the joint targets fix), well under half the contact's own (app/calibration.py)."""
    r = measure_foot_stiffness()
    assert r["k_foot_n_per_m"] == pytest.approx(326e3, rel=0.1)
    assert r["k_commanded_n_per_m"] < 0.5 * r["k_foot_n_per_m"]
    cz_default = next(p.default for p in HYBRID_PARAMS if p.name == "hybrid.c_z")
    assert cz_default == pytest.approx(r["c_z_commanded"], rel=0.05)
    assert FOOT_STIFFNESS_N_PER_M == pytest.approx(r["k_foot_n_per_m"], rel=0.02)  # the start pose's sink uses it


def test_contact_impedance_keeps_the_standing_stiffness_and_stiffens_the_swing_foot():
    """models/contact.py: at contact.solimp_d = 0.1 (the model's) and 0.9 (the model up to f5e8807) the standing
    robot meets the same 327 kN/m per foot (k (1 - d) held constant), while the early_contact swing foot, which at
    d = 0.9 sinks ~10 mm into the board at ~100 N, sinks far less and carries far more at 0.1: the contact is
    closer to a spring in force units (the reason the model's d is 0.1)."""
    from app.runner import LolaSession
    from app.trace import GroundTruth

    for d in (0.1, 0.9):
        k = measure_foot_stiffness(sets={"contact.solimp_d": d})["k_foot_n_per_m"]
        assert k == pytest.approx(FOOT_STIFFNESS_N_PER_M, rel=0.02), d

    def impact(d: float) -> tuple[float, float]:
        # c_z of the contact alone, as when this was measured: with the series value the soft contact's
        # force control is unstable (early_contact/new falls at 2.7 s)
        # and the swing foot's horizontal travel of then (over all of single support)
        sets = {"contact.solimp_d": d, "hybrid.c_z": 4.1e7, "pattern.swing_x_frac": 1.0,
                "contact.noslip_iterations": 0}
        s = LolaSession("early_contact", "new", sets, duration=8.05)
        g, deepest = GroundTruth(s.sim), (1.0, 0.0)
        while s.tick():
            if s.t > 7.85:
                gap = g.foot_gap(1)[0]
                if gap < deepest[0]:
                    deepest = (gap, float(s.controller.signals["lambda"][1][2]))
        return deepest

    (sink_hi, f_hi), (sink_lo, f_lo) = impact(0.9), impact(0.1)
    assert sink_hi < -0.008 and f_hi < 200.0, (sink_hi, f_hi)
    assert sink_lo > -0.006 and f_lo > 3 * f_hi, (sink_lo, f_lo)


def test_pad_contact_is_untouched_at_the_model_default_and_refuses_a_bad_impedance():
    from models.contact import MODEL_D, apply_pad_contact, pad_solref

    spec = mujoco.MjSpec.from_file(str(LOLA_SCENE))
    assert apply_pad_contact(spec, MODEL_D) == 0
    written = {(-g.solref[0], -g.solref[1], g.solimp[0]) for g in spec.geoms if "_pad" in g.name}
    assert len(written) == 1  # every pad carries the same contact
    k, b, d = written.pop()
    assert (k, b) == pytest.approx(pad_solref(MODEL_D)) and d == pytest.approx(MODEL_D)  # the model file's own values
    assert apply_pad_contact(spec, 0.5) == 8
    pads = [g for g in spec.geoms if "_pad" in g.name]
    assert all(list(g.solref) == pytest.approx([-2940.0, -28.0]) and g.solimp[0] == g.solimp[1] == 0.5 for g in pads)
    with pytest.raises(ValueError, match="impedance"):
        pad_solref(1.0)


def _yaw_under_torque(torque: float, sets: dict) -> float:
    """The standing robot's torso yaw change [deg] after 0.5 s of a yaw torque [N m] on the torso."""
    from app.runner import LolaSession

    s = LolaSession("flat", "ref", sets, duration=1.0)
    d, tid = s.sim.data, s.sim.torso_id
    yaw = []
    while s.tick() and d.time <= 0.8:
        d.xfrc_applied[tid, 5] = torque if d.time >= 0.3 else 0.0
        if d.time >= 0.3:
            yaw.append(np.degrees(np.arctan2(d.xmat[tid][3], d.xmat[tid][0])))
    return float(yaw[-1] - yaw[0])


def test_noslip_removes_the_soft_frictions_creep():
    """MuJoCo's soft friction creeps under a small tangential load: the standing robot turns by degrees under a
    10 N m yaw torque (the friction limit is near 70 N m on two feet). contact.noslip_iterations = 5 holds it to
    hundredths of a degree; that is the model file's setting, which the default leaves untouched."""
    from models.contact import MODEL_NOSLIP, apply_noslip

    creep, held = _yaw_under_torque(10.0, {"contact.noslip_iterations": 0}), _yaw_under_torque(10.0, {})
    assert creep > 1.5 and abs(held) < 0.2, (creep, held)
    spec = mujoco.MjSpec.from_file(str(LOLA_SCENE))
    assert MODEL_NOSLIP == 5 and spec.option.noslip_iterations == MODEL_NOSLIP
    assert not apply_noslip(spec, MODEL_NOSLIP) and spec.option.noslip_iterations == 5
    assert apply_noslip(spec, 0) and spec.option.noslip_iterations == 0
    with pytest.raises(ValueError, match="noslip"):
        apply_noslip(spec, -1)


def test_servo_stiffness_is_untouched_at_the_model_default_and_stiffens_the_commanded_contact():
    """models/servos.py: servo.kp at the model's 2e4 compiles the file as written; a stiffer servo leaves the
    contact's own 327 kN/m per foot alone and raises the stiffness the force control works against (the ground in
    series with the legs) towards it; kv keeps the model's damping ratio; a bad kp is refused."""
    from models.servos import MODEL_KP, MODEL_KV, apply_servos, servo_gains

    spec = mujoco.MjSpec.from_file(str(LOLA_SCENE))
    written = {(a.gainprm[0], -a.biasprm[1], -a.biasprm[2]) for a in spec.actuators}
    assert written == {(MODEL_KP, MODEL_KP, MODEL_KV)}  # the model file's own servos, every joint the same
    assert apply_servos(spec, MODEL_KP) == 0
    assert apply_servos(spec, 8e4) == 12
    assert {(a.gainprm[0], -a.biasprm[1], -a.biasprm[2]) for a in spec.actuators} == {(8e4, 8e4, 220.0)}
    assert servo_gains(5e3)[1] == pytest.approx(MODEL_KV / 2)
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="kp"):
            servo_gains(bad)

    soft, stiff = measure_foot_stiffness(), measure_foot_stiffness(sets={"servo.kp": 1e5})
    assert stiff["k_foot_n_per_m"] == pytest.approx(soft["k_foot_n_per_m"], rel=0.02)
    assert soft["k_commanded_n_per_m"] < 0.5 * soft["k_foot_n_per_m"]
    assert 1.5 * soft["k_commanded_n_per_m"] < stiff["k_commanded_n_per_m"] < stiff["k_foot_n_per_m"]


def _max_torso_yaw_deg(sets: dict, until: float) -> float:
    from app.runner import LolaSession

    s = LolaSession("flat", "ref", sets, duration=until)
    worst = 0.0
    while s.tick():
        w, x, y, z = s.sim.data.qpos[3:7]
        worst = max(worst, abs(math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))))
    assert s.status != "fell"
    return worst


def test_stiff_servos_are_stepped_finely_enough_to_walk_straight(monkeypatch):
    """models/servos.py physics_substeps: MuJoCo's implicitfast takes kp explicitly, so a stiff servo needs a
    shorter physics step. kp 1e5 in one 1 ms step per tick yawed the whole robot ±4-7 deg at every step (its stance
    foot turning on the ground) and walked 37 cm off the plan; in two steps per tick it walks as straight as the
    model's own servos. The control tick stays 1 ms either way."""
    import models.servos as servos
    from models.servos import CONTROL_DT, physics_substeps

    assert [physics_substeps(k) for k in (1e4, 2e4, 5e4, 1e5, 2e5)] == [1, 1, 2, 2, 3]
    spec = mujoco.MjSpec.from_file(str(LOLA_SCENE))
    servos.apply_servos(spec, 1e5)
    assert spec.option.timestep == pytest.approx(CONTROL_DT / 2)
    sim = LolaSim(spec.compile())
    assert (sim.substeps, sim.dt) == (2, pytest.approx(CONTROL_DT))
    t0 = sim.time
    sim.step()
    assert sim.time - t0 == pytest.approx(CONTROL_DT)

    fine = _max_torso_yaw_deg({"servo.kp": 1e5}, 3.0)
    assert fine < 1.0, f"torso yaw {fine:.2f} deg at kp 1e5 in two physics steps per tick"
    monkeypatch.setattr(servos, "physics_substeps", lambda kp, dt=CONTROL_DT: 1)  # the old one step per tick
    coarse = _max_torso_yaw_deg({"servo.kp": 1e5}, 3.0)
    assert coarse > 3.0, f"torso yaw {coarse:.2f} deg at kp 1e5 in one physics step per tick"
