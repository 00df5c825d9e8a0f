"""Whole-Body Operational Space Control for a point-foot biped: Appendix A of Kim et al. (2016).

Notation of the paper: A inertia, b + g = `nle`, U = [0 I] (26), J_s support Jacobian (3 rows per foot in
contact), F_r reaction forces ON THE ENVIRONMENT (28), Λ_s, J̄_s (30), N_s (31)-(33), the contact-consistent task
Jacobian J*_task = J_task \\overline{U N_s} (34), task forces (35)-(36), the internal-force projector L* (38) and
the internal-force torques (42)-(43) with W_int of (6)-(9).

Derivations checked against the paper's purpose (see tests/test_hume_wbosc.py):
- Φ* ≜ U N_s A^-1 (U N_s)^T. With N_s A^-1 = A^-1 N_s^T and N_s N_s = N_s it is the actuated block of
  P ≜ N_s A^-1 = A^-1 - J̄_s Λ_s^-1 J̄_s^T. In dual support Φ* has rank 5 (the rigid rotation about the line through
  both point feet is not reached by any joint torque) so every inverse of Φ* is a pseudo-inverse, and
  L* = I - Φ* Φ*^+ (38) is the orthogonal projector onto the internal-force torques.
- μ*_task + p*_task = Λ*_task (J_task (P (b+g) + J̄_s J̇_s q̇) - J̇_task q̇), from (31) solved for the task acceleration.
- (42) as printed writes F_int,{t} = W_int J̄_s^T J*_task^T F_task: J̄_s^T is (k x n_dofs) and J*^T F_task is an
  actuated-torque vector, so a U^T is missing. We use F_int,{t} = W_int J̄_s^T U^T J*_task^T F_task, which is what
  substituting (40) into the second row of (30) gives. μ*_i + p*_i = W_int (J̄_s^T (b+g) - Λ_s J̇_s q̇).
- W_int (9): Δ_t = (I, -I) gives x̂·(f_R - f_L), twice the tension of a pair of opposite forces ±t x̂. Sec. VI-B
  sizes "a 100 N internal force" as the 100 N horizontal force at EACH foot, so we use Δ_t = ½ (I, -I): F_int
  is the outward push of each foot (positive = feet pushing the terrain apart). The scale cancels in the
  error-to-command ratio. (8)'s ŷ is not unit length when x̂ has a z component; only S_t's row x̂ is used.

See also: controllers/hume_internal_force.py (feedback (4)-(5), transitions (1)-(2)), controllers/hume.py.
"""
from __future__ import annotations

import math
from typing import NamedTuple, Sequence

import numpy as np

from controllers import linalg as la
from controllers.hume_model import HumeModel
from controllers.params import Param

NA = 6  # actuated joints
SECTION = "WBOSC (App. A, Table I)"
PINV_RTOL = 1e-9  # relative eigenvalue threshold of the pseudo-inverses of Φ* and Λ*^-1


class ConstrainedDynamics(NamedTuple):
    """Terms of (29)-(33) for one contact set. Shapes for k = 3 x (feet in contact)."""

    feet: tuple[int, ...]
    Js: np.ndarray  # (k, n) support Jacobian
    Jdqd_s: np.ndarray  # (k,) J̇_s q̇
    Lambda_s: np.ndarray  # (k, k) Λ_s = (J_s A^-1 J_s^T)^-1
    Jbar_s: np.ndarray  # (n, k) J̄_s = A^-1 J_s^T Λ_s
    P: np.ndarray  # (n, n) N_s A^-1 = A^-1 N_s^T, N_s = I - J̄_s J_s (33); N_s itself is never needed
    Phi: np.ndarray  # (6, 6) Φ* = U N_s A^-1 N_s^T U^T
    Phi_pinv: np.ndarray  # (6, 6)
    L_star: np.ndarray  # (6, 6) L* = I - U N_s \bar{U N_s} (38)


