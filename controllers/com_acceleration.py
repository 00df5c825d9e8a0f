"""Contact forces through CoM acceleration, eqs. (23)-(27) (Sygulla & Rixen 2020).

A point mass m at the CoM, in the torso frame T. Vertical force errors e_f,3 = F_z,d - F_z of the feet in
contact ask for a CoM acceleration (23); a virtual spring/damper keeps the CoM height (25); the feet in
contact realise the acceleration by integrating it into their vertical velocity (26), which is added to
the third component of the force-control output ẇ_f,λ of (8).

Sign of (24)/(26), checked against the text ("late contact: the vertical force on the contacting foot
is higher than expected; consequently the controller commands a downwards acceleration of the CoM"):
- (23): F_z > F_z,d gives e_z < 0, so Δz̈_c = e_z / m < 0, a downward CoM acceleration. Right, since the
  total ground force is m (g + z̈_c): lowering z̈_c by |e_z|/m lowers the force by |e_z|.
- The feet in contact stand still in space, so with w_f,3 = z_TCP - z_c we get z_c = z_TCP - w_f,3 and
  z̈_c = -ẅ_f,3. The acceleration Δz̈_c therefore needs Δẅ_f,3 = -Δz̈_c, i.e.
  Δẇ_f,3 = -∫ Δz̈_c dτ: the minus sign of (24)/(26) is right. For e_z < 0 the command Δẇ_f,3 grows
  positive, so w_f,3 increases: the feet move up relative to the CoM, i.e. the CoM moves down.
  (tests/test_com_acceleration.py::test_sign_too_high_force_lowers_com checks this.)
- (25) follows the same logic: a CoM below its reference (z_c,ref - z_c > 0) asks for an upward
  acceleration, so w_f,3 decreases (the legs extend).

Other notes on the PDF text:
- "K = 4.500 N/m", "652.000 N/m" use the thousands dot: K = 4500 N/m, ground stiffness 652 000 N/m.
- (27) m Δz̈_c + D Δż_c + K Δz_c = e_z holds for g_c = 1. With the gain g_c of (26) the closed loop is
  m Δz̈_c + g_c D Δż_c + g_c K Δz_c = g_c e_z (effective mass m / g_c); the static compliance 1/K is
  unchanged. The test compares against this g_c form.
- What z_c of (25) is (`com_accel.own_offset`): **the measured CoM height over the loaded feet** (default 0;
  `LolaController._com_height_error`, kinematics in the torso frame T as the section says, weighted by the relative loads: the same estimate the
  original balance controller's height feedback uses in every ref, `balance.height_force`), against the plan's.
  The text: (25) is a spring "between the actual vertical CoM position z_c and the reference position"; it is
  there because "the actual position of the CoM needs to be constrained - or kinematic limits are violated";
  and section "Balance control" says the original height feedback was "necessary to avoid drifting effects
  caused by inaccuracies or modeling errors when the feet are force-controlled. We propose, however, a different
  solution to this problem within this article" - (25) is that solution, so it must see the height the
  force-controlled feet drift. (27), m Δz̈_c + D Δż_c + K Δz_c = e_z "for z_c,ref = 0", is then the closed loop
  in deviation coordinates (Δz_c = z_c - z_c,ref, a constant reference), exact while nothing but this method
  moves the CoM.
  - own_offset = 1 reads z_c as the method's own commanded offset Δz_c (∫∫ of its output, z_c,ref = 0), under
    which (27) holds exactly whatever else moves the CoM. It was the default from 63747b9 to cf9fbfe
    and is wrong by the text above: nothing then holds the CoM height. Measured (`flat_long`, new, 120 s at 0.5
    m/s): the CoM height over the feet climbs 2.6 mm/s, +2.6 cm at 11 s, +5.8 cm at 21 s, and from ~40 s sits
    10 cm high with both feet's height modification at its limit `hybrid.max_dz` (-0.10 m, the legs
    extended) for the remaining 80 s - "kinematic limits are violated"; with the early-contact method off it
    climbs 8 cm in the first 11 s. Reading 0 holds 0.921-0.922 m against 0.920 over the same 120 s (|Δz| <= 0.4
    cm), the original height feedback in ref 0.933-0.938 m. What drifts is the force control itself: (8) tracks
    each foot's force, not the height, and by (10) each new stance foot starts from the old one's height
    modification, so whatever a loading leaves in it accumulates step by step.
    (tests/test_lola_scenarios.py::test_the_com_height_does_not_drift_on_flat_ground.)
  - What reading 1 bought in `footlab reproduce` (5 pass / 5 miss / 6 n/a at 0, 6 / 4 / 6 at 1, ref unchanged):
    toe_only -13 % (at 0: +8 %), step_down 4 cm new walking on, plates 8 of 10 (at 0: 5). Those came with an
    uncontrolled CoM height and are not a reason to keep it; the measured reading's lightly damped spring (the
    next note) is what costs them.
  - Tried (not kept): the measured height weighted by the contact activations a_f instead of the loads (the
    feet (26) moves; in a late contact the loads already point at the foot still in the air): 4 / 6 / 6,
    uneven/new falls (7.62 s), plates 3 of 10.
- Damping of the paper's gains (K = 4500 N/m, D = 300 N s/m, m = 62 kg, g_c = 0.26): for an exogenous e_z the loop
  above has ζ = sqrt(g_c) D / (2 sqrt(K m)) = 0.145. On a real contact e_z also carries the CoM's own inertia
  (F_z = m (g + z̈_c), so e_z = -m Δz̈_c at F_z,d = m g): m (1 + g_c) / g_c Δz̈_c + D Δż_c + K Δz_c = 0, ζ = 0.129,
  a 66 % overshoot. Measured (step_down 6 cm, new): stepping onto the board takes the CoM height over the
  stance foot from 0.857 to 0.956 m against the reference 0.92 within 0.65 s, a 3.6 cm (57 %) overshoot. The
  overshoot meets the step off the board: at the planned touchdown of the next (left) foot, t = 8.84 s, the loop's
  integrator still commands -0.12 m/s (legs extending, the CoM rising), and by (10) that foot follows the raised
  stance foot, so it is 7.4 cm over the floor then against 3.6 cm in ref (`footlab trace --scenario step_down`,
  ground truth: app/trace.py GroundTruth.foot_gap); it carries 100 N 295 ms later (ref: 232 ms) (measured on
  older defaults; on the current ones 6.7 cm over the floor, 213 ms).
- The rate limiter on a_f makes a_f continuous (C^0), not C^2 as the text says; Δẇ_f,3 is then C^0 and
  the foot position C^1.
- Choice (anti-windup, not in the paper): the integral does not grow while every foot it moves (a_f > 0) has its
  height modification Δz held at the kinematic limit `hybrid.max_dz` in the direction the growth would push it
  (`held` of `step`). There the foot cannot move on (controllers.hybrid_control zeroes its outward rate), so the
  CoM the integral stands for does not accelerate, and what it integrated would have to be unwound before the
  foot could move back: step_down 6 cm/new held the right foot at its 0.10 m limit for the last 7 ms before its fall
  (found in review). The paper states no limit.
- Choice: g_c is applied inside the integral (∫ g_c (...) dτ), identical for a constant g_c, so that a
  live edit of g_c changes the slope and does not scale the stored integral (no velocity jump).

See also: controllers.early_contact (the other feed-forward of the force controller).
"""
from __future__ import annotations

