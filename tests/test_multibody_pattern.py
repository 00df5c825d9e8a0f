"""The multi-body correction of the walking pattern (controllers/walking_pattern.py, module docstring; Kajita et
al. 2003, section IV): the multi-body ZMP of a planned motion, checked against an independent computation, and
the correction that brings it onto the ZMP reference."""
import numpy as np
import pinocchio as pin
import pytest

from controllers.lola_kinematics import LolaKinematics
from controllers.walking_pattern import PARAMS, correct_multibody, plan_walk
from models import LOLA_ROBOT

DT, IK_GAIN = 0.001, 100.0


@pytest.fixture(scope="module")
def setup():
    kin = LolaKinematics(str(LOLA_ROBOT))
    p = {q.name: q.default for q in PARAMS}
    p["pattern.n_steps"] = 3
    return kin, p, plan_walk(p, kin.mass, DT)


def _start(kin, pat):
    q0 = kin.full_q(np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2, float), (0.0, 0.0, 1.0))
    return kin.solve_pose(q0, pat.com[0], pat.foot_pos[0], iters=60)


def _mb_zmp(kin, pat):
    return kin.planned_zmp(_start(kin, pat), pat.com, pat.com_vel, pat.foot_pos, pat.foot_vel, DT, IK_GAIN)


def test_planned_zmp_agrees_with_inverse_dynamics(setup) -> None:
    """Independent route: the IK's q, q̇, q̈ (central differences) through RNEA give the wrench the ground must
    apply at the floating base; moved to the world origin, its ZMP on z = 0 is p = (−n_y, n_x) / f_z.
    `planned_zmp` instead differentiates the centroidal momentum. A standing robot's ZMP is its CoM."""
    kin, p, pat = setup
    zmp = _mb_zmp(kin, pat)
    m, d = kin.model, kin.model.createData()
    R, zero = np.repeat(np.eye(3)[None], 2, axis=0), np.zeros((2, 3))
    q, qs, vs = _start(kin, pat), [], []
    for k in range(pat.n):
        q, v = kin.ik_step(q, pat.com[k], pat.com_vel[k], pat.foot_pos[k], pat.foot_vel[k], R, zero, DT, IK_GAIN)
        qs.append(q)
        vs.append(v)
    ks = np.arange(1000, pat.n - 1000, 7)  # steps and the stop, every 7 ms
    worst = 0.0
    for k in ks:
        a = (vs[k + 1] - vs[k - 1]) / (2 * DT)
        tau = pin.rnea(m, d, qs[k], vs[k], a)
        pin.forwardKinematics(m, d, qs[k])
        f = d.oMi[1].act(pin.Force(tau[:6]))  # base joint frame -> world, about the world origin
        ref = np.array([-f.angular[1], f.angular[0]]) / f.linear[2]
        worst = max(worst, float(np.abs(ref - zmp[k]).max()))
    assert worst < 1e-3, worst
    # before the first step the legs hardly move: the multi-body ZMP is the cart-table one, the reference
    np.testing.assert_allclose(zmp[100], pat.zmp[100], atol=1e-3)


def test_the_correction_brings_the_multibody_zmp_onto_the_reference(setup) -> None:
    kin, p, pat = setup
    err0 = np.abs(pat.zmp - _mb_zmp(kin, pat)).max(axis=0)
    assert err0[0] > 0.05  # the plain cart-table CoM: the legs' momentum moves the ZMP by > 5 cm (x)
    out = pat
    for _ in range(2):
        out = correct_multibody(out, _mb_zmp(kin, out), p["pattern.z_com"])
    err2 = np.abs(out.zmp - _mb_zmp(kin, out)).max(axis=0)
    assert err2.max() < 2e-3, err2
    # the reference, the footsteps and the CoM height stay; the CoM moves by about a centimetre
    assert out.zmp is pat.zmp and out.foot_pos is pat.foot_pos
    np.testing.assert_array_equal(out.com[:, 2], pat.com[:, 2])
    assert 1e-3 < np.abs(out.com[:, :2] - pat.com[:, :2]).max() < 0.03
    # Λ_id follows the corrected CoM: F_id = m (c̈ + g)
    F, _ = out.ideal_wrench(3000)
    np.testing.assert_allclose(F[:2], kin.mass * out.com_acc[3000, :2])


def test_correct_multibody_rejects_a_non_finite_zmp(setup) -> None:
    _, p, pat = setup
    bad = pat.zmp.copy()
    bad[10, 0] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        correct_multibody(pat, bad, p["pattern.z_com"])


def test_plans_are_cached_per_pattern_parameters_and_read_only() -> None:
    """LolaController._plan_pattern: the same pattern parameters give the same (shared, read-only) pattern and
    its residual record; another pattern value plans anew, another gain does not; multibody_iters 0 is the
    plain cart-table plan."""
    from controllers.lola import LolaController, lola_param_decls
    from controllers.params import ParamSet

    def ctl(**sets):
        ps = ParamSet.from_decls(lola_param_decls())
        ps.set("pattern.n_steps", 2)
        for k, v in sets.items():
            ps.set(k.replace("__", "."), v)
        return LolaController(str(LOLA_ROBOT), ps)

    a, b = ctl(), ctl(balance__kp_x=2000.0)
    assert a.pattern is b.pattern and len(a.plan_zmp_error) == 2 and a.plan_zmp_error[0] > 0.05
    assert not a.pattern.com.flags.writeable
    with pytest.raises(ValueError):
        a.pattern.com[0, 0] = 1.0
    c = ctl(pattern__h_step=0.06)
    assert c.pattern is not a.pattern
    plain = ctl(pattern__multibody_iters=0)
    assert plain.plan_zmp_error == [] and not np.array_equal(plain.pattern.com, a.pattern.com)
    np.testing.assert_array_equal(plain.pattern.zmp, a.pattern.zmp)
