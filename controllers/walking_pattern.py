"""Ideal walking pattern for flat ground: footsteps, CoM, feet and the ideal ground reaction wrench Λ_id.

Sygulla & Rixen (2020) take the pattern as given ("Control structure", module 1 in Fig. 3) and do not say
how it is made. Our choice, documented here: ZMP preview control on the cart-table model (Kajita et al.,
ICRA 2003), with the integral-action preview controller of Katayama et al. It is the standard sound generator
for a constant-height CoM, it handles start and stop by the ZMP reference alone, and it is computed once for
the whole plan, so a control tick only indexes arrays. The pattern always plans for flat ground (the paper's
validation setup: the vision system is off).

Gait (paper "Validation setup"): T_step = 0.8 s, h_step = 0.07 m, d_step = 0.4 m ("half the distance the swing
foot travels"), v = d_step / T_step = 0.5 m/s. The first step is a half step, the last one closes the feet.
Choices the paper leaves open: double support 20 % of T_step, the swing height profile (quintic rise, flat top,
quintic descent of 35 % of single support each, which gives ~0.6 m/s foot speed 4 cm above ground, the impact
speed of the paper's Fig. 6 experiment), a 1.0 s start and a 1.0 s stop.
The swing foot's horizontal travel (a quintic) completes at `pattern.swing_x_frac` = 0.8 of single support,
when the descent is at 4.4 cm; the rest of the descent is vertical. Why: the pattern is terrain-blind, so the
swing foot meets an undetected step-up early, while still descending, and from then on its x/y stay
position-controlled on a foot that friction holds in place. With the travel spread over all of single support
(`swing_x_frac` = 1, our earlier choice) the foot still had 10 % of its 0.8 m travel to go at 6 cm and 5 % at
4 cm: on step_down's 6 cm board it landed 4.7 cm further back than at 0.8 (measured with MuJoCo's noslip
solver, the model's friction; with the creeping soft friction of up to b008e5b 8.8 cm short of its footprint,
its heel pads off the board's rear edge: a toe-only partial foothold the experiment did not ask for, the foot
then pitched 17 deg toe-up), and the remaining travel was forced through the legs as an internal force.
At 0.8 the planned foot is 1.3 mm short at 6 cm. The cost: peak horizontal foot speed 2.9 m/s instead of 2.3 m/s (more
swing-leg momentum, which the multi-body correction below plans for). The single-support ZMP stays at the
stance TCP by default; `pattern.zmp_shift` = a rolls it from a behind to a ahead of the TCP (heel to toe), which
shortens the double support's ZMP transfer from d_step to d_step − 2a. Measured with `footlab reproduce --vary pattern.zmp_shift=0:0.05:6` (162 runs): the
same 3 of 15 claims pass at every a; the step_down and toe_only comparisons change sign from one a to the next,
and at 0.05 new drifts 28 cm sideways on step_down (its right foot misses the board). So the default stays 0,
and the option is there to test a claim's robustness to this choice.

Λ_id is the cart-table wrench: F_id = m (c̈ + g), T_id = (p_zmp − c) × F_id about the CoM.

Multi-body correction (`pattern.multibody_iters`, our choice; LOLA's own generator is multi-body, Buschmann
2010). The cart-table CoM ignores the legs' angular momentum. Executed by the IK on our model, the plain plan's
multi-body ZMP (`LolaKinematics.planned_zmp`) runs up to 6.6 cm ahead of the stance TCP early in single support
and 7.1 cm behind it late (L̇_y −38 .. +42 N m), and 0.4-1.2 cm outward (L̇_x up to 7 N m): a disturbance of the
planned size at every step, which balance control (1) had to absorb as torso pitch and roll. `correct_multibody`
is the second stage of Kajita et al.'s two-stage preview control (ICRA 2003, section IV): the same preview
controller, driven by the ZMP error p_ref − p_mb, gives a CoM correction Δc; c ← c + Δc, repeated. The ZMP
reference and the footsteps stay as they were, and Λ_id keeps its formula: with the corrected CoM the
multi-body ZMP is p_ref, so (p_ref − c) × F_id is the L̇ the motion needs. Measured on the default walk:
max |p_ref − p_mb| 7.2 cm (x) / 1.2 cm (y) plain, 6.5 / 0.9 mm after one pass, 0.7 / 0.2 mm after two
(the default; a pass costs ~0.7 s, cached per pattern).
An earlier attempt added L̇ of the closed-loop IK online; contaminated by the force-control modifications it
made the robot fall within two steps. The correction here is computed once, from the unmodified plan.
"""
from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from controllers.params import Param

