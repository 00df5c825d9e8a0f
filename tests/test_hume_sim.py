"""Hume sim adapter (app/hume_sim.py): the SEA plant with the joint torque controller of Fig. 2, and the sensor
models (mocap rate, delay and dropouts; gyro bias; contact switches). Checked against hand computations: the
stance P-only loop leaves τ/(1 + K_P) at steady state (Fig. 7: ~20 N m at 60 N m), the swing integral removes it,
the ideal mode passes τ exactly. Does not test the controller."""
import mujoco
import numpy as np

from app.hume_runner import build_params
from app.hume_sim import HUME_SCENE, HumeSim
from app import scenarios
from controllers.hume_types import HumeCommand


def make_sim(sets=None, seed=0):
    ps = build_params(scenarios.get("balance"), "new", sets or {})
    m = mujoco.MjModel.from_xml_path(str(HUME_SCENE))
    sim = HumeSim(m, ps.values, seed)
    return sim, ps.values


def lock_knee(sim):
    """Hang the robot in the air and lock the right knee with an equality-free trick: huge joint damping+armature."""
    m = sim.model
    j = m.joint("r_knee").id
    m.dof_armature[m.jnt_dofadr[j]] = 1e4
    m.dof_damping[m.jnt_dofadr[j]] = 1e5
    sim.data.qpos[2] = 3.0
    m.opt.gravity[:] = 0
    mujoco.mj_forward(m, sim.data)


def step_response(sim, tau, stance, seconds=0.5):
    cmd = np.zeros(6)
    cmd[2] = tau
    st = np.ones(6, bool) if stance else np.array([1, 1, 0, 1, 1, 1], bool)
    sim.apply(HumeCommand(cmd, st))
    out = []
    for _ in range(int(seconds / 0.000667)):
        sim.step()
        out.append(sim.tau_spring[2])
    return np.array(out)


def test_stance_knee_p_only_leaves_fig7_error():
    sim, v = make_sim()
    lock_knee(sim)
    tau = step_response(sim, -60.0, stance=True)
    kp = v["joint.kp_stance_knee"]
    assert v["joint.ki_stance_knee"] == 0.0 and v["joint.feedforward"] == 0.0
    # steady state of τ_m = K_P (τ_des - τ_s) against the spring: τ_s = K_P/(1 + K_P) τ_des, within the stiction band
    expect = kp / (1 + kp) * -60.0
    band = v["sea.stiction"] / (1 + kp)
    assert abs(tau[-1] - expect) <= band + 0.5
    assert 15.0 < abs(-60.0 - tau[-1]) < 25.0  # Fig. 7: "around 20 N m of torque tracking error"


def test_swing_integral_removes_the_error():
    sim, v = make_sim()
    lock_knee(sim)
    tau = step_response(sim, -20.0, stance=False, seconds=1.0)
    assert abs(tau[-1] + 20.0) < 0.5


def test_ideal_mode_passes_torques_exactly():
    sim, _ = make_sim({"sea.ideal": 1})
    sim.data.qpos[2] = 3.0
    cmd = np.array([1.0, -2.0, 3.0, -4.0, 5.0, -6.0])
    sim.apply(HumeCommand(cmd, np.ones(6, bool)))
    sim.step()
    np.testing.assert_allclose(sim.data.ctrl[sim.act], cmd)
    np.testing.assert_allclose(sim.read().tau_spring, cmd, atol=5 * 0.1)  # sensor noise 0.1 N m


def test_mocap_rate_delay_and_dropouts():
    sim, v = make_sim({"mocap.dropout": 0.3}, seed=3)
    sim.data.qpos[2] = 3.0
    sim.model.opt.gravity[:] = 0
    mujoco.mj_forward(sim.model, sim.data)
    frames, t_arrive = [], []
    for _ in range(1500):  # 1 s
        s = sim.read()
        if s.mocap is not None:
            frames.append(s.mocap)
            t_arrive.append(s.t)
        sim.step()
    # at most one frame is delivered per tick, so the 480 Hz stream arrives at up to one frame per 0.667 ms
    assert 440 <= len(frames) <= 480
    delays = np.array(t_arrive) - np.array([f.t_measured for f in frames])
    assert delays.min() >= v["mocap.delay_s"] - 1e-9 and delays.max() < v["mocap.delay_s"] + 0.0035
    vis = np.array([f.visible for f in frames])
    assert 0.6 < vis.mean() < 0.75  # 30 % dropouts (+ occasional 4-LED bursts)
    assert np.isnan(frames[0].led_world[~frames[0].visible]).all()


def test_gyro_bias_and_contact_switches():
    sim, v = make_sim({"imu.gyro_noise_deg_s": 0.0}, seed=5)
    sim.data.qpos[2] = 3.0
    mujoco.mj_forward(sim.model, sim.data)
    s = sim.read()
    np.testing.assert_allclose(s.gyro_body, sim.gyro_bias, atol=1e-12)  # at rest the gyro reads its bias
    assert np.all(np.abs(np.degrees(sim.gyro_bias)) < 5 * v["imu.gyro_bias_deg_s"])
    assert not s.contact.any()


def test_hume_bench_times_physics_and_the_adapter_inside_the_loop():
    """Hume's bench: physics (x substeps) < sensors + SEAs + physics < the loop, all timed in the same ticks (no
    time is asserted: speed is the bench's own output)."""
    from app.hume_bench import bench_hume

    r = bench_hume(0.1)
    assert r["physics_substeps"] >= 1
    assert 0 < r["mj_step_us_per_tick"] < r["sim_adapter_us_per_tick"] < r["loop_us_per_tick"]


def test_the_gain_schedule_reads_each_joints_stance_or_swing_gains():
    """SeaTorqueController.gains: per joint, the registry's joint.{kp,ki}_{stance|swing}_{class} for its stance
    flag (Sec. IV-A), as Python floats (the sim adapter's per-substep form)."""
    from controllers.hume_joint_control import CLASS_OF_JOINT, JOINT_CLASSES, SeaTorqueController

    p = build_params(scenarios.get("balance"), "new", {}).values
    ctrl = SeaTorqueController(p)
    for stance in (np.ones(6, bool), np.array([True] * 3 + [False] * 3), np.array([False] * 3 + [True] * 3)):
        kp_f, ki_f = ctrl.gains(stance)
        modes = ["stance" if st else "swing" for st in stance.tolist()]
        assert kp_f == [p[f"joint.kp_{m}_{JOINT_CLASSES[c]}"] for m, c in zip(modes, CLASS_OF_JOINT)]
        assert ki_f == [p[f"joint.ki_{m}_{JOINT_CLASSES[c]}"] for m, c in zip(modes, CLASS_OF_JOINT)]
        assert all(type(x) is float for x in kp_f + ki_f)