def psd_pinv(S: np.ndarray, rtol: float = PINV_RTOL) -> tuple[np.ndarray, np.ndarray]:
    """Pseudo-inverse of a symmetric positive semi-definite matrix, and the projector onto its null space."""
    w, V = np.linalg.eigh(S)
    keep = w > rtol * max(float(w[-1]), 1e-300)
    Vk = V[:, keep]
    pinv = (Vk / w[keep]) @ Vk.T
    Vn = V[:, ~keep]
    return pinv, Vn @ Vn.T


def internal_null_vector(hm: HumeModel, feet: tuple[int, ...]) -> np.ndarray | None:
    """Unit vector spanning null(Φ*) in dual support, else None.

    Φ* τ = 0 iff U^T τ = J_s^T λ for some λ (null(N_s A^-1) = range(J_s^T)), i.e. τ = J_s,act^T λ with a λ that
    exerts no net wrench on the base: for two point feet the opposite pair λ = (x̂, -x̂) along the foot-to-foot line.
    """
    if len(feet) != 2:
        return None
    d = hm.p_foot[feet[0]] - hm.p_foot[feet[1]]
    x_hat = d / math.sqrt(d.dot(d))  # = np.linalg.norm, which is sqrt(x.dot(x)) for a real vector
    n = hm.J_foot[feet[0]][:, 6:].T @ x_hat - hm.J_foot[feet[1]][:, 6:].T @ x_hat
    return n / math.sqrt(n.dot(n))


def constrained_dynamics(hm: HumeModel, feet: Sequence[int]) -> ConstrainedDynamics:
    """(29)-(33) and L* (38) for the feet in contact (indices 0 = right, 1 = left)."""
    feet = tuple(feet)
    Ainv = hm.Ainv
    if len(feet) == 1:
        Js, Jdqd = hm.J_foot[feet[0]], hm.Jdqd_foot[feet[0]]
    else:  # fancy indexing copies the rows in `feet` order (cheaper than np.vstack of the pieces)
        Js, Jdqd = hm.J_foot[list(feet)].reshape(-1, hm.J_foot.shape[2]), hm.Jdqd_foot[list(feet)].reshape(-1)
    AiJt = Ainv @ Js.T  # (n, k)
    Lambda = la.inv(Js @ AiJt)  # (30)
    Jbar = AiJt @ Lambda  # (30)
    P = Ainv - Jbar @ AiJt.T  # N_s A^-1 (symmetric)
    Phi = P[6:, 6:]
    n = internal_null_vector(hm, feet)
    if n is None:  # single support: Φ* is invertible, no internal forces
        Phi_pinv = la.inv(Phi)
        L_star = np.zeros((NA, NA))
    else:  # Φ*^+ = (Φ* + n n^T)^-1 - n n^T for the unit null vector n
        nn = n[:, None] * n[None, :]  # np.outer(n, n), without its wrapper
        Phi_pinv = la.inv(Phi + nn) - nn
        L_star = nn  # (38): I - Φ* Φ*^+
    return ConstrainedDynamics(feet, Js, Jdqd, Lambda, Jbar, P, Phi, Phi_pinv, L_star)


def reaction_forces(cd: ConstrainedDynamics, hm: HumeModel, tau: np.ndarray) -> np.ndarray:
    """F_r of (30), second row: forces the feet exert ON THE ENVIRONMENT for joint torques tau (6,). (k,)"""
    gen = -hm.nle.copy()
    gen[6:] += tau
    return cd.Jbar_s.T @ gen + cd.Lambda_s @ cd.Jdqd_s


def task_jacobian_star(cd: ConstrainedDynamics, J_task: np.ndarray) -> np.ndarray:
    """J*_task = J_task \\overline{U N_s} (34), with \\overline{X} = A^-1 X^T (X A^-1 X^T)^+ (32). (m, 6)"""
    return J_task @ cd.P[:, 6:] @ cd.Phi_pinv


class TaskTerms(NamedTuple):
    """Operational-space terms of (36) for a stacked task."""

    J_star: np.ndarray  # (m, 6)
    Lambda_star: np.ndarray  # (m, m) Λ*_task = (J* Φ* J*^T)^+
    mu_p: np.ndarray  # (m,) μ*_task + p*_task