GRAVITY = 9.81
PREVIEW_HORIZON_S = 2.5  # preview horizon: at 1.6 s the last gain was still 1 % of the first (3.8 mm ZMP error)

SECTION = "Walking pattern (ideal, flat ground)"
PARAMS = [
    Param("pattern.T_step", 0.8, 0.6, 1.2, "s", "T_step", "Validation setup", SECTION, "step time"),
    Param("pattern.d_step", 0.4, 0.0, 0.45, "m", "d_step", "Validation setup", SECTION,
          "step length, half the swing foot's travel"),
    Param("pattern.h_step", 0.07, 0.03, 0.10, "m", "h_step", "Validation setup", SECTION, "swing height"),
    Param("pattern.ds_frac", 0.2, 0.1, 0.4, "1", "", "our choice", SECTION, "double-support share of T_step"),
    Param("pattern.fall_frac", 0.35, 0.1, 0.5, "1", "", "our choice", SECTION,
          "share of single support for the swing descent (sets the impact speed)"),
    Param("pattern.swing_x_frac", 0.8, 0.5, 1.0, "1", "", "our choice", SECTION,
          "share of single support in which the swing foot's horizontal travel completes; the rest of the "
          "descent is vertical, onto the planned footprint (module docstring); 1: travel over all of it"),
    Param("pattern.z_com", 0.92, 0.88, 0.95, "m", "z_c", "cart-table", SECTION, "planned CoM height"),
    Param("pattern.step_width", 0.18, 0.16, 0.24, "m", "", "our choice", SECTION, "lateral foot distance"),
    Param("pattern.zmp_shift", 0.0, 0.0, 0.08, "m", "", "our choice", SECTION,
          "single-support ZMP rolls from this far behind the stance TCP to this far ahead of it (heel to toe); "
          "0: it stays at the TCP"),
    Param("pattern.n_steps", 20, 1, 400, "1", "", "our choice", SECTION, "walking steps before the closing step",
          kind="int"),
    Param("pattern.t_start", 1.0, 0.6, 3.0, "s", "", "our choice", SECTION, "standing time before the first step"),
    Param("pattern.t_stop", 1.0, 0.5, 3.0, "s", "", "our choice", SECTION, "standing time after the last step"),
    Param("pattern.multibody_iters", 2, 0, 4, "1", "", "our choice (Kajita et al. 2003)", SECTION,
          "passes of the multi-body ZMP correction of the planned CoM (module docstring); 0: the plain "
          "cart-table CoM", kind="int"),
    Param("pattern.hold_for_contact", 0.0, 0.0, 1.0, "1", "", "our choice (not in the paper)", SECTION,
          "on: the plan's clock stops in double support while the leading foot has no pad closed (a late "
          "contact), at most hold_max per double support; off: the paper's time-based plan", kind="bool"),
    Param("pattern.hold_max", 0.4, 0.0, 1.0, "s", "", "our choice (not in the paper)", SECTION,
          "longest stop of the plan's clock in one double support (with hold_for_contact)"),
]