from typing import Mapping, NamedTuple

from controllers.early_contact import resolve_params
from controllers.params import Param

SECTION = "Contact forces through CoM acceleration"

PARAMS: list[Param] = [
    Param("com_accel.enabled", 1.0, 0.0, 1.0, "1", "", "(26)", SECTION,
          "CoM-acceleration force control on; off = zero vertical velocity modification", kind="bool"),
    Param("com_accel.K", 4500.0, 2000.0, 9000.0, "N/m", "K", "(25), (27)", SECTION,
          "Virtual spring of the CoM height tracking"),
    Param("com_accel.D", 300.0, 100.0, 600.0, "N s/m", "D", "(25), (27)", SECTION,
          "Virtual damper of the CoM height tracking"),
    Param("com_accel.m", 62.0, 50.0, 75.0, "kg", "m", "(23), (25)", SECTION,
          "Total robot mass of the point-mass model"),
    Param("com_accel.g_c", 0.26, 0.0, 1.0, "1", "g_c", "(26)", SECTION,
          "Gain limiting the bandwidth of the CoM dynamics feedback"),
    Param("com_accel.dt_ramp", 0.02, 0.01, 0.05, "s", "1/max|ȧ|", "(23) text", SECTION,
          "Rate limit of the contact activations a_l, a_r: full 0 -> 1 change takes dt_ramp"),
    Param("com_accel.own_offset", 0.0, 0.0, 1.0, "1", "z_c", "(25), (27)", SECTION,
          "what z_c of (25) is: 0 = the measured CoM height over the loaded feet against the plan's (the text: "
          "the actual CoM position, against drift); 1 = the CoM offset Δz_c this method produced (∫∫ of its "
          "output, (27) exactly, but nothing holds the CoM height: it drifts 10 cm in 40 s on flat ground)",
          kind="bool"),
]