def task_terms(cd: ConstrainedDynamics, hm: HumeModel, J_task: np.ndarray, Jdqd_task: np.ndarray) -> TaskTerms:
    """Λ*, μ* + p* of (36) for the task (J_task (m, n), J̇_task q̇ (m,))."""
    Js_star = task_jacobian_star(cd, J_task)
    inv_lam = Js_star @ cd.Phi @ Js_star.T
    try:
        Lambda_star = la.inv(inv_lam)
    except np.linalg.LinAlgError:  # a task direction outside the controllable space
        Lambda_star, _ = psd_pinv(0.5 * (inv_lam + inv_lam.T))
    drift = J_task @ (cd.P @ hm.nle + cd.Jbar_s @ cd.Jdqd_s) - Jdqd_task
    return TaskTerms(Js_star, Lambda_star, Lambda_star @ drift)


def task_force(terms: TaskTerms, u_task: np.ndarray, f_trans: np.ndarray | None = None) -> np.ndarray:
    """F_task = Λ* u + μ* + p* (36), plus the artificial transition force of (1) when given. (m,)"""
    F = terms.Lambda_star @ u_task + terms.mu_p
    return F if f_trans is None else F + f_trans


def w_int(p_right: np.ndarray, p_left: np.ndarray) -> np.ndarray:
    """W_int = S_t R_t Δ_t (6)-(9) for F_r = (f_R, f_L) (6,): (1, 6). Δ_t halved, see the module note."""
    d = p_right - p_left
    x_hat = d / math.sqrt(d.dot(d))  # (8); = np.linalg.norm(d), without its wrapper
    return 0.5 * np.concatenate([x_hat, -x_hat])[None, :]  # S_t R_t = x̂^T (7)-(8); ½ Δ_t (9)


class InternalForceTerms(NamedTuple):
    """The internal-force dynamics (42) in dual support."""

    Jbar_il: np.ndarray  # (6, 1) \bar{J}*_{i|l} = L* U J̄_s W_int^T
    F_task_induced: float  # F_int,{t} = W_int J̄_s^T U^T J*^T F_task
    mu_p: float  # μ*_i + p*_i = W_int (J̄_s^T (b+g) - Λ_s J̇_s q̇)


def internal_force_terms(cd: ConstrainedDynamics, hm: HumeModel, W: np.ndarray,
                         tau_task: np.ndarray) -> InternalForceTerms:
    """Terms of (42) for W_int (1, 6) and the task torques tau_task (6,) of (35)."""
    UJbar = cd.Jbar_s[6:, :]  # U J̄_s (6, 6)
    Jbar_il = cd.L_star @ UJbar @ W.T
    F_t = float(W[0] @ (UJbar.T @ tau_task))
    mu_p = float(W[0] @ (cd.Jbar_s.T @ hm.nle - cd.Lambda_s @ cd.Jdqd_s))
    return InternalForceTerms(Jbar_il, F_t, mu_p)


def internal_force_torque(terms: InternalForceTerms, F_cmd: float) -> np.ndarray:
    """τ_int = J*_{i|l}^T (F_cmd - F_int,{t} + μ*_i + p*_i) (43), J*_{i|l} = left pseudo-inverse of \bar{J}*_{i|l}.

    F_cmd is F_int,ref in (43), or F_int,ref + K_F (F_int,ref - F_int,act) with the feedback of (4). (6,)
    """
    J = terms.Jbar_il[:, 0]
    nrm2 = float(J @ J)
    if nrm2 < 1e-12:
        return np.zeros(NA)
    return J * ((F_cmd - terms.F_task_induced + terms.mu_p) / nrm2)


