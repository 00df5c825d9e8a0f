"""Pure geometry of the workbench: the plan's next touchdowns, board boxes and layouts, overlay outlines.

No viser and no session state here: every function takes plain arrays or the plan (`pattern`) and returns arrays
or boards, so the browser tests check them directly. Positions in the world frame [m] unless a name says
otherwise.
"""
from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from models.terrain import Board

FEET = ("left", "right")
LAYOUTS = ("heel-only", "toe-only", "step-down", "uneven plate")


# ----- the plan ----------------------------------------------------------------------------------------------
def next_touchdown(pattern: Any, t: float, foot: int) -> tuple[int, np.ndarray] | None:
    """Sample index and planned TCP position (3,) [m] of foot `foot`'s next planned touchdown after `t`:
    the end of its current swing, or of its next one. None when the plan has no touchdown of it left."""
    k = pattern.index(t)
    sw = np.asarray(pattern.swing)
    ends = np.flatnonzero((sw[k:-1] == foot) & (sw[k + 1:] != foot)) + k + 1
    if len(ends) == 0:
        return None
    k_td = int(ends[0])
    return k_td, np.asarray(pattern.foot_pos[k_td, foot], float).copy()


def plan_time(session: Any) -> float:
    """The session's time on its plan's clock: sensor time less the controller's plan hold (LOLA with
    pattern.hold_for_contact; 0 otherwise)."""
    return session.t - float(getattr(session.controller, "plan_hold", 0.0))


def plan_to_world(session: Any) -> tuple[np.ndarray, np.ndarray, float]:
    """How the walking robot sits against its plan: (planned xy, actual xy, yaw difference [rad]) of the foot
    that stands now (the right one in double support). A planned point q is where the robot will put it at
    actual + R(dyaw) (q - planned). The plan is blind and open-loop in heading, so over a long walk the robot
    drifts from it (flat_long: ~5 m sideways in 150 steps); a board dropped at the plan's landing point landed
    beside the foot (found when the browser test's board, dropped 38 s into the walk, was never touched)."""
    pat = session.pattern
    k = pat.index(plan_time(session))
    f = 1 if pat.contact[k, 1] else 0
    pos, yaw = session.sim.tcp_pose(f)
    return np.asarray(pat.foot_pos[k, f, :2], float), pos[:2], yaw


def planned_to_actual(drift: tuple[np.ndarray, np.ndarray, float], q_xy: np.ndarray) -> np.ndarray:
    """A planned ground point (x, y) [m] moved with the robot's drift from its plan (`plan_to_world`'s result)."""
    planned, actual, dyaw = drift
    c, s_ = math.cos(dyaw), math.sin(dyaw)
    dx, dy = np.asarray(q_xy, float)[:2] - planned
    return actual + np.array([c * dx - s_ * dy, s_ * dx + c * dy])


def next_landing(session: Any, foot: int) -> tuple[float, np.ndarray] | None:
    """Time [s] (nan if unknown) and position (3,) [m] where `foot` lands next, robot-agnostic: from the
    planned pattern when the session has one (LOLA), moved with the robot's drift from its plan
    (`planned_to_actual`), else from the controller's "next_footstep" signal for the swinging foot (Hume's PIP
    planner: swing foot = 1 - "stance"). None when there is no landing to come."""
    pattern = getattr(session, "pattern", None)
    if pattern is not None:
        t_plan = plan_time(session)
        nxt = next_touchdown(pattern, t_plan, foot)
        if nxt is None:
            return None
        p = np.array(nxt[1], float)
        if hasattr(getattr(session, "sim", None), "tcp_pose"):  # a simulated robot to measure the drift on
            p[:2] = planned_to_actual(plan_to_world(session), p[:2])
        return nxt[0] * pattern.dt + session.t - t_plan, p
    sig = session.controller.signals
    nf, stance = sig.get("next_footstep"), sig.get("stance")
    if nf is None or stance is None or int(stance) == foot:
        return None
    return float("nan"), np.asarray(nf, float).copy()


def foot_index(session: Any, side: int) -> int:
    """The robot's index of its left (side 0) or right (side 1) foot: the one further to +y or -y now.
    LOLA numbers its feet left 0, right 1; Hume right 0, left 1 (the papers' conventions)."""
    pattern = getattr(session, "pattern", None)
    if pattern is not None:
        y = np.asarray(pattern.foot_pos[pattern.index(plan_time(session)), :, 1])
    else:
        feet = session.controller.signals.get("feet")
        if feet is None:
            return side
        y = np.asarray(feet)[:, 1]
    return int(np.argmax(y)) if side == 0 else int(np.argmin(y))


def touchdowns_after(pattern: Any, t: float) -> list[tuple[int, int, np.ndarray]]:
    """All planned touchdowns after `t` in time order: (sample index, foot, TCP position (3,))."""
    k = pattern.index(t)
    sw = np.asarray(pattern.swing)
    out = []
    for f in (0, 1):
        for e in np.flatnonzero((sw[k:-1] == f) & (sw[k + 1:] != f)) + k + 1:
            out.append((int(e), f, np.asarray(pattern.foot_pos[e, f], float).copy()))
    return sorted(out, key=lambda r: r[0])