class ComAccelerationOutput(NamedTuple):
    """Result of one tick: Δẇ_f,λ,3 of (26) per foot, in [m/s], third component of w_f (torso frame).

    Add each to the third component of the force-control output ẇ_f,λ of (8) of that foot.
    """

    dw_l3: float
    dw_r3: float


def rate_limit(value: float, target: float, max_step: float) -> float:
    """Move `value` towards `target` by at most `max_step`; snaps onto the target within 1e-12."""
    if abs(target - value) <= max_step + 1e-12:
        return target
    return value + max_step if target > value else value - max_step


class ComAcceleration:
    """Vertical CoM acceleration from force errors (23), height tracking (25), foot velocities (26).

    Attributes:
        a_l, a_r: rate-limited contact activations a_f in [0, 1].
        e_z: combined vertical force error a_l e_l,3 + a_r e_r,3 in [N], (23).
        ddz_c: Δz̈_c = e_z / m in [m/s^2], (23).
        ddz_c_h: Δz̈_c,h of (25) in [m/s^2].
        integral: ∫ g_c (e_z/m + Δz̈_c,h) dτ in [m/s] (g_c inside, see module notes); 0 while a_l = a_r = 0.
            The feet in contact stand still, so this is the CoM velocity the method commands, Δż_c.
        offset: Δz_c = ∫ integral dτ in [m], the CoM displacement the method has commanded; 0 with integral.
        dw_l3, dw_r3: outputs Δẇ_f,λ,3 = -a_f * integral in [m/s], (26).
    """

    a_l: float
    a_r: float
    e_z: float
    ddz_c: float
    ddz_c_h: float
    integral: float
    offset: float
    dw_l3: float
    dw_r3: float

    def __init__(self, params: Mapping[str, float] | None = None, dt: float = 0.001):
        """Args:
            params: name -> value for the keys of `PARAMS` (missing keys: defaults); a ParamSet works.
            dt: control sample time in [s].
        """
        if dt <= 0.0:
            raise ValueError(f"dt must be > 0, got {dt}")
        self.dt = float(dt)
        self._p = resolve_params(params, PARAMS)
        self._enabled = self._p["com_accel.enabled"] >= 0.5  # derived once per parameter update
        self.reset()

    def update_params(self, params: Mapping[str, float]) -> None:
        """Re-read the parameters; they apply from the next `step`."""
        self._p = resolve_params(params, PARAMS)
        self._enabled = self._p["com_accel.enabled"] >= 0.5

    @property
    def enabled(self) -> bool:
        return self._enabled

    def own_height_error(self) -> tuple[float, float]:
        """(z_c,ref − z_c, ż_c,ref − ż_c) of (25) read as in (27): z_c the CoM offset Δz_c this method has
        commanded so far, z_c,ref = 0 (com_accel.own_offset = 1). Uses the state before this tick's `step`."""
        return -self.offset, -self.integral

    def reset(self) -> None:
        """No contact, integrator at zero."""
        self.a_l = self.a_r = 0.0
        self.e_z = self.ddz_c = self.ddz_c_h = 0.0
        self.integral = 0.0
        self.offset = 0.0
        self.dw_l3 = self.dw_r3 = 0.0

    def step(self, e_l3: float, e_r3: float, contact_l: bool, contact_r: bool,
             z_err: float, dz_err: float, held: tuple[float, float] = (0.0, 0.0)) -> ComAccelerationOutput:
        """Advance one tick.

        Args:
            e_l3, e_r3: vertical force errors F_z,d - F_z of the left/right foot in [N], torso frame.
            contact_l, contact_r: the foot touches the ground (any pad switch closed).
            z_err: CoM height error z_c,ref - z_c in [m], torso frame.
            dz_err: CoM vertical velocity error ż_c,ref - ż_c in [m/s], torso frame.
            held: per foot (left, right), the sign of the kinematic limit its height modification Δz sits at
                (+1 at +hybrid.max_dz, -1 at -hybrid.max_dz, 0 free), from the last tick (anti-windup, module
                notes).

        Returns:
            Δẇ_f,λ,3 of (26) for the left and right foot in [m/s].
        """
        p = self._p
        if not self._enabled:
            self.reset()
            return ComAccelerationOutput(0.0, 0.0)
        step = self.dt / p["com_accel.dt_ramp"]  # max|ȧ| dt = dt / 0.02 s
        self.a_l = rate_limit(self.a_l, 1.0 if contact_l else 0.0, step)
        self.a_r = rate_limit(self.a_r, 1.0 if contact_r else 0.0, step)
        m = p["com_accel.m"]
        self.e_z = self.a_l * float(e_l3) + self.a_r * float(e_r3)                          # (23)
        self.ddz_c = self.e_z / m                                                           # (23)
        self.ddz_c_h = (p["com_accel.K"] * float(z_err) + p["com_accel.D"] * float(dz_err)) / m  # (25)
        if self.a_l == 0.0 and self.a_r == 0.0:
            self.integral = self.offset = 0.0  # no contact: reset (text after (24))
        else:
            inc = p["com_accel.g_c"] * (self.ddz_c + self.ddz_c_h) * self.dt                # (26), Euler
            # Anti-windup: Δẇ_f,3 = -a_f ∫ grows outward of a held foot's limit where inc * held_f < 0.
            wound = (self.a_l == 0.0 or inc * held[0] < 0.0) and (self.a_r == 0.0 or inc * held[1] < 0.0)
            if not wound:
                self.integral += inc
            self.offset += self.integral * self.dt                                         # Δz_c of (27)
        self.dw_l3 = -self.a_l * self.integral                                              # (26)
        self.dw_r3 = -self.a_r * self.integral
        return ComAccelerationOutput(self.dw_l3, self.dw_r3)

    def signals(self) -> dict[str, float]:
        """The named signals of the last tick, for telemetry."""
        return {"a_l": self.a_l, "a_r": self.a_r, "e_z": self.e_z, "ddz_c": self.ddz_c,
                "ddz_c_h": self.ddz_c_h, "integral": self.integral, "offset": self.offset, "dw_l3": self.dw_l3,
                "dw_r3": self.dw_r3}
