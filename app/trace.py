"""`footlab trace`: why did that step fail? A tick table of what LOLA's controller measured and computed around
the fall (or any window), and a short diagnosis read off the same run.

The table samples the controller's own signals (the named record of `LolaController.step`) every `every_ms`:
planned phase, pad switches, measured and desired normal forces and foot torques, the hybrid controller's
modifications Δw, the blending factors b_f, torso inclination and CoM height, and, from the simulator's ground
truth, the CoM speed and the capture point relative to the stance foot. The diagnosis lists, over the whole run,
the late contacts (a planned touchdown whose foot carries < 100 N for longer than 30 ms), the early contacts the
detector saw, and, for the last 0.5 s before a fall, how often the stance foot's torque demand sat at the sole
limit (ankle saturation) and how few pads carried it, and every episode of a foot's force-control
modification Δw clipped at its kinematic limit (hybrid.max_tilt, hybrid.max_dz: a wound-up tilt loop), and every
pad the contact estimator closed by its CoP rule (iii) that did not touch within 0.1 s (the pads' touch sensors:
the partial-foothold model then has a contact area the foot does not have; `python -m app.cop_calibration`
measures this per run and margin d). From the simulator's ground truth it also gives every loaded foot that
stood on an edge of its sole (tilted more than TIP_DEG against the ground for TIP_MIN_S or longer: toe, heel,
outer or inner edge, and how far), and, for each early contact, whether the foot met an obstacle or ground no
higher than planned (then the robot brought the foot down itself: its Δw_z by (10), a tilted torso). For the
last lift-offs before the end it compares the measured CoM speed and capture point with the plan's, and gives
the torso's pitch and roll rates (the IMU's, as the controller sees them) and the push-off force of the lifting
foot. A late contact shows there as a capture point centimetres ahead of the plan's and a forward pitch rate:
while the trailing foot carries the robot on its toe, behind the CoM, its ground force pitches the robot forward
about the CoM (measured on step_off 1 cm: +18 to +45 N m for about 120 ms). Nothing here changes the run: the
same session as `footlab run`, observed after each tick.

Capture point (Pratt et al. 2006; the divergent component of the LIPM): ξ = c + ċ/ω, ω = sqrt(g / h), with c and
ċ the CoM position and velocity in the world and h the CoM height above the stance TCP. Offsets are expressed in
the stance foot's frame (x forward, y left). The plan's value comes from the same formula on the planned CoM
and the planned stance foot.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from controllers.hybrid_control import at_limit

LATE_CONTACT_FORCE_N = 100.0  # a foot carries its load once F_z exceeds this
LATE_CONTACT_MIN_S = 0.03  # shorter delays are ordinary timing noise
# A pad touches (ground truth: its touch sensor) above TOUCH_N; a foot touches when a pad switch is closed or its
# pads' touch sensors carry more than TOUCH_N in sum: an early-contact foot held at F_z,ec = 30 N spreads it over
# its pads, under each switch's 30 N. ON_GROUND_GAP_M: ... or its sole is no higher than this over the ground.
TOUCH_N = 5.0
ON_GROUND_GAP_M = 0.002

SATURATION_FRAC = 0.95  # |T_d| at >= 95 % of the sole limit counts as saturated
DIAG_WINDOW_S = 0.5  # the part of the run before a fall that the saturation figures cover
PUSH_OFF_WINDOW_S = 0.06  # the lifting foot's largest F_z within this time after its planned lift-off
LIFTOFFS_SHOWN = 3  # the diagnosis lists the last this many lift-offs
CAUSE_WINDOW_STEPS = 2  # `causes` names what happened within this many step times (pattern.T_step) before a fall
ESTIMATOR_CHECK_S = 0.1  # a pad that the CoP rule (iii) closes must carry force within this time [s] ...
# ... above TOUCH_N on that pad's touch sensor (app/cop_calibration.py counts with this check)
TIP_DEG = 2.0  # a loaded foot tilted more than this against the ground plane stands on an edge of its sole
TIP_MIN_S = 0.03  # shorter tilts are touchdown and lift-off transients
OBSTACLE_M = 0.005  # an early contact on ground this much above the plan's ground counts as on an obstacle
GRAVITY = 9.81


def _on_ground(touching: bool, gt: dict | None) -> bool:
    """Does a foot stand on the ground at its planned touchdown: touching (`TOUCH_N`), or its sole within
    ON_GROUND_GAP_M of the terrain under it (`gt`: the touchdown's ground-truth record, None: not recorded)? The
    early-contact method holds a foot it caught at F_z,ec = 30 N, so on a stiff contact the foot hovers at 0-10 N
    on the ground (measured: 0.3 mm over it, flat/new); a foot that bounced off is in the air (step_down/ref on the
    soft contact: 4.9 mm)."""
    if touching:
        return True
    return gt is not None and math.isfinite(gt["gap_m"]) and gt["gap_m"] <= ON_GROUND_GAP_M


def _stance_foot(pattern, k: int) -> int:
    """The foot that carries the robot after this phase: in single support the planned contact foot, in double
    support the leading one (the most recent planned touchdown)."""
    c, since = pattern.contact[k], pattern.since_touchdown[k]
    if c[0] and c[1]:
        return int(np.argmin(since))
    return 0 if c[0] else 1


def _stance_feet(pattern) -> list[int]:
    """`_stance_foot` of every plan sample, as one list (np.argmin along the rows: the same first minimum)."""
    c, since = pattern.contact, pattern.since_touchdown
    return np.where(c[:, 0] & c[:, 1], np.argmin(since, axis=1), np.where(c[:, 0], 0, 1)).tolist()


def capture_offset(com: np.ndarray, vel: np.ndarray, tcp: np.ndarray, yaw: float) -> np.ndarray:
    """Capture point ξ = c + ċ/ω (ω = sqrt(g / h), h = CoM height over `tcp`) minus the TCP, in the frame of a
    foot with heading `yaw` [rad]: [forward, left] in [m]."""
    h = max(float(com[2] - tcp[2]), 1e-3)
    omega = math.sqrt(GRAVITY / h)
    d = com[:2] + vel[:2] / omega - tcp[:2]
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([cy * d[0] + sy * d[1], -sy * d[0] + cy * d[1]])


class GroundTruth:
    """World-frame CoM, CoM velocity and the feet's TCPs, read from the simulator (`LolaSim`), for the capture
    point columns and the lift-off figures. Diagnostic only: the controller never sees these."""

    def __init__(self, sim):
        import mujoco

        from app.sim import PerModel, pad_geom_ids, site_pose

        self._mj, self.sim, self._site_pose = mujoco, sim, site_pose
        self._ids = PerModel(lambda m: (m.body("torso").id, [m.site("l_tcp").id, m.site("r_tcp").id]))
        # Per foot: its body id and its pad geoms (id, half height), for `foot_gap`.
        self._pads = PerModel(lambda m: [(m.body(side + "_foot").id, [(g, float(m.geom_size[g][2])) for g in ids])
                                         for side, ids in zip(("l", "r"), pad_geom_ids(m))])
        self._ray_groups = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)  # group 0: floor, boards, plates
        self._ray_dir = np.array([0.0, 0.0, -1.0])
        self._ray_hit = np.zeros(1, dtype=np.int32)

    def _lookup(self) -> tuple[int, list[int]]:
        """Torso body and TCP site ids of the current model (the workbench swaps it when boards are added)."""
        return self._ids.get(self.sim.model)

    def com(self) -> tuple[np.ndarray, np.ndarray]:
        torso, _ = self._lookup()
        d = self.sim.data
        self._mj.mj_subtreeVel(self.sim.model, d)
        return d.subtree_com[torso].copy(), d.subtree_linvel[torso].copy()

    def _momentum_in_foot_frame(self, f: int) -> tuple[float, float]:
        """`angular_momentum` from the subtree values as they stand (mj_subtreeVel already called this tick)."""
        torso, _ = self._lookup()
        L = self.sim.data.subtree_angmom[torso]  # world frame, about the subtree's CoM (the whole robot)
        _, yaw = self.foot(f)
        cy, sy = math.cos(yaw), math.sin(yaw)
        return -sy * float(L[0]) + cy * float(L[1]), cy * float(L[0]) + sy * float(L[1])

    def foot(self, f: int) -> tuple[np.ndarray, float]:
        """TCP position and heading (yaw) of foot f (`app.sim.site_pose`)."""
        return self._site_pose(self.sim.data, self._lookup()[1][f])

    def foot_gap(self, f: int) -> tuple[float, float]:
        """(gap, vertical speed) of foot f: the distance [m] from its lowest pad's sole straight down to the
        terrain under it (a ray against the group-0 geoms: floor, boards, plates; the foot's own body excluded;
        negative: the pad is pressed in), and that pad's vertical speed [m/s] (+ up). NaN gap if no terrain lies
        below (off the edge of the world)."""
        m, d = self.sim.model, self.sim.data
        gap, lowest, _ = self._lowest_pad(f)
        v = np.zeros(6)
        self._mj.mj_objectVelocity(m, d, self._mj.mjtObj.mjOBJ_GEOM, lowest, v, 0)  # [rot, lin], world axes
        return (gap if math.isfinite(gap) else math.nan), float(v[5])

    def _lowest_pad(self, f: int) -> tuple[float, int, float]:
        """(gap [m], geom id, sole height [m]) of foot f's pad nearest the terrain under it (`foot_gap`); the gap
        is inf with no terrain below."""
        m, d = self.sim.model, self.sim.data
        body, pads = self._pads.get(m)[f]
        gap, lowest, sole_z = math.inf, pads[0][0], math.nan
        for gid, half_h in pads:
            R = d.geom_xmat[gid]
            bottom = d.geom_xpos[gid] - half_h * np.array([R[2], R[5], R[8]])  # the sole face's centre
            dist = self._mj.mj_ray(m, d, bottom + [0.0, 0.0, 0.02], self._ray_dir, self._ray_groups, 1, body,
                                   self._ray_hit)
            if dist >= 0.0 and dist - 0.02 < gap:
                gap, lowest, sole_z = dist - 0.02, gid, float(bottom[2])
        return gap, lowest, sole_z

    def ground_height(self, f: int) -> float:
        """World height [m] of the terrain under foot f's lowest pad (its sole height minus its gap); NaN with no
        terrain below."""
        gap, _, sole_z = self._lowest_pad(f)
        return sole_z - gap if math.isfinite(gap) else math.nan

    def foot_tilt(self, f: int) -> tuple[float, float]:
        """Foot f's sole against the horizontal (every terrain here is flat-topped: floor, boards, plate tiles),
        in its own frame: (roll, + right edge down; pitch, + toe down) [rad]. From the world's up axis in the foot
        body's frame, u = Rᵀ e_z: roll = atan2(u_y, u_z), pitch = atan2(-u_x, u_z)."""
        R = self.sim.data.xmat[self._pads.get(self.sim.model)[f][0]]
        return math.atan2(float(R[7]), float(R[8])), math.atan2(-float(R[6]), float(R[8]))

    def angular_momentum(self, f: int) -> tuple[float, float]:
        """The robot's angular momentum about its CoM [N m s] in foot f's heading frame: (pitch, + forward; roll,
        + right), the signs of the IMU rates. A push through the CoM leaves it unchanged; a ground force whose line
        misses the CoM (the trailing toe carrying the robot behind it) changes it."""
        self._mj.mj_subtreeVel(self.sim.model, self.sim.data)
        return self._momentum_in_foot_frame(f)

    def capture(self, f: int) -> tuple[np.ndarray, float]:
        """(capture point offset from foot f's TCP [forward, left] [m], forward CoM speed in that foot's frame)."""
        com, vel = self.com()
        tcp, yaw = self.foot(f)
        return capture_offset(com, vel, tcp, yaw), math.cos(yaw) * vel[0] + math.sin(yaw) * vel[1]

    def capture_and_momentum(self, f: int) -> tuple[np.ndarray, float, float, float]:
        """`capture` and `angular_momentum` of foot f at the same instant, with one mj_subtreeVel:
        (offset [m], forward speed [m/s], L pitch, L roll [N m s])."""
        cp, v = self.capture(f)
        return (cp, v, *self._momentum_in_foot_frame(f))


def planned_capture(pattern, k: int, f: int) -> tuple[np.ndarray, float]:
    """The plan's capture point offset from its foot f at sample k, and its forward CoM speed (the plan walks
    along +x, heading 0)."""
    return capture_offset(pattern.com[k], pattern.com_vel[k], pattern.foot_pos[k, f], 0.0), float(pattern.com_vel[k, 0])


@dataclass(frozen=True)
class Column:
    """One table column: header, printf format, and how to read it from (the FallDiagnosis, the signals); get is
    None where the caller builds the rows itself (the Hume trace, app/trace_hume.py)."""

    name: str
    fmt: str
    get: Callable[[object, dict], float] | None = None


def _foot_cols(f: int, tag: str) -> list[Column]:
    return [
        Column(f"pads{tag}", "{:>5s}", lambda s, g: "".join("x" if c else "." for c in g["pads_raw"][f])),
        Column(f"Fz{tag}", "{:6.0f}", lambda s, g: g["lambda"][f][2]),
        Column(f"Fzd{tag}", "{:6.0f}", lambda s, g: g["lambda_d"][f][2]),
        Column(f"Tx{tag}", "{:5.0f}", lambda s, g: g["lambda"][f][0]),
        Column(f"Txd{tag}", "{:5.0f}", lambda s, g: g["lambda_d"][f][0]),
        Column(f"Ty{tag}", "{:5.0f}", lambda s, g: g["lambda"][f][1]),
        Column(f"Tyd{tag}", "{:5.0f}", lambda s, g: g["lambda_d"][f][1]),
        Column(f"dwz{tag}", "{:7.3f}", lambda s, g: g["dw"][f][2]),
        Column(f"dwx{tag}", "{:6.3f}", lambda s, g: g["dw"][f][0]),
        Column(f"dwy{tag}", "{:6.3f}", lambda s, g: g["dw"][f][1]),
        Column(f"b{tag}", "{:4.2f}", lambda s, g: g["b"][f]),
        Column(f"ec{tag}", "{:>3s}", lambda s, g: _ec_cell(g, f)),
        Column(f"gap{tag}", "{:6.1f}", lambda o, g: 1000.0 * o.gap_now[f]),
        Column(f"tilt{tag}", "{:>11s}", lambda o, g: _tilt_cell(o.tilt_now[f])),
    ]


def _ec_cell(g, f: int) -> str:
    """A foot's early-contact state: 'E' detected this swing, 'w' its window open (planned and the foot sensed in
    the air since lift-off), '.' neither; '' for signals without the window."""
    win = g.get("ec_window")
    if win is None:
        return ""
    return "E" if g["ec_detected"][f] else ("w" if win[f] else ".")


def _tilt_cell(tilt: tuple[float, float]) -> str:
    """'+4.3/+5.7': a foot's sole against the ground, pitch (+ toe down) / roll (+ right edge down) [deg]."""
    pitch, roll = tilt
    return "" if math.isnan(pitch) else f"{pitch:+.1f}/{roll:+.1f}"


COLUMNS: list[Column] = [
    Column("t", "{:7.3f}", lambda s, g: g["t"]),
    Column("phase", "{:>5s}", lambda s, g: "DS" if g["ds"] else ("swL" if g["swing"] == 0 else "swR")),
    *_foot_cols(0, "L"),
    *_foot_cols(1, "R"),
    Column("incx", "{:6.2f}", lambda s, g: math.degrees(g["incl"][0])),
    Column("incy", "{:6.2f}", lambda s, g: math.degrees(g["incl"][1])),
    Column("zc", "{:6.3f}", lambda s, g: g["com_height"]),
    Column("ddzc", "{:6.2f}", lambda s, g: g["ddz_c"]),
    Column("vca", "{:6.3f}", lambda s, g: g["com_accel_integral"]),
    Column("vx", "{:5.2f}", lambda o, g: o.cp_now[1]),
    Column("cpx", "{:6.3f}", lambda o, g: o.cp_now[0][0]),
    Column("cpxp", "{:6.3f}", lambda o, g: o.cp_now[2][0]),
    Column("cpy", "{:6.3f}", lambda o, g: o.cp_now[0][1]),
    Column("Lpit", "{:5.1f}", lambda o, g: o.L_now),
]
"""Units: forces [N], torques [N m] about each TCP (torso axes), dw: [sin γx, sin γy] and z [m], incl [deg],
zc: CoM height over the loaded feet [m], ddzc: Δz̈_c of (23) [m/s^2], vca: the integral of (26) [m/s] (every foot in
contact moves at −a_f · vca relative to the CoM, + up); ecL, ecR: the early-contact state, E detected this swing, w
its window open (planned, and the foot sensed in the air since its lift-off), . neither. From the simulator's
ground truth: vx, the
CoM's forward speed [m/s]; cpx, cpy: the capture point ahead of / left of the stance foot's TCP [m] (the stance
foot: the planned contact foot, in double support the leading one); cpxp: the plan's cpx; Lpit: the robot's
angular momentum about its CoM, pitch (+ forward) in the stance foot's heading frame [N m s]; gapL, gapR: each
foot's lowest sole over the terrain under it [mm] (`GroundTruth.foot_gap`; negative: pressed in); tiltL, tiltR:
each sole against the ground, pitch (+ toe down) / roll (+ right edge down) [deg] (`GroundTruth.foot_tilt`)."""


@dataclass
class TraceResult:
    result: dict
    rows: list[list]
    window: tuple[float, float]
    late_contacts: list[dict] = field(default_factory=list)
    early_contacts: list[dict] = field(default_factory=list)
    saturation: dict = field(default_factory=dict)
    stopped_early: bool = False
    """the run was stopped at the window end, before the scenario's end"""
    liftoffs: list[dict] = field(default_factory=list)
    limits: list[dict] = field(default_factory=list)
    """episodes of a foot's Δw at its kinematic limit (`FallDiagnosis.limits`)"""
    false_closures: list[dict] = field(default_factory=list)
    """pads the contact estimator closed by its CoP rule that did not touch (`FallDiagnosis.false_closures`)"""
    tips: list[dict] = field(default_factory=list)
    """episodes of a loaded foot standing on an edge of its sole (`FallDiagnosis.all_tips`)"""
    unseen: list[dict] = field(default_factory=list)
    """episodes of a swing foot loaded outside its early-contact window (`FallDiagnosis.unseen`)"""

    def diagnosis(self) -> list[str]:
        r = self.result
        head = (f"{r['scenario']} [{r['variant']}]: {r['status']}"
                + (f" at t={r['fall_time_s']:.3f} s ({r['fall_reason']})" if r["status"] == "fell" else "")
                + (f" up to t={r['sim_time_s']:.3f} s (stopped at the window end)" if self.stopped_early else ""))
        return [head, *summary_lines(self.late_contacts, self.early_contacts, self.saturation),
                *unseen_lines(self.unseen), *limit_lines(self.limits), *tip_lines(self.tips),
                *_estimator_lines(self.false_closures), *_liftoff_lines(self.liftoffs[-LIFTOFFS_SHOWN:])]


def _capture_text(c: dict) -> str:
    """A lift-off's capture point against the plan's, as the diagnosis lines write it."""
    return (f"{100 * c['cp'][0]:+.1f} cm forward, {100 * c['cp'][1]:+.1f} cm left of the {c['stance']} TCP "
            f"(plan {100 * c['cp_plan'][0]:+.1f}, {100 * c['cp_plan'][1]:+.1f})")


def _liftoff_lines(liftoffs: list[dict]) -> list[str]:
    return [f"lift-off of the {c['foot']} foot at t={c['t']:.3f} s: CoM {c['v']:.2f} m/s (plan {c['v_plan']:.2f}), "
            f"capture point {_capture_text(c)}; torso pitching "
            f"{c['pitch_rate_dps']:+.0f} deg/s (+ forward), rolling {c['roll_rate_dps']:+.0f} deg/s (+ right); "
            f"angular momentum about the CoM {c['L_pitch']:+.1f} N m s pitch ("
            + (f"{c['dL_pitch_ds']:+.1f} in the double support" if math.isfinite(c['dL_pitch_ds'])
               else "no double support before it") + f"), {c['L_roll']:+.1f} roll; "
            f"the {c['foot']} foot pushed {c['push_off_n']:.0f} N in the {1000 * PUSH_OFF_WINDOW_S:.0f} ms after it"
            for c in liftoffs]


def unseen_lines(episodes: list[dict]) -> list[str]:
    """A swing foot past the first 10 % of its planned swing, carrying more than F_ec,th with a pad closed, while its
    early-contact window was shut: it had not been sensed in the air since its lift-off (controllers.early_contact),
    so the contact was no early contact."""
    return [f"{e['foot']} foot loaded in its swing outside the early-contact window from t={e['t_start']:.3f} s for "
            f"{1000 * e['duration_s']:.0f} ms (up to {e['max_fz']:.0f} N, a pad closed): not sensed in the air since "
            f"its lift-off at t={e['t_liftoff']:.3f} s, so no early contact" for e in episodes]


def limit_lines(episodes: list[dict]) -> list[str]:
    return [f"{e['foot']} foot {e['what']} modification at its limit ({e['param']} {e['limit']:g}) from "
            f"t={e['t_start']:.3f} s for {1000 * e['duration_s']:.0f} ms" for e in episodes]


def edge_names(foot: str, roll_deg: float, pitch_deg: float) -> tuple[str, str]:
    """The sole edges a foot tilted by (roll + right edge down, pitch + toe down) stands on: ("toe" | "heel",
    "outer edge" | "inner edge"; the right foot's outer edge is its right one)."""
    return ("toe" if pitch_deg > 0 else "heel",
            "outer edge" if (roll_deg > 0) == (foot == "right") else "inner edge")


def tip_lines(episodes: list[dict]) -> list[str]:
    lines = []
    for e in episodes:
        along, across = edge_names(e["foot"], e["roll_deg"], e["pitch_deg"])
        parts = [f"{abs(e[a + '_deg']):.1f} deg onto its {name} (t={e['t_' + a]:.3f} s)"
                 for a, name in (("pitch", along), ("roll", across)) if abs(e[a + "_deg"]) > TIP_DEG]
        lines.append(f"{e['foot']} foot on an edge of its sole from t={e['t_start']:.3f} s for "
                     f"{1000 * e['duration_s']:.0f} ms, carrying {e['fz_min']:.0f}-{e['fz_max']:.0f} N: tilted "
                     + " and ".join(parts) + " against the ground")
    return lines


def _early_text(c: dict) -> str:
    """'; on an obstacle 4.0 cm above the planned ground, ...' for an early contact with its ground truth
    (`FallDiagnosis._early_contact_truth`); '' without."""
    if c.get("foot_dz_m") is None or not math.isfinite(c["foot_dz_m"]):
        return ""
    g = c.get("ground_dz_m")
    where = ("" if g is None else f"on an obstacle {100 * g:.1f} cm above the planned ground" if g > OBSTACLE_M
             else f"no obstacle: the ground there {100 * abs(g):.1f} cm {'below' if g < 0 else 'above'} the planned "
                  f"ground")
    roll, pitch = c["incl_deg"]
    return (f"; {where + ', ' if where else ''}the foot {100 * abs(c['foot_dz_m']):.1f} cm "
            f"{'below' if c['foot_dz_m'] < 0 else 'above'} its planned height (its Δz {100 * c['dwz_m']:+.1f} cm; "
            f"torso {pitch:+.1f} deg forward, {roll:+.1f} deg right)")


def liftoff_capture(c: dict) -> dict:
    """A lift-off's capture point (`FallDiagnosis.all_liftoffs`) as offsets from the stance TCP [m]: forward, and
    outward (away from the other foot: +y for the left stance foot), each measured and in excess of the plan's."""
    side = 1.0 if c["stance"] == "left" else -1.0
    return {"cp_forward": c["cp"][0], "cp_outward": side * c["cp"][1],
            "cp_excess_forward": c["cp"][0] - c["cp_plan"][0],
            "cp_excess_outward": side * (c["cp"][1] - c["cp_plan"][1])}


def _estimator_lines(closures: list[dict]) -> list[str]:
    return [f"contact estimator: {c['foot']} foot {' and '.join(c['pads'])} pad{'s' if len(c['pads']) > 1 else ''} "
            f"closed by the CoP rule (iii) at t={c['t']:.3f} s without touching within "
            f"{1000 * ESTIMATOR_CHECK_S:.0f} ms (ground truth; partial.margin_d {1000 * c['margin_d']:g} mm)"
            for c in closures]


def _pad_names(layout) -> list[str]:
    """'front left' ... per pad of the controller's layout (foot frame: +x forward, +y left)."""
    return [("front" if x > 0 else "rear") + " " + ("left" if y > 0 else "right") for x, y in layout.centres.tolist()]


def _gap_text(c: dict) -> str:
    """' (3.6 cm above the ground and rising 3 cm/s then, the CoM rising 2 cm/s)' for a late contact with its
    ground-truth gap, the foot's vertical speed and the CoM's (named when over 0.5 cm/s). A negative gap is a pad
    pressed into the soft ground: "pressed 0.2 cm into the ground" (it read "-0.2 cm above the ground")."""
    gap, vz = c.get("gap_m"), c.get("foot_vz")
    if gap is None or not math.isfinite(gap):
        return ""

    def motion(v: float) -> str:
        return f"rising {100 * v:.0f} cm/s" if v > 0.005 else f"descending {-100 * v:.0f} cm/s" if v < -0.005 \
            else "still"

    com = c.get("com_vz")
    com_text = f", the CoM {motion(com)}" if com is not None and abs(com) > 0.005 else ""
    where = (f"{100 * gap:.1f} cm above the ground" if gap >= 0.0005 else
             f"pressed {100 * -gap:.1f} cm into the ground" if gap <= -0.0005 else "on the ground")
    return f" ({where} and {motion(vz)} then{com_text})"


def late_contact_record(foot: str, t_planned: float, delay_s: float, loaded: bool, gt: dict | None) -> dict:
    """One late contact as `FallDiagnosis.late_contacts` lists it (and `app.diagnosis_events` writes it): with the
    ground truth `gt` of its planned touchdown (`FallDiagnosis.touchdowns`; None: not recorded), whose gap and
    foot speed are left out when no terrain lay under the foot (a NaN gap)."""
    known = gt is not None and math.isfinite(gt["gap_m"])
    return {"foot": foot, "t_planned": t_planned, "delay_s": delay_s, "loaded": loaded,
            "gap_m": gt["gap_m"] if known else None, "foot_vz": gt["foot_vz"] if known else None,
            "com_vz": gt["com_vz"] if gt is not None else None}


def summary_lines(late: list[dict], early: list[dict], sat: dict) -> list[str]:
    lines = [f"late contact: {c['foot']} foot, planned touchdown t={c['t_planned']:.3f} s{_gap_text(c)}, carried "
             f"{LATE_CONTACT_FORCE_N:.0f} N only {1000 * c['delay_s']:.0f} ms later" if c.get("loaded", True) else
             f"late contact: {c['foot']} foot, planned touchdown t={c['t_planned']:.3f} s{_gap_text(c)}, had not "
             f"carried {LATE_CONTACT_FORCE_N:.0f} N when the run ended {1000 * c['delay_s']:.0f} ms later"
             for c in late]
    lines += [f"early contact detected: {c['foot']} foot at t={c['t']:.3f} s, F_z {c['fz']:.0f} N{_early_text(c)}"
              for c in early]
    if sat:
        lines.append(f"last {DIAG_WINDOW_S:.1f} s before the fall: stance-foot torque demand at the sole limit "
                     f"{100 * sat['tx']:.0f} % (roll) / {100 * sat['ty']:.0f} % (pitch) of ticks; fewest "
                     f"closed pads on a loaded foot {sat['min_pads']}")
    return lines


class FallDiagnosis:
    """Session observer: gathers, over the whole run, what `diagnosis` reports (late and early contacts, the
    stance foot's torque saturation before a fall); with `every` > 0 it also samples the table rows.

    Cheap enough for the live workbench (a few appends per tick); `footlab trace` and the workbench status
    line both use it.
    """

    def __init__(self, session, every: int = 0):
        self.every, self.rows = every, []
        c = session.controller
        self.sole = c.sole_half
        self.pattern = c.pattern
        # per plan sample, read every tick: the stance foot (_stance_foot) and the planned contacts, as Python values
        self._stance = _stance_feet(self.pattern)
        self._contact = self.pattern.contact.tolist()
        # t, F_z left, F_z right, plan sample k, left touches, right touches (a pad switch, or TOUCH_N ground truth)
        self.fz_hist: list[tuple[float, float, float, float, float, float]] = []
        self.sat: list[tuple[float, bool, bool, int]] = []
        self.ec_prev = (False, False)
        self.early: list[dict] = []
        self._summary: tuple[tuple, list[str]] | None = None  # (arguments and history length, lines)
        self.truth = GroundTruth(session.sim) if hasattr(session, "sim") and hasattr(session.sim, "model") else None
        self.liftoffs: list[dict] = []
        # Every planned touchdown reached: {t, f, gap_m, foot_vz, com_vz}, the foot's height over the terrain under it,
        # its vertical speed and the CoM's at that instant (ground truth): how far a late contact had to go, and
        # whether it was going.
        self.touchdowns: list[dict] = []
        self._late_cache: tuple[tuple, list[dict]] | None = None  # (history lengths, late_contacts' result)
        self.cp_now = (np.full(2, np.nan), math.nan, np.full(2, np.nan))  # (cp offset, speed, plan's offset)
        self.L_now = math.nan  # pitch angular momentum about the CoM at the latest table row [N m s]
        self.gap_now = [math.nan, math.nan]  # each foot's gap over the terrain at the latest table row [m]
        self.tilt_now = [(math.nan, math.nan)] * 2  # each foot's (pitch, roll) against the ground there [deg]
        self._pending: list[dict] = []  # lift-offs whose push-off window is still open
        self._k_prev = -1
        self._L_touchdown = math.nan  # pitch angular momentum at the latest planned touchdown [N m s]
        self.limits: list[dict] = []  # closed and open episodes of Δw at a kinematic limit, in start order
        # A swing foot loaded (F_z > F_ec,th, a pad closed) past 10 % of its planned swing with its early-contact
        # window shut (not sensed in the air since lift-off): a contact the early-contact method did not see.
        self.unseen: list[dict] = []
        self._unseen_open: list[dict | None] = [None, None]
        self._window_plan = (self.pattern.swing_s > 0.1).tolist()  # the window's planned part, per plan sample
        self._open: dict[tuple[int, str], dict] = {}  # (foot, "tilt" | "height") -> its open episode
        self.cause_window_s = CAUSE_WINDOW_STEPS * float(session.params["pattern.T_step"])
        # The contact estimator's CoP rule (iii) against the pads' touch sensors (ground truth, cheap: only the
        # ticks on which a closure waits for its check read them).
        self.false_closures: list[dict] = []
        self.rule_closures: list[tuple[float, int, int]] = []  # (t, foot, pad) of every rule-(iii) closure
        self._closing: list[list] = []  # [t, foot, pad] closed by rule (iii), not yet seen touching
        self._enh_prev = [0, 0]
        self._pad_names = _pad_names(c.layout) if hasattr(c, "layout") else []
        # Feet standing on an edge of their sole (ground truth): loaded (F_z > LATE_CONTACT_FORCE_N) and tilted
        # more than TIP_DEG against the ground plane, for at least TIP_MIN_S; closed episodes in start order.
        self.tips: list[dict] = []
        self._tip_open: list[dict | None] = [None, None]
        # The plan's ground in the world: the start ground, with the whole robot lowered by the static sink (the
        # start pose, app/runner.py); an early contact's foot height is measured against it.
        terrain = getattr(session, "terrain", None)
        self._plan_ground_z = float(getattr(terrain, "start_height", 0.0))
        self._plan_tcp_offset = (self._plan_ground_z - session.sim.static_sink()
                                 if self.truth is not None and hasattr(session.sim, "static_sink") else math.nan)

    def __call__(self, s) -> None:
        g = s.controller.signals
        if not g:
            return
        t = float(g["t"])
        lam, lam_d = g["lambda"], g["lambda_d"]
        lam_rows, lam_d_rows = lam.tolist(), lam_d.tolist()  # Python floats, read several times below
        pads = g["pads_raw"]
        pad_rows = pads.tolist() if isinstance(pads, np.ndarray) else pads
        if self.truth is not None:  # ground truth: a foot's summed pad force above TOUCH_N
            # Summed left to right on Python floats: the order numpy's sum(axis=1) of a (2, 4) row takes, so the
            # same sums (tests/test_trace.py checks it), without its per-call overhead.
            (a0, a1, a2, a3), (c0, c1, c2, c3) = s.sim.pad_forces().tolist()
            touch = (a0 + a1 + a2 + a3 > TOUCH_N, c0 + c1 + c2 + c3 > TOUCH_N)
        else:
            touch = (False, False)
        self.fz_hist.append((t, lam_rows[0][2], lam_rows[1][2], float(g["k"]), float(any(pad_rows[0]) or touch[0]),
                             float(any(pad_rows[1]) or touch[1])))
        ec0, ec1 = g["ec_detected"]
        ec = (bool(ec0), bool(ec1))
        for f in range(2):
            if ec[f] and not self.ec_prev[f]:
                e = {"foot": "left" if f == 0 else "right", "t": t, "fz": float(lam[f][2])}
                if self.truth is not None:
                    e.update(self._early_contact_truth(f, int(g["k"]), g))
                self.early.append(e)
        self.ec_prev = ec
        self._track_unseen(s.params, t, int(g["k"]), int(g["swing"]), ec, g.get("ec_window"), lam_rows, pad_rows)
        if self.truth is not None:
            self._track_tips(t, lam_rows)
        self._track_limits(s.params, t, g["dw"])
        margin = float(s.params["balance.cop_margin"])
        lx, ly = self.sole[0] - margin, self.sole[1] - margin
        f = self._stance[int(g["k"])]  # the foot the robot stands on (the saturation figure's), _stance_foot
        fz, fz_d = lam_rows[f][2], lam_d_rows[f][2]
        if fz > LATE_CONTACT_FORCE_N:
            # At the limit: the desired CoP at the sole-minus-margin clip of the distribution, or the torque at the
            # cap |T| <= a F_z,d of balance.foot_torques (an early-contact foot's 30 N).
            cap = bool(s.params["balance.torque_load_cap"])
            lim_x = min(ly * fz, self.sole[1] * abs(fz_d)) if cap else ly * abs(fz_d)
            lim_y = min(lx * fz, self.sole[0] * abs(fz_d)) if cap else lx * abs(fz_d)
            sx = abs(lam_d_rows[f][0]) >= SATURATION_FRAC * lim_x
            sy = abs(lam_d_rows[f][1]) >= SATURATION_FRAC * lim_y
            self.sat.append((t, sx, sy, int(sum(bool(p) for p in pad_rows[f]))))
        if self.truth is not None:
            self._liftoff_figures(s, t, int(g["k"]), lam_rows, g["incl_rate"])
            if "code_enh" in g:
                self._check_estimator(s, t, g)
        if self.every and s.ticks % self.every == 0:
            if self.truth is not None:
                k = int(g["k"])
                f = self._stance[k]
                cp, v, self.L_now, _ = self.truth.capture_and_momentum(f)
                self.cp_now = (cp, v, planned_capture(self.pattern, k, f)[0])
                self.gap_now = [self.truth.foot_gap(0)[0], self.truth.foot_gap(1)[0]]
                self.tilt_now = [tuple(math.degrees(a) for a in reversed(self.truth.foot_tilt(f))) for f in range(2)]
            self.rows.append([col.get(self, g) for col in COLUMNS])

    def _early_contact_truth(self, f: int, k: int, g) -> dict:
        """Where an early contact happened (ground truth): the terrain under the foot against the plan's ground
        (`ground_dz_m`, + higher: an obstacle), the foot's TCP against its planned height (`foot_dz_m`, + higher),
        its own force-control height modification Δw_z (`dwz_m`, (10) in the swing: the stance foot's) and the
        torso inclination (`incl_deg`: roll + right, pitch + forward). A foot that meets ground no higher than
        planned was brought down by the robot itself: its Δw_z, a tilted robot, a sunk CoM."""
        ground = self.truth.ground_height(f)
        tcp, _ = self.truth.foot(f)
        return {"ground_dz_m": ground - self._plan_ground_z if math.isfinite(ground) else None,
                "foot_dz_m": float(tcp[2]) - (float(self.pattern.foot_pos[k, f, 2]) + self._plan_tcp_offset),
                "dwz_m": float(g["dw"][f][2]),
                "incl_deg": [math.degrees(float(x)) for x in g["incl"]]}

    def _track_tips(self, t: float, lam) -> None:
        """Open, extend and close the feet's tip episodes (`tips`): per loaded foot, its sole's tilt against the
        ground plane (`GroundTruth.foot_tilt`), the largest one and the edge it stood on."""
        for f in range(2):
            ep = self._tip_open[f]
            fz = float(lam[f][2])
            tilt = None
            if fz > LATE_CONTACT_FORCE_N:
                roll, pitch = self.truth.foot_tilt(f)
                if max(abs(roll), abs(pitch)) > math.radians(TIP_DEG):
                    tilt = (roll, pitch)
            if tilt is None:
                if ep is not None:
                    self._tip_open[f] = None
                    if ep["duration_s"] >= TIP_MIN_S:
                        self.tips.append(ep)
                continue
            if ep is None:
                ep = self._tip_open[f] = {"foot": "left" if f == 0 else "right", "t_start": t, "duration_s": 0.0,
                                          "fz_min": fz, "fz_max": fz,
                                          "pitch_deg": 0.0, "t_pitch": t, "roll_deg": 0.0, "t_roll": t}
            ep["duration_s"] = t - ep["t_start"]
            ep["fz_min"], ep["fz_max"] = min(ep["fz_min"], fz), max(ep["fz_max"], fz)
            for axis, a in (("pitch", tilt[1]), ("roll", tilt[0])):  # the extreme of each axis, signed
                deg = math.degrees(a)
                if abs(deg) > abs(ep[axis + "_deg"]):
                    ep[axis + "_deg"], ep["t_" + axis] = deg, t

    def all_tips(self) -> list[dict]:
        """The tip episodes so far, in start order, with the ones still open that already last TIP_MIN_S."""
        open_ = [dict(e) for e in self._tip_open if e is not None and e["duration_s"] >= TIP_MIN_S]
        return sorted([*self.tips, *open_], key=lambda e: e["t_start"])

    def longest_tip(self, t0: float, t1: float) -> list[dict]:
        """[the longest tip episode that overlaps [t0, t1]] or []: the foot that stood longest on an edge, not the
        last one, which in a fall is often the foot rolling over as the robot goes down (step_off 1 cm, ref: the
        right foot on its outer edge for 750 ms from 8.285 s, then the left one for 124 ms at 9.571 s)."""
        tips = [e for e in self.all_tips() if e["t_start"] + e["duration_s"] >= t0 and e["t_start"] <= t1]
        return [max(tips, key=lambda e: e["duration_s"])] if tips else []

    def _check_estimator(self, s, t: float, g) -> None:
        """Pads that rule (iii) closed (in the enhanced state, not switched, not closed the tick before) must carry
        force within ESTIMATOR_CHECK_S; the ones that do not are `false_closures`, one entry per foot and tick:
        the estimator then reports a contact area the foot does not have (app/cop_calibration.py measures this
        over whole runs)."""
        for f in range(2):
            e = int(g["code_enh"][f])
            new = e & ~self._enh_prev[f] & ~int(g["code_raw"][f])
            self._enh_prev[f] = e
            if not new:
                continue
            for k in range(4):
                if new >> k & 1:
                    self.rule_closures.append((t, f, k))
                    self._closing.append([t, f, k])
        if not self._closing:
            return
        touch = s.sim.pad_forces()
        keep = []
        for ev in self._closing:
            if touch[ev[1], ev[2]] > TOUCH_N:
                continue  # it touched: a true closure
            if t - ev[0] <= ESTIMATOR_CHECK_S:
                keep.append(ev)
                continue
            t0, f, k = ev
            last = self.false_closures[-1] if self.false_closures else None
            if last is not None and last["t"] == t0 and last["foot_index"] == f:
                last["pads"].append(self.pad_name(k))
            else:
                self.false_closures.append({"foot": "left" if f == 0 else "right", "foot_index": f, "t": t0,
                                            "pads": [self.pad_name(k)],
                                            "margin_d": float(s.params["partial.margin_d"])})
        self._closing = keep

    def pad_name(self, k: int) -> str:
        """'front left' ... for pad k of the controller's layout."""
        return self._pad_names[k] if k < len(self._pad_names) else f"pad {k}"

    def unconfirmed_closures(self) -> list[tuple[float, int, int]]:
        """(t, foot, pad) of the rule-(iii) closures still within ESTIMATOR_CHECK_S of their tick, untouched so far
        (a run that ends cannot judge them)."""
        return [(t, f, k) for t, f, k in self._closing]

    def _track_limits(self, p, t: float, dw) -> None:
        """Episodes of a foot's force-control modification Δw (2), (3) clipped at hybrid.max_tilt (|sin γ| of
        either axis) or hybrid.max_dz: the force loop (8) asked for more than the kinematic limit allows (a tilt
        wound up by an infeasible wrench demand, a foot that cannot reach the ground). One tick at the limit
        opens an episode; the first tick off it closes it."""
        lim_t, lim_z = float(p["hybrid.max_tilt"]), float(p["hybrid.max_dz"])
        # Per foot: the tilt at its limit (the larger of |sin γx|, |sin γy|; max() as a comparison, the same value,
        # NaN included) and the height at its limit. One tolist: this runs every tick, live too.
        ats = []
        for sx, sy, dz in dw.tolist():
            ax, ay = abs(sx), abs(sy)
            ats.append((at_limit(ay if ay > ax else ax, lim_t), at_limit(dz, lim_z)))
        if not self._open and not (ats[0][0] or ats[0][1] or ats[1][0] or ats[1][1]):
            return  # nothing open, nothing at a limit (most ticks): no episode to open, extend or close
        for f, (at_tilt, at_dz) in enumerate(ats):
            for what, param, lim, at in (("tilt", "hybrid.max_tilt", lim_t, at_tilt),
                                         ("height", "hybrid.max_dz", lim_z, at_dz)):
                key = (f, what)
                ep = self._open.get(key)
                if ep is not None:
                    ep["duration_s"] = t - ep["t_start"]
                    if not at:
                        del self._open[key]
                elif at:
                    ep = {"foot": "left" if f == 0 else "right", "what": what, "param": param, "limit": lim,
                          "t_start": t, "duration_s": 0.0}
                    self._open[key] = ep
                    self.limits.append(ep)

    def _track_unseen(self, p, t: float, k: int, swing: int, ec: tuple[bool, bool], window, lam_rows,
                      pad_rows) -> None:
        """Episodes for `unseen`: one tick of a swing foot past the first 10 % of its planned swing with its window
        shut, no early contact detected, F_z > early_contact.F_th and a pad closed opens one; the first tick
        without closes it. Only while the early-contact method is on (window None: a recording without it)."""
        if window is None or not p["early_contact.enabled"]:
            return
        th = float(p["early_contact.F_th"])
        for f in range(2):
            hit = (swing == f and self._window_plan[k] and not ec[f] and not window[f] and lam_rows[f][2] > th
                   and any(pad_rows[f]))
            ep = self._unseen_open[f]
            if ep is not None:
                if hit:
                    ep["duration_s"] = t - ep["t_start"]
                    ep["max_fz"] = max(ep["max_fz"], lam_rows[f][2])
                else:
                    self._unseen_open[f] = None
            elif hit:
                ep = {"foot": "left" if f == 0 else "right", "t_start": t, "duration_s": 0.0,
                      "max_fz": float(lam_rows[f][2]),
                      "t_liftoff": t - float(self.pattern.since_liftoff[k, f])}  # its planned lift-off
                self._unseen_open[f] = ep
                self.unseen.append(ep)

    def open_limits(self) -> list[dict]:
        """The limit episodes still open (their foot modification is at its limit now), in `limits` too."""
        return list(self._open.values())

    def _liftoff_figures(self, s, t: float, k: int, lam, incl_rate) -> None:
        """At each planned lift-off (k: the controller's plan sample): measured and planned CoM speed and capture
        point relative to the stance foot; then, over PUSH_OFF_WINDOW_S, the lifting foot's largest F_z."""
        pat = self.pattern
        new_sample, self._k_prev = k != self._k_prev, k  # a held plan clock (hold_for_contact) repeats k
        for c in self._pending:
            c["push_off_n"] = max(c["push_off_n"], float(lam[c["f"]][2]))
        while self._pending and t >= self._pending[0]["t"] + PUSH_OFF_WINDOW_S:
            self.liftoffs.append(self._pending.pop(0))
        if k == 0 or not new_sample:
            return
        before, now = self._contact[k - 1], self._contact[k]  # pat.contact, as Python bools
        for f in range(2):
            if not before[f] and now[f]:  # a planned touchdown: double support begins
                self._L_touchdown = self.truth.angular_momentum(f)[0]
                gap, vz = self.truth.foot_gap(f)
                self.touchdowns.append({"t": t, "f": f, "gap_m": gap, "foot_vz": vz,
                                        "com_vz": float(self.truth.com()[1][2])})
            if before[f] and not now[f]:
                stance = 1 - f
                cp, v, L_pitch, L_roll = self.truth.capture_and_momentum(stance)
                cp_plan, v_plan = planned_capture(pat, k, stance)
                self._pending.append({"t": t, "f": f, "foot": "left" if f == 0 else "right",
                                      "stance": "left" if stance == 0 else "right", "v": float(v),
                                      "v_plan": v_plan, "cp": cp.tolist(), "cp_plan": cp_plan.tolist(),
                                      "pitch_rate_dps": math.degrees(float(incl_rate[1])),
                                      "roll_rate_dps": math.degrees(float(incl_rate[0])),
                                      "L_pitch": L_pitch, "L_roll": L_roll, "dL_pitch_ds": L_pitch - self._L_touchdown,
                                      "push_off_n": float(lam[f][2])})

    def all_liftoffs(self) -> list[dict]:
        """The lift-offs so far, those whose push-off window is still open included."""
        return [*self.liftoffs, *self._pending]

    def late_contact_aftermath(self) -> list[dict]:
        """Each late contact (`late_contacts`) with the first lift-off after its planned touchdown, the one that
        ends that double support: there, the capture point's offset from the stance TCP (forward, and outward:
        away from the other foot) and its excess over the plan's [m], the CoM speed's excess [m/s] and the pitch
        angular momentum's growth over the double support [N m s]. The lift-off keys are None if the run ended
        first. `reproduce` plots these against the delay for every run (fig_late_contacts.png)."""
        lifts = self.all_liftoffs()
        out = []
        for c in self.late_contacts():
            row = {**c, "liftoff_t": None, "cp_forward": None, "cp_outward": None, "cp_excess_forward": None,
                   "cp_excess_outward": None, "v_excess": None, "dL_pitch_ds": None}
            nxt = next((lo for lo in lifts if lo["t"] > c["t_planned"]), None)
            if nxt is not None:
                row.update(liftoff_t=nxt["t"], v_excess=nxt["v"] - nxt["v_plan"], dL_pitch_ds=nxt["dL_pitch_ds"],
                           **liftoff_capture(nxt))
            out.append(row)
        return out

    def held_by_early_contact(self, f: int, t_lo: float, t_td: float, touching: bool, gt: dict | None) -> bool:
        """Is foot f's planned touchdown at t_td [s] held by the early-contact method: caught by the detector since
        its planned lift-off t_lo [s] and still on the ground then (`_on_ground`: `touching`, or its sole within
        ON_GROUND_GAP_M of the ground by the touchdown's ground truth `gt`)? Such a touchdown is not late
        (`late_contacts`, and `app.diagnosis_events` online)."""
        name = "left" if f == 0 else "right"
        return _on_ground(touching, gt) and any(e["foot"] == name and t_lo <= e["t"] <= t_td for e in self.early)

    def late_contacts(self) -> list[dict]:
        """Planned touchdowns whose foot carried LATE_CONTACT_FORCE_N only more than LATE_CONTACT_MIN_S later.

        A touchdown whose foot the early-contact detector caught in the swing before it, and that is still on the
        ground at the planned touchdown (`held_by_early_contact`), is not late: that foot met the ground early and the method
        holds its load at F_z,ec = 30 N on purpose (on the stiff contact every flat touchdown of new was reported
        86 ms late while this asked for a closed pad switch). One that bounced off after its early contact (in the
        air at the planned touchdown) is timed like any other: step_down/ref's right foot, caught at 7.863 s, was in
        the air from 7.97 to 8.14 s and carried 100 N 113 ms after its planned touchdown, and went unreported (found
        in review). `loaded` is False for a foot that had not carried the load when the run ended.

        Remembered until the run goes on (reproduce asks twice per run: the why lines and the late-contact figure)."""
        if not self.fz_hist:
            return []
        key = (len(self.fz_hist), len(self.early), len(self.touchdowns))
        if self._late_cache is None or self._late_cache[0] != key:
            self._late_cache = (key, self._late_contacts())
        return [dict(c) for c in self._late_cache[1]]

    def _late_contacts(self) -> list[dict]:
        """`late_contacts`, computed."""
        from app.scenarios_lola import planned_on_sensor_clock

        h = np.array(self.fz_hist)  # (n, 4): t, Fz_l, Fz_r, the controller's plan sample k
        t_rec, k_rec = h[:, 0], h[:, 3]
        pat, out = self.pattern, []
        td_plan = pat.touchdowns()  # (m, 2) [t, foot], in time order
        td_plan = td_plan[np.rint(td_plan[:, 0] / pat.dt) <= k_rec[-1]]  # those the plan's clock has reached
        td = planned_on_sensor_clock(td_plan, t_rec, k_rec, pat.dt)[:, 0]
        contact = pat.contact.astype(int)
        lifts = []  # per foot: planned lift-offs, on the plan's clock and on the sensor clock
        for f in range(2):
            lp = (np.flatnonzero(np.diff(contact[:, f]) < 0) + 1) * pat.dt
            lifts.append((lp, planned_on_sensor_clock(np.column_stack([lp, np.full(len(lp), f)]), t_rec, k_rec,
                                                      pat.dt)[:, 0]))
        for (t_td_plan, foot), t_td in zip(td_plan.tolist(), td.tolist()):
            f = int(foot)
            name = "left" if f == 0 else "right"
            lp, ls = lifts[f]
            before = lp < t_td_plan
            t_lo = float(ls[before].max()) if before.any() else 0.0
            after = h[t_rec >= t_td]
            if not len(after):
                continue
            gt = next((r for r in self.touchdowns if r["f"] == f and abs(r["t"] - t_td) < 1.5 * pat.dt), None)
            if self.held_by_early_contact(f, t_lo, t_td, bool(after[0, 4 + f]), gt):
                continue
            loaded = np.flatnonzero(after[:, 1 + f] > LATE_CONTACT_FORCE_N)
            delay = float(after[loaded[0], 0] - t_td) if len(loaded) else float(h[-1, 0] - t_td)
            if delay > LATE_CONTACT_MIN_S:
                out.append(late_contact_record(name, t_td, delay, bool(len(loaded)), gt))
        return out

    def saturation(self, t_end: float) -> dict:
        recent = [x for x in self.sat if x[0] >= t_end - DIAG_WINDOW_S]
        if not recent:
            return {}
        return {"tx": float(np.mean([x[1] for x in recent])), "ty": float(np.mean([x[2] for x in recent])),
                "min_pads": int(min(x[3] for x in recent))}

    def causes(self, t_fall: float) -> list[str]:
        """The lines that say why a run fell at a glance: its latest late contact, its latest foot modification at a
        kinematic limit and its longest foot-on-an-edge episode (`longest_tip`), each only if it falls within the
        last `cause_window_s` before `t_fall` [s] (two step times: a late contact seconds before the fall, walked
        off since, is no cause); the late contact's line goes on with the lift-off that ended the double support it
        shortened (capture point and CoM speed against the plan's), if that came before `t_fall`. With none of them
        in the window, the last lift-off before the fall: the capture point and CoM speed against the plan's."""
        lo = t_fall - self.cause_window_s
        late = [c for c in self.late_contacts() if c["t_planned"] >= lo]
        lim = [e for e in self.limits if e["t_start"] + e["duration_s"] >= lo]
        late_lines = summary_lines(late[-1:], [], {})
        if late_lines:  # what the late contact did: the capture point where the double support it shortened ended
            nxt = next((c for c in self.all_liftoffs() if late[-1]["t_planned"] < c["t"] <= t_fall), None)
            if nxt is not None:
                late_lines[0] += (f"; at the planned end of that double support (the {nxt['foot']} foot's lift-off, "
                                  f"t={nxt['t']:.3f} s) the capture point was {_capture_text(nxt)}, CoM "
                                  f"{nxt['v']:.2f} m/s (plan {nxt['v_plan']:.2f})")
        lines = late_lines + limit_lines(lim[-1:]) + tip_lines(self.longest_tip(lo, t_fall))
        if lines:
            return lines
        lifts = [c for c in self.all_liftoffs() if c["t"] <= t_fall]
        head = (f"no late contact, no foot modification at a limit and no foot on an edge in the last "
                f"{self.cause_window_s:.1f} s")
        if not lifts:
            return [head]
        c = lifts[-1]
        return [f"{head}; at the last lift-off ({c['foot']} foot, t={c['t']:.3f} s) the capture point was "
                f"{_capture_text(c)}, CoM {c['v']:.2f} m/s (plan {c['v_plan']:.2f})"]

    def summary(self, t_end: float, fell: bool, last: int | None = None) -> list[str]:
        """Diagnosis lines: late contacts, early contacts and (after a fall) the saturation figures and the last
        lift-off's capture point against the plan's; `last` keeps only the latest `last` late contacts and the
        latest early contact.

        Remembered until the run goes on: the workbench status line asks every 0.25 s once the robot fell."""
        key = (t_end, fell, last, len(self.fz_hist))
        if self._summary is not None and self._summary[0] == key:
            return self._summary[1]
        late, early = self.late_contacts(), self.early
        if last is not None:
            late, early = late[-last:], early[-1:]
        lines = summary_lines(late, early, self.saturation(t_end) if fell else {})
        if fell:  # the latest unseen swing contact, limit and tip episodes and false estimator closure; the last
            # lift-off's capture point
            lines += unseen_lines(self.unseen[-1:])
            lines += limit_lines(self.limits[-1:])
            lines += tip_lines(self.longest_tip(t_end - self.cause_window_s, t_end))
            lines += _estimator_lines(self.false_closures[-1:])
            lines += _liftoff_lines(self.all_liftoffs()[-1:])
        self._summary = (key, lines)
        return lines


def trace(session, start: float | None = None, end: float | None = None, every_ms: float = 10.0) -> TraceResult:
    """Run `session` to its end (or just past `end`) and return the table rows in [start, end] (default: the
    last second before the fall, or of the run) with the diagnosis."""
    if every_ms <= 0:
        raise ValueError(f"--every-ms must be > 0, got {every_ms}")
    every = max(1, round(every_ms * 1e-3 / session.sim.dt))
    obs = FallDiagnosis(session, every)
    session.observers.append(obs)
    res = session.run(until=end)
    stopped = not session.done  # stopped at the window end, before the scenario's end
    t_end, window, rows = window_rows(res, obs.rows, start, end)
    sat = obs.saturation(t_end) if res["status"] == "fell" else {}
    return TraceResult(res, rows, window, obs.late_contacts(), obs.early, sat, stopped, obs.all_liftoffs(),
                       obs.limits, obs.false_closures, obs.all_tips(), obs.unseen)


def window_rows(res: dict, rows: list[list], start: float | None, end: float | None
                ) -> tuple[float, tuple[float, float], list[list]]:
    """(t_end, (lo, hi), the rows in it): t_end the fall or the run's end [s]; the window [start, end], by default
    the last second before t_end. Rows start with their time."""
    t_end = res["fall_time_s"] if res["status"] == "fell" and res.get("fall_time_s") is not None else res["sim_time_s"]
    lo = t_end - 1.0 if start is None else start
    hi = t_end if end is None else end
    if hi < lo:
        raise ValueError(f"trace window is empty: start {lo:.3f} s > end {hi:.3f} s")
    return t_end, (lo, hi), [r for r in rows if lo - 1e-9 <= r[0] <= hi + 1e-9]


def format_table(rows: list[list], columns: list[Column] | None = None) -> str:
    """The rows as a text table under `columns` (default: LOLA's COLUMNS)."""
    columns = COLUMNS if columns is None else columns
    head = []
    for col in columns:
        w = len(col.fmt.format(0.0 if "s" not in col.fmt[-2:] else ""))
        head.append(col.name.rjust(max(w, len(col.name))))
    lines = [" ".join(head)]
    for r in rows:
        cells = []
        for col, v, h in zip(columns, r, head):
            cells.append(col.fmt.format(v).rjust(len(h)))
        lines.append(" ".join(cells))
    return "\n".join(lines)


def write_csv(path: str, rows: list[list], columns: list[Column] | None = None) -> None:
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([c.name for c in (COLUMNS if columns is None else columns)])
        w.writerows(rows)


def main(cmd) -> int:
    """`footlab trace`."""
    from app import cli, scenarios
    from app.sessions import make_session

    if cmd.scenario is None:
        cmd.scenario = "step_down" if cmd.robot == "lola" else "balance"
    sc = scenarios.get(cmd.scenario)
    if sc.robot != cmd.robot:
        raise cli.CliError(f"scenario {cmd.scenario} is for robot {sc.robot}, not {cmd.robot} (`footlab scenarios` "
                           "lists them)")
    cli.check_output(cmd.csv, "--csv")
    if cmd.robot == "hume":
        return _main_hume(cmd)
    sets = cli.parse_sets(cmd.set)
    if sc.custom_run is not None and not sets:  # with --set: one run of the sweep's setup, as the sweep runs it
        raise cli.CliError(f"scenario {cmd.scenario} is a sweep of several runs; trace one of them with its --set "
                           f"values (`footlab run --scenario {cmd.scenario} --json` and reproduce's Runs table list "
                           f"them for every point)")
    session = make_session("lola", cmd.scenario, cmd.variant, sets, seed=cmd.seed,
                           duration=cmd.duration)
    tr = trace(session, cmd.start, cmd.end, cmd.every_ms)
    print(format_table(tr.rows))
    print("\n".join(tr.diagnosis()))
    if cmd.csv:
        write_csv(cmd.csv, tr.rows)
        print(f"table written to {cmd.csv}")
    if cmd.json:
        import json

        print(json.dumps({"result": tr.result, "window_s": list(tr.window), "late_contacts": tr.late_contacts,
                          "early_contacts": tr.early_contacts, "saturation": tr.saturation,
                          "liftoffs": tr.liftoffs, "limits": tr.limits, "false_closures": tr.false_closures,
                          "tips": tr.tips,
                          "columns": [c.name for c in COLUMNS], "n_rows": len(tr.rows)}, default=float))
    return 0


def _main_hume(cmd) -> int:
    """`footlab trace --robot hume` (app/trace_hume.py)."""
    import json

    from app import cli
    from app.sessions import make_session
    from app.trace_hume import COLUMNS as HUME_COLUMNS, trace_hume

    session = make_session("hume", cmd.scenario, cmd.variant, cli.parse_sets(cmd.set), seed=cmd.seed,
                           duration=cmd.duration)
    tr = trace_hume(session, cmd.start, cmd.end, cmd.every_ms)
    r = tr.result
    print(format_table(tr.rows, HUME_COLUMNS))
    print(f"{r['scenario']} [{r['variant']}]: {r['status']}"
          + (f" at t={r['fall_time_s']:.3f} s ({r['fall_reason']})" if r["status"] == "fell" else ""))
    print("\n".join(tr.why))
    if cmd.csv:
        write_csv(cmd.csv, tr.rows, HUME_COLUMNS)
        print(f"table written to {cmd.csv}")
    if cmd.json:
        print(json.dumps({"result": r, "window_s": list(tr.window), "why": tr.why,
                          "episodes": [vars(e) for e in tr.episodes], "columns": [c.name for c in HUME_COLUMNS],
                          "n_rows": len(tr.rows)}, default=float))
    return 0