# ----- boards ------------------------------------------------------------------------------------------------
def board_aabb(b: Board, margin: float = 0.0) -> np.ndarray:
    """(2, 3) world box [min, max] of a board (yaw included), grown by `margin` [m]."""
    c, s = abs(math.cos(b.yaw)), abs(math.sin(b.yaw))
    hx, hy = c * b.length / 2 + s * b.width / 2, s * b.length / 2 + c * b.width / 2
    lo = np.array([b.x - hx, b.y - hy, b.z0]) - margin
    hi = np.array([b.x + hx, b.y + hy, b.z0 + b.height]) + margin
    return np.stack([lo, hi])


def overlapping(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Mask of the boxes (k, 2, 3) that overlap `box` (2, 3)."""
    if len(boxes) == 0:
        return np.zeros(0, bool)
    return np.all((boxes[:, 0] < box[1]) & (boxes[:, 1] > box[0]), axis=1)


def layout_boards(kind: str, pattern: Any, t: float, foot: int, height: float, length: float,
                  width: float) -> list[Board]:
    """Boards of one of the paper's layouts, placed relative to the next planned touchdowns of `foot`.

    heel-only: the board's front edge under the TCP, so the heel pads land on it and the toe pads in the air.
    toe-only: its rear edge under the TCP. step-down: a platform under the next two touchdowns (one per foot)
    that the robot steps onto unexpectedly and then steps down from. uneven plate: plates of 25-100 % of
    `height` under the next four touchdowns, shifted +-3..6 cm so each one is a partial foothold.
    """
    nxt = next_touchdown(pattern, t, foot)
    if nxt is None:
        raise ValueError(f"the plan has no touchdown of the {FEET[foot]} foot left")
    _, p = nxt
    if kind == "heel-only":
        return [Board(p[0] - length / 2, p[1], length, width, height)]
    if kind == "toe-only":
        return [Board(p[0] + length / 2, p[1], length, width, height)]
    tds = [td for td in touchdowns_after(pattern, t) if td[0] >= nxt[0]]
    if kind == "step-down":
        if len(tds) < 2:
            raise ValueError("the plan has fewer than two touchdowns left")
        xs = [tds[0][2][0], tds[1][2][0]]
        ys = [pattern.foot_pos[tds[0][0], f, 1] for f in (0, 1)]
        x0, x1 = min(xs) - 0.15, max(xs) + 0.15
        y0, y1 = min(ys) - width / 2, max(ys) + width / 2
        return [Board((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0, height)]
    if kind == "uneven plate":
        scale, dx = (1.0, 0.5, 0.75, 0.25), (0.06, -0.06, 0.03, -0.03)
        return [Board(td[2][0] + dx[i], td[2][1], min(length, 0.25), width, max(height * scale[i], 0.002))
                for i, td in enumerate(tds[:4])]
    raise ValueError(f"unknown layout {kind!r}; known: {', '.join(LAYOUTS)}")


# ----- outlines and rotations for the overlays ---------------------------------------------------------------
def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (k, 2) of 2-D points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, float), 6))))
    if len(pts) <= 2:
        return np.array(pts, float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], float)


def loop_segments(poly: np.ndarray, z: float) -> np.ndarray:
    """Closed polygon (k, 2) -> line segments (k, 2, 3) at height z."""
    p3 = np.column_stack([poly, np.full(len(poly), z)])
    return np.stack([p3, np.roll(p3, -1, axis=0)], axis=1)


def rect_segments(centre: np.ndarray, half: tuple[float, float], z: float) -> np.ndarray:
    """Axis-aligned rectangle outline (4, 2, 3) around `centre` (2,) with half sizes (hx, hy)."""
    hx, hy = half
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]) + np.asarray(centre[:2])
    return loop_segments(corners, z)


def boundary_segments(foot_boundaries: Any) -> list[np.ndarray]:
    """Boundary segments (2, 2) [m] in the foot frame from the "boundaries" signal of one foot: a list of
    (2, 2) segments, an (m, 2, 2) array, or `Boundary` records with `.segments`."""
    out = []
    items = foot_boundaries if isinstance(foot_boundaries, (list, tuple)) else [foot_boundaries]
    for it in items:
        seg = getattr(it, "segments", it)
        arr = np.asarray(seg, float)
        if arr.size and arr.size % 4 == 0:
            out.extend(arr.reshape(-1, 2, 2))
    return out


def quat_z_axis(q: np.ndarray) -> np.ndarray:
    """Third column of the rotation of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def mats_to_quats(mats: np.ndarray) -> np.ndarray:
    out = np.zeros((len(mats), 4))
    for i, mat in enumerate(mats):
        mujoco.mju_mat2Quat(out[i], np.asarray(mat, float))
    return out