class TaskPid:
    """Task control law u = ẍ_d + K e + I ∫e + D ė of (36) with the PID gains of Table I, per task row.

    Attributes:
        K, I, D: (m,) gains in [s^-2], [s^-3], [s^-1].
        integral: (m,) ∫e dt, kept per row name so compound tasks can change without losing it.
    """

    def __init__(self, names: Sequence[str], K: Sequence[float], I: Sequence[float], D: Sequence[float],
                 i_limit: float = 0.05):
        self.names = tuple(names)
        self.K, self.I, self.D = np.asarray(K, float), np.asarray(I, float), np.asarray(D, float)
        self.integral = np.zeros(len(self.names))
        self.i_limit = i_limit

    def reset(self) -> None:
        self.integral[:] = 0.0

    def __call__(self, e: np.ndarray, e_dot: np.ndarray, acc_des: np.ndarray, dt: float) -> np.ndarray:
        # np.minimum/np.maximum: what np.clip computes, without its Python-side dispatch
        self.integral = np.minimum(np.maximum(self.integral + e * dt, -self.i_limit), self.i_limit)
        return acc_des + self.K * e + self.I * self.integral + self.D * e_dot


def _gain(name: str, k: float, i: float, d: float, doc: str) -> list[Param]:
    return [
        Param(f"wbosc.{name}.kp", k, 0.0, 2000.0, "1/s^2", "K_x", "(36)", SECTION, f"{doc}: position gain"),
        Param(f"wbosc.{name}.ki", i, 0.0, 500.0, "1/s^3", "I_x", "(36)", SECTION, f"{doc}: integral gain"),
        Param(f"wbosc.{name}.kd", d, 0.0, 200.0, "1/s", "D_x", "(36)", SECTION, f"{doc}: damping gain"),
    ]


# Table I, position gains. Dual support: CoM_z, q_Rz (yaw), q_Ry (pitch), q_Rx (roll); single support: CoM_z,
# q_Ry, q_Rx, foot x, y, z. CoM_x (wedges, Sec. VI-B) is not in Table I: our choice, documented in its doc.
PARAMS: list[Param] = (
    _gain("dual.com_z", 270.0, 20.0, 10.0, "dual support CoM height (Table I)")
    + _gain("dual.yaw", 100.0, 0.0, 0.0, "dual support body yaw (Table I)")
    + _gain("dual.pitch", 200.0, 20.0, 15.0, "dual support body pitch (Table I)")
    + _gain("dual.roll", 210.0, 35.0, 10.0, "dual support body roll (Table I)")
    + _gain("single.com_z", 270.0, 20.0, 10.0, "single support CoM height (Table I)")
    + _gain("single.pitch", 200.0, 20.0, 15.0, "single support body pitch (Table I)")
    + _gain("single.roll", 210.0, 35.0, 10.0, "single support body roll (Table I)")
    + _gain("single.foot_x", 220.0, 35.0, 35.0, "swing foot x (Table I)")
    + _gain("single.foot_y", 237.0, 40.0, 40.0, "swing foot y (Table I)")
    + _gain("single.foot_z", 400.0, 35.0, 60.0, "swing foot z (Table I)")
    # Sec. VI-B's wedge task [CoM_x, CoM_z, q_Ry, q_Rx] has no published gains: Table I's K and D, with larger
    # integral gains (our choice; stable for D K > I) so the detuned stance torque loops' deficit is integrated
    # out within about a second instead of the K/I = 13.5 s of Table I's CoM_z.
    + _gain("hold.com_x", 200.0, 150.0, 20.0, "wedges: CoM x (not in Table I; our choice)")
    + _gain("hold.com_z", 270.0, 150.0, 20.0, "wedges: CoM z (Table I K; I, D our choice)")
    + _gain("hold.pitch", 200.0, 100.0, 15.0, "wedges: body pitch (Table I K, D; I our choice)")
    + _gain("hold.roll", 210.0, 100.0, 10.0, "wedges: body roll (Table I K, D; I our choice)")
    + _gain("hold.yaw", 100.0, 0.0, 10.0, "wedges: body yaw, only with hold.control_yaw (our option)")
    + [Param("wbosc.integral_limit", 0.3, 0.0, 5.0, "m s", "", "(36)", SECTION,
             "anti-windup bound of each task's ∫e dt (m s or rad s)")]
)