def _quintic(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Smooth step 0 -> 1 with zero velocity and acceleration at both ends; returns (value, d/ds)."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


def solve_dare(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, rtol: float = 1e-13,
               max_iter: int = 100) -> np.ndarray:
    """Stabilising solution P of the discrete algebraic Riccati equation, by the structured doubling algorithm.

    P = AᵀPA − AᵀPB (R + BᵀPB)⁻¹ BᵀPA + Q, shapes A (n, n), B (n, m), Q (n, n), R (m, m). The doubling
    iteration (Chu, Fan, Lin & Wang 2004) is A ← A W⁻¹ A, G ← G + A W⁻¹ G Aᵀ, H ← H + Aᵀ H W⁻¹ A with
    W = I + G H, from A, G = B R⁻¹ Bᵀ, H = Q; H converges quadratically to P. numpy only (the control core does
    not depend on scipy); tests/test_walking_pattern.py checks it against scipy.linalg.solve_discrete_are.

    Raises:
        np.linalg.LinAlgError: no convergence in max_iter doublings, or divergence (not stabilisable).
    """
    n = A.shape[0]
    Ak, Gk, Hk, eye = A.copy(), B @ np.linalg.solve(R, B.T), Q.copy(), np.eye(n)
    with np.errstate(over="ignore", invalid="ignore"):  # divergence is detected below, not warned about
        for _ in range(max_iter):
            W = eye + Gk @ Hk
            WiA, WiG = np.linalg.solve(W, Ak), np.linalg.solve(W, Gk)
            H_next = Hk + Ak.T @ Hk @ WiA
            if not np.isfinite(H_next).all():  # an unstable mode the input cannot reach grows without bound
                break
            Gk = Gk + Ak @ WiG @ Ak.T
            Ak = Ak @ WiA
            if np.linalg.norm(H_next - Hk) <= rtol * np.linalg.norm(H_next):
                P = (H_next + H_next.T) / 2
                K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
                if np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0:  # the stabilising solution
                    return P
                break
            Hk = H_next
    raise np.linalg.LinAlgError("DARE: the doubling iteration did not converge (is (A, B) stabilisable?)")


def preview_gains(z_c: float, dt: float, horizon_s: float, q_e: float = 1.0, r: float = 1e-6):
    """Katayama/Kajita preview-control gains for the cart-table model.

    Returns (A, B, C, K_i, K_x, G_d) where u = -K_i Σe - K_x x - Σ_{j>=0} G_d[j] p_ref[k+1+j], x = [c, ċ, c̈]:
    G_d[0] = G_p(1) = -K_i and G_d[j] = G_p(j+1), j >= 1, in Kajita's (2003) numbering. The first version
    returned G_p(2), G_p(3), ... and applied them from p_ref[k+1] on: the preview ran one sample early and
    lacked its G_p(1) term, so the planned CoM was the right one delayed by one tick and its ZMP tracked the
    reference to 7.2 mm instead of 3.8 (found in review against a Riccati solution of the augmented system).
    """
    A = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([[dt**3 / 6], [dt**2 / 2], [dt]])
    C = np.array([[1.0, 0.0, -z_c / GRAVITY]])
    Aa = np.block([[np.eye(1), C @ A], [np.zeros((3, 1)), A]])
    Ba = np.vstack([C @ B, B])
    Q = np.diag([q_e, 0.0, 0.0, 0.0])
    P = solve_dare(Aa, Ba, Q, np.array([[r]]))
    S = r + (Ba.T @ P @ Ba).item()
    K = (Ba.T @ P @ Aa) / S
    Ac = Aa - Ba @ K
    n = int(round(horizon_s / dt))
    G = np.zeros(n)
    G[0] = -K[0, 0]  # G_p(1) = -K_i
    X = -Ac.T @ P @ np.array([[1.0], [0.0], [0.0], [0.0]])  # X(1)
    for j in range(1, n):
        G[j] = (Ba.T @ X).item() / S  # G_p(j+1) = B^T X(j) / S
        X = Ac.T @ X
    return A, B, C, K[0, 0], K[0, 1:], G


@dataclass
class WalkingPattern:
    """The sampled ideal pattern, index k = round(t / dt). Feet: 0 left, 1 right; world frame, flat ground z = 0.

    Attributes (n samples):
        com, com_vel, com_acc: (n, 3) planned CoM [m, m/s, m/s²].
        zmp: (n, 2) planned ZMP [m].
        foot_pos, foot_vel: (n, 2, 3) planned TCP positions/velocities [m, m/s].
        contact: (n, 2) bool, foot planned on the ground.
        rho: (n, 2) planned relative loads, sum 1.
        ds: (n,) bool, planned double support; swing: (n,) int, swinging foot or -1.
        step: (n,) int, index of the step the sample belongs to (-1 before the first).
        footsteps: (m, 3) planned touchdown points, with the foot index in column 3 of `footstep_foot`.
        mass: total mass [kg]; Λ_id follows from `ideal_wrench`.
        since_touchdown, to_liftoff: (n, 2) planned contact clocks [s] (inf where none).
        since_liftoff: (n, 2) time since the planned lift-off while the foot is planned in the air [s] (inf in
            planned contact and before the foot's first lift-off).
    """

    dt: float
    mass: float
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    foot_pos: np.ndarray
    foot_vel: np.ndarray
    contact: np.ndarray
    rho: np.ndarray
    ds: np.ndarray
    swing: np.ndarray
    swing_s: np.ndarray
    step: np.ndarray
    footsteps: np.ndarray
    footstep_foot: np.ndarray
    t_end_walk: float
    since_touchdown: np.ndarray
    to_liftoff: np.ndarray
    since_liftoff: np.ndarray

    @property
    def n(self) -> int:
        return len(self.com)

    @property
    def duration(self) -> float:
        return self.n * self.dt

    def index(self, t: float) -> int:
        return min(max(int(round(t / self.dt)), 0), self.n - 1)

    def touchdowns(self) -> np.ndarray:
        """(m, 2) [t, foot] of the planned touchdowns (a foot's planned contact switching on), in time order;
        row j is planned step j (`footsteps[j]`). Computed on the first call; read-only."""
        cache = self.__dict__.get("_touchdown_cache")
        if cache is None:
            c = np.asarray(self.contact, dtype=int)
            k, f = np.nonzero(np.diff(c, axis=0) > 0)
            order = np.argsort(k, kind="stable")
            cache = self._touchdown_cache = np.column_stack([(k[order] + 1) * self.dt, f[order]]).astype(float)
            cache.flags.writeable = False
        return cache

    def ideal_wrench(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """Λ_id = [F_id, T_id]: total ground reaction force [N] and its torque about the CoM [N m], world frame.

        Sampled from all samples' wrenches, computed on the first call (the same element-wise operations as
        one sample at a time). Returns read-only views: copy before modifying."""
        cache = self.__dict__.get("_wrench_cache")
        if cache is None:
            cache = self._wrench_cache = self._ideal_wrenches()
        return cache[0][k], cache[1][k]

    def _ideal_wrenches(self) -> tuple[np.ndarray, np.ndarray]:
        """(F_id, T_id) for every sample, (n, 3) each: F_id = m (c̈ + g), T_id = (p_zmp − c) × F_id."""
        F = self.mass * (self.com_acc + np.array([0.0, 0.0, GRAVITY]))
        p = np.zeros((self.n, 3))
        p[:, :2] = self.zmp
        r = p - self.com
        T = np.stack([r[:, 1] * F[:, 2] - r[:, 2] * F[:, 1], r[:, 2] * F[:, 0] - r[:, 0] * F[:, 2],
                      r[:, 0] * F[:, 1] - r[:, 1] * F[:, 0]], axis=1)
        F.flags.writeable = T.flags.writeable = False
        return F, T


def plan_walk(p: dict, mass: float, dt: float = 0.001, x0: float = 0.0) -> WalkingPattern:
    """Plan `pattern.n_steps` steps straight ahead plus a closing step (see module docstring)."""
    T_step, d, h = p["pattern.T_step"], p["pattern.d_step"], p["pattern.h_step"]
    T_ds = p["pattern.ds_frac"] * T_step
    T_ss = T_step - T_ds
    n_steps = int(p["pattern.n_steps"])
    t_start, t_stop, z_c = p["pattern.t_start"], p["pattern.t_stop"], p["pattern.z_com"]
    half_w = 0.5 * p["pattern.step_width"]
    t_end_walk = t_start + (n_steps + 1) * T_step
    n = int(round((t_end_walk + t_stop) / dt))
    t = np.arange(n) * dt

    feet = np.zeros((n, 2, 3))
    feet[:, 0, 1], feet[:, 1, 1] = half_w, -half_w
    feet[:, :, 0] = x0
    foot_vel = np.zeros((n, 2, 3))
    contact = np.ones((n, 2), bool)
    ds = np.ones(n, bool)
    swing = -np.ones(n, int)
    swing_s = np.zeros(n)
    step = -np.ones(n, int)
    zmp = np.zeros((n, 2))
    zmp[:, 0] = x0
    pos = np.array([[x0, half_w], [x0, -half_w]])  # current xy of each foot
    mid = pos.mean(axis=0)
    # Single-support ZMP offsets along x from the stance TCP: heel (-a) to toe (+a) on walking steps, none on the
    # closing step (its swing foot lands beside the stance foot).
    a = p["pattern.zmp_shift"]
    a_ss = [a if i < n_steps else 0.0 for i in range(n_steps + 1)]
    # Start: ZMP from the midpoint to the first stance foot (left) over the last 0.5 s of the start phase.
    k_s = t < t_start
    s, _ = _quintic((t[k_s] - (t_start - 0.5)) / 0.5)
    first = pos[0] - np.array([a_ss[0], 0.0])
    zmp[k_s] = mid + s[:, None] * (first - mid)
    footsteps, footstep_foot = [], []
    n_step, n_ss = int(round(T_step / dt)), int(round(T_ss / dt))
    xf = p["pattern.swing_x_frac"]  # share of single support of the swing foot's horizontal travel
    k_start = int(round(t_start / dt))
    for i in range(n_steps + 1):
        sw = 1 if i % 2 == 0 else 0
        st = 1 - sw
        start = pos[sw].copy()
        target = np.array([x0 + (i + 1) * d if i < n_steps else pos[st, 0], pos[sw, 1]])
        k0 = k_start + i * n_step
        k_ss = slice(k0, k0 + n_ss)
        s = np.arange(n_ss) / n_ss
        sx, dsx = _quintic(s / xf)
        dsx = dsx / xf
        f = p["pattern.fall_frac"]
        zr, dzr = _quintic(s / f)
        zf, dzf = _quintic((s - (1 - f)) / f)
        feet[k_ss, sw, :2] = start + sx[:, None] * (target - start)
        feet[k_ss, sw, 2] = h * (zr - zf)
        foot_vel[k_ss, sw, :2] = (dsx / T_ss)[:, None] * (target - start)
        foot_vel[k_ss, sw, 2] = h * (dzr / f - dzf / f) / T_ss
        contact[k_ss, sw] = False
        ds[k_ss] = False
        swing[k_ss] = sw
        swing_s[k_ss] = s
        step[k0:] = i
        zmp[k_ss] = pos[st]
        zmp[k_ss, 0] += a_ss[i] * (2.0 * s - 1.0)  # heel to toe, linear in time
        feet[k0 + n_ss:, sw, :2] = target
        pos[sw] = target
        footsteps.append([target[0], target[1], 0.0])
        footstep_foot.append(sw)
        k_ds = slice(k0 + n_ss, k0 + n_step)
        s_ds, _ = _quintic(np.arange(n_step - n_ss) / (n_step - n_ss))
        goal = pos[sw] - np.array([a_ss[i + 1], 0.0]) if i < n_steps else pos.mean(axis=0)
        src = pos[st] + np.array([a_ss[i], 0.0])
        zmp[k_ds] = src + s_ds[:, None] * (goal - src)
    k_end = k_start + (n_steps + 1) * n_step
    zmp[k_end:] = pos.mean(axis=0)

    # Planned relative loads: the ZMP's projection onto the foot-to-foot line (sum 1); 0/1 in single support.
    rho = np.zeros((n, 2))
    seg = feet[:, 1, :2] - feet[:, 0, :2]
    lam = np.einsum("ij,ij->i", zmp - feet[:, 0, :2], seg) / np.einsum("ij,ij->i", seg, seg)
    rho[:, 1] = np.clip(lam, 0.0, 1.0)
    rho[:, 0] = 1.0 - rho[:, 1]
    rho[~contact[:, 0]] = [0.0, 1.0]
    rho[~contact[:, 1]] = [1.0, 0.0]

    com, com_vel, com_acc = _preview_com(zmp, z_c, dt, PREVIEW_HORIZON_S)
    since_td, to_lo, since_lo = _contact_clocks(contact, dt)
    return WalkingPattern(dt, mass, com, com_vel, com_acc, zmp, feet, foot_vel, contact, rho, ds, swing, swing_s,
                          step, np.array(footsteps), np.array(footstep_foot), t_end_walk, since_td, to_lo, since_lo)


def correct_multibody(pattern: WalkingPattern, zmp_mb: np.ndarray, z_c: float,
                      horizon: float = PREVIEW_HORIZON_S) -> WalkingPattern:
    """One pass of the multi-body correction (module docstring): the pattern with its CoM moved by the
    cart-table preview response Δc to the ZMP error e = p_ref − p_mb, where zmp_mb (n, 2) is the multi-body ZMP
    of the pattern's motion. By linearity of the cart-table model, Δc's own cart-table ZMP is e, so the new
    motion's multi-body ZMP is p_mb + e = p_ref to first order (the legs' momentum changes little with Δc)."""
    err = np.asarray(pattern.zmp) - np.asarray(zmp_mb)
    if err.shape != pattern.zmp.shape or not np.all(np.isfinite(err)):
        raise ValueError(f"multi-body ZMP of shape {np.shape(zmp_mb)} with non-finite values or the wrong shape")
    dc, dv, da = _preview_com(err, z_c, pattern.dt, horizon)
    com, com_vel, com_acc = pattern.com.copy(), pattern.com_vel.copy(), pattern.com_acc.copy()
    com[:, :2] += dc[:, :2]
    com_vel[:, :2] += dv[:, :2]
    com_acc[:, :2] += da[:, :2]
    # a new instance of the fields only: its Λ_id (`ideal_wrench`'s cache) follows from the new CoM
    return replace(pattern, com=com, com_vel=com_vel, com_acc=com_acc)


def _contact_clocks(contact: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per sample and foot: time since the planned touchdown and time to the planned lift-off (in planned
    contact), and time since the planned lift-off (in the air), in [s] (inf where there is none), for the
    blending factors b_f."""
    n = len(contact)
    since = np.full((n, 2), np.inf)
    to_lo = np.full((n, 2), np.inf)
    since_lo = np.full((n, 2), np.inf)
    for f in range(2):
        c = contact[:, f]
        last = None
        lift = None
        for k in range(n):
            if c[k] and (k == 0 or not c[k - 1]) and k > 0:
                last = k
            if c[k] and last is not None:
                since[k, f] = (k - last) * dt
            if not c[k] and k > 0 and c[k - 1]:
                lift = k
            if not c[k] and lift is not None:
                since_lo[k, f] = (k - lift) * dt
        nxt = None
        for k in range(n - 1, -1, -1):
            if c[k] and k + 1 < n and not c[k + 1]:
                nxt = k + 1
            if c[k] and nxt is not None:
                to_lo[k, f] = (nxt - k) * dt
    return since, to_lo, since_lo


def _preview_com(zmp: np.ndarray, z_c: float, dt: float, horizon: float):
    """Run the preview controller over the whole ZMP reference; returns CoM pos/vel/acc (n, 3)."""
    A, B, C, Ki, Kx, G = preview_gains(z_c, dt, horizon)
    n = len(zmp)
    nG = len(G)
    # Settle the preview: run it over `nG` extra samples of standing before t = 0, then drop them,
    # so that the plan's own start does not see a step in the initial state.
    zmp = np.vstack([np.repeat(zmp[:1], nG, axis=0), zmp])
    n_pre, n = nG, n + nG
    ref = np.vstack([zmp, np.repeat(zmp[-1:], nG, axis=0)])
    # preview[k] = Σ_j G[j] ref[k + 1 + j]
    preview = np.stack([np.correlate(ref[1:, a], G, mode="valid")[:n] for a in range(2)], axis=1)
    x = np.zeros((3, 2))
    x[0] = zmp[0]
    err = np.zeros(2)
    out = np.zeros((n, 3, 2))
    Ab, Bb, Cb = A, B[:, 0], C[0]
    for k in range(n):
        out[k] = x
        err += Cb @ x - zmp[k]
        u = -Ki * err - Kx @ x - preview[k]
        x = Ab @ x + np.outer(Bb, u)
    out = out[n_pre:]
    n -= n_pre
    com = np.zeros((n, 3))
    com_vel = np.zeros((n, 3))
    com_acc = np.zeros((n, 3))
    com[:, :2], com_vel[:, :2], com_acc[:, :2] = out[:, 0], out[:, 1], out[:, 2]
    com[:, 2] = z_c
    return com, com_vel, com_acc
