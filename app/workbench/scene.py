"""The 3-D view: robot meshes, world geoms, the plan, and per frame the pose, overlays and boards.

The scene thread takes a `Snapshot` under the session lock (a few arrays), then sends it outside the lock
inside `server.atomic()`, with `server.flush()` after the block (STACK.md).

See also: `app.meshes` (MuJoCo geoms to meshes), `app.workbench.overlays`, `app.workbench.boards`.
"""
from __future__ import annotations

import re
import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import mujoco
import numpy as np

from app import meshes
from app.workbench.boards import BoardItems
from app.workbench.geometry import mats_to_quats, next_landing, rect_segments
from app.workbench.overlays import FOOT_RGB, PAD_RGB, OverlayDrawing

if TYPE_CHECKING:
    from app.workbench.server import Workbench


@dataclass
class Snapshot:
    """What the scene thread draws, copied under the lock."""

    t: float
    body_pos: np.ndarray
    body_quat: np.ndarray
    pad_pos: np.ndarray
    pad_quat: np.ndarray
    tcp_pos: np.ndarray
    tcp_mat: np.ndarray
    com: np.ndarray
    com_plan: np.ndarray
    geom_force: np.ndarray  # (g, 3) world force on each robot collision geom [N]
    geom_force_at: np.ndarray  # (g, 3) force-weighted contact point
    contact_pts: np.ndarray  # (c, 3)
    signals: dict
    touchdowns: list
    boards: list
    status: str


class Scene(OverlayDrawing, BoardItems):
    """The 3-D view: robot meshes, world geoms, boards with gizmos and the overlays."""

    def __init__(self, wb: Workbench):
        self.wb = wb
        self.srv = wb.server
        self.handles: dict[str, Any] = {}
        self.board_items: dict[str, dict] = {}
        self.robot_drawn: str | None = None
        self.model_seen = None
        self.n_seg: dict[str, int] = {}
        self._tops: dict[tuple[str, int], float] = {}

    # ----- indexing (on each new model) -----
    def _index(self, s: Any) -> None:
        m = s.sim.model
        self.model_seen = m
        self.root = next((int(m.jnt_bodyid[j]) for j in range(m.njnt)
                          if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE), 1)
        pads = []
        for g in range(m.ngeom):
            mt = re.match(r"^([lr])_pad(\d+)$", m.geom(g).name or "")
            if mt:
                pads.append(("lr".index(mt.group(1)), int(mt.group(2)), g))
        self.pads = sorted(pads)
        self.pad_ids = np.array([g for _, _, g in self.pads], int)
        # Each pad is drawn twice: over the pad itself (seen from the side) and as a thin tile on the top of
        # its foot (seen from above, where the sole hides the pads): `pad_lift` [m] up the pad's z axis.
        size = np.array([2.0 * m.geom_size[g] for g in self.pad_ids]).reshape(-1, 3)
        self.pad_size = np.concatenate([size * 1.1 + [0, 0, 0.002], size * [0.8, 0.8, 0.0] + [0, 0, 0.003]])
        self.pad_lift = np.array([self._top_z(m, int(m.geom_bodyid[g])) + 0.0025 - m.geom_pos[g, 2]
                                  for g in self.pad_ids])
        tcps = []
        for name in ("l_tcp", "r_tcp"):
            try:
                tcps.append(m.site(name).id)
            except KeyError:
                pass
        self.tcp_ids = np.array(tcps if len(tcps) == 2 else [], int)
        # CoP and boundaries are drawn on the top of the foot too, `tcp_lift` [m] above the TCP.
        self.tcp_lift = np.array([self._top_z(m, int(m.site_bodyid[i])) + 0.005 - m.site_pos[i, 2]
                                  for i in self.tcp_ids])
        self.coll_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] != 0
                                    and (m.geom_contype[g] or m.geom_conaffinity[g])], int)
        self.coll_index = {int(g): i for i, g in enumerate(self.coll_geoms)}
        if len(self.pad_ids):
            ext = np.array([[abs(m.geom_pos[g, 0]) + m.geom_size[g, 0], abs(m.geom_pos[g, 1]) + m.geom_size[g, 1]]
                            for g in self.pad_ids])
            self.sole_half = tuple(ext.max(axis=0))
        else:
            self.sole_half = (0.11, 0.065)

    def _top_z(self, m: mujoco.MjModel, body: int) -> float:
        """Highest point [m] of a robot body's shown geoms along its own z axis (body frame), cached per robot
        (boards change the model, never the robot)."""
        key = (self.wb.robot, body)
        if key not in self._tops:
            zs = [meshes.geom_in_body(m, g)[0][:, 2].max() for g in meshes.shown_geoms(m) if m.geom_bodyid[g] == body]
            self._tops[key] = float(max(zs)) if zs else 0.0
        return self._tops[key]

    # ----- static parts -----
    def rebuild(self) -> None:
        """(Re)create everything: on start, on a new session, on a robot change."""
        wb = self.wb
        with wb.lock:
            s = wb.session
            self._index(s)
            m = s.sim.model
            robot_meshes = meshes.body_meshes(m) if self.robot_drawn != wb.robot else None
            board_names = {b.name for b in s.terrain.boards}
            planes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0 and m.geom_size[g, 0] == 0
                      and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
            floor_rgb = tuple(int(c * 255) for c in meshes.geom_rgba(m, planes[0])[:3]) if planes else None
            world = meshes.body_meshes(m, include_world=True, exclude=lambda g: (
                m.geom_bodyid[g] != 0 or g in planes or m.geom(g).name in board_names))
            world = [b for b in world if b.body_id == 0]
            pat = getattr(s, "pattern", None)
            steps = np.asarray(pat.footsteps, float).reshape(-1, 3) if pat is not None else np.zeros((0, 3))
            step_feet = np.asarray(pat.footstep_foot, int) if pat is not None else np.zeros(0, int)
            com_path = (np.asarray(pat.com[:: max(1, int(0.02 / pat.dt))], float) if pat is not None
                        else np.zeros((0, 3)))
        if robot_meshes is not None:
            for k in [k for k in self.handles if k.startswith("/robot/")]:
                self.handles.pop(k).remove()
            self.body_ids = np.array([bm.body_id for bm in robot_meshes], int)
            self.robot_names = [f"/robot/{bm.name}" for bm in robot_meshes]
            for bm in robot_meshes:
                self.handles[f"/robot/{bm.name}"] = self.srv.scene.add_mesh_trimesh(
                    f"/robot/{bm.name}", bm.to_trimesh())
            self.robot_drawn = wb.robot
        for k in [k for k in self.handles if k.startswith("/world/") or k.startswith("/plan/")
                  or k.startswith("/ov/")]:
            self.handles.pop(k).remove()
        self.n_seg.clear()
        for bm in world:
            self.handles["/world/static"] = self.srv.scene.add_mesh_trimesh("/world/static", bm.to_trimesh())
        # Infinite planes (the floor) are drawn by the grid's own plane: a 400 m mesh costs software WebGL
        # 50 of its 60 frames per second.
        self.handles["/world/grid"] = self.srv.scene.add_grid(
            "/world/grid", 20.0, 20.0, cell_size=0.1, section_size=1.0, infinite_grid=True, fade_distance=25.0,
            plane_color=floor_rgb or (255, 255, 255), plane_opacity=1.0 if floor_rgb else 0.0, shadow_opacity=0.25,
            position=(0.0, 0.0, -0.0005), cell_color=(175, 180, 185), section_color=(120, 125, 130))
        self._static_plan(steps, step_feet, com_path)
        self._dynamic_handles()

    def _static_plan(self, steps: np.ndarray, step_feet: np.ndarray, com_path: np.ndarray) -> None:
        sc = self.srv.scene
        if len(steps):
            segs = np.concatenate([rect_segments(p, self.sole_half, 0.002) for p in steps])
            cols = np.repeat(np.array([FOOT_RGB[f] for f in step_feet], np.uint8), 4, axis=0)
            cols = np.repeat(cols[:, None, :], 2, axis=1)
            self.handles["/plan/footsteps"] = sc.add_line_segments("/plan/footsteps", segs, cols, thickness=0.007)
        if len(com_path) > 1:
            segs = np.stack([com_path[:-1], com_path[1:]], axis=1)
            self.handles["/plan/com"] = sc.add_line_segments("/plan/com", segs, (150, 60, 200), thickness=0.006)

    def _dynamic_handles(self) -> None:
        sc, h = self.srv.scene, self.handles
        n = len(self.pad_ids)
        if n:
            box_v, box_f = meshes.primitive(mujoco.mjtGeom.mjGEOM_BOX, np.array([0.5, 0.5, 0.5]))
            h["/ov/pads"] = sc.add_batched_meshes_simple(
                "/ov/pads", box_v, box_f, np.tile([1.0, 0, 0, 0], (2 * n, 1)), np.zeros((2 * n, 3)),
                batched_scales=self.pad_size, batched_colors=np.tile(PAD_RGB["open"], (2 * n, 1)).astype(np.uint8),
                cast_shadow=False, receive_shadow=False, lod="off")
        sph_v, sph_f = meshes.primitive(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([1.0, 0, 0]))
        h["/ov/cop"] = sc.add_batched_meshes_simple(
            "/ov/cop", sph_v, sph_f, np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((2, 3)),
            batched_scales=np.zeros(2), batched_colors=np.array([[255, 230, 0], [255, 230, 0]], np.uint8),
            cast_shadow=False, receive_shadow=False, lod="off")
        h["/ov/com"] = sc.add_icosphere("/ov/com", 0.035, (150, 60, 200), cast_shadow=False)
        h["/ov/com_ground"] = sc.add_icosphere("/ov/com_ground", 0.015, (150, 60, 200), cast_shadow=False)
        h["/ov/com_plan"] = sc.add_icosphere("/ov/com_plan", 0.02, (220, 180, 255), cast_shadow=False)
        h["/ov/next"] = sc.add_line_segments("/ov/next", np.zeros((8, 2, 3)), (255, 200, 0), thickness=0.008)

    def _segments(self, key: str, segs: np.ndarray, color: Any, thickness: float, visible: bool) -> None:
        """Line segments whose count changes: padded with zero-length segments to a power-of-two capacity,
        so the page re-creates the node only when the capacity grows (new nodes cost the client much more
        than new points)."""
        segs = np.asarray(segs, np.float32).reshape(-1, 2, 3)
        n = len(segs)
        cap = max(8, self.n_seg.get(key, 0))
        while cap < n:
            cap *= 2
        pad = np.repeat(segs[:1, :1] if n else np.zeros((1, 1, 3), np.float32), 2, axis=1)
        pts = np.concatenate([segs, np.repeat(pad, cap - n, axis=0)])
        if isinstance(color, tuple):
            cols = np.tile(np.array(color, np.uint8), (cap, 2, 1))
        else:
            cols = np.zeros((cap, 2, 3), np.uint8)
            cols[:n] = color
        h = self.handles.get(key)
        if h is None or self.n_seg.get(key) != cap:
            if h is not None:
                h.remove()
            self.handles[key] = self.srv.scene.add_line_segments(key, pts, cols, thickness=thickness,
                                                                 visible=visible)
            self.n_seg[key] = cap
        else:
            h.points = pts
            h.colors = cols
            h.visible = visible

    # ----- per frame -----
    def snapshot(self) -> Snapshot:
        wb = self.wb
        with wb.lock:
            s = wb.session
            m, d = s.sim.model, s.sim.data
            if m is not self.model_seen:
                self._index(s)
            gf = np.zeros((len(self.coll_geoms), 3))
            gp = np.zeros((len(self.coll_geoms), 3))
            pts, f6 = [], np.zeros(6)
            for i in range(d.ncon):
                c = d.contact[i]
                g1, g2 = int(c.geom1), int(c.geom2)
                robot = g2 if g2 in self.coll_index else (g1 if g1 in self.coll_index else None)
                if robot is None:
                    continue
                mujoco.mj_contactForce(m, d, i, f6)
                fw = c.frame.reshape(3, 3).T @ f6[:3]
                if robot == g1:
                    fw = -fw
                j = self.coll_index[robot]
                gf[j] += fw
                gp[j] += max(fw[2], 0.0) * c.pos
                if f6[0] > 1.0:
                    pts.append(c.pos.copy())
            pat = getattr(s, "pattern", None)
            com_plan = np.asarray(pat.com[pat.index(s.t)], float).copy() if pat is not None else np.full(3, np.nan)
            snap = Snapshot(
                t=s.t, body_pos=d.xpos[self.body_ids].copy(), body_quat=d.xquat[self.body_ids].copy(),
                pad_pos=d.geom_xpos[self.pad_ids].copy(), pad_quat=mats_to_quats(d.geom_xmat[self.pad_ids]),
                tcp_pos=d.site_xpos[self.tcp_ids].copy(), tcp_mat=d.site_xmat[self.tcp_ids].copy().reshape(-1, 3, 3),
                com=d.subtree_com[self.root].copy(), com_plan=com_plan,
                geom_force=gf, geom_force_at=gp, contact_pts=np.array(pts).reshape(-1, 3),
                signals=dict(s.controller.signals), touchdowns=[next_landing(s, f) for f in (0, 1)],
                boards=[b.as_dict() for b in s.terrain.boards], status=s.status)
        return snap

    def draw(self) -> None:
        snap = self.snapshot()
        wb, h = self.wb, self.handles
        on = {k: c.value for k, c in wb.overlay_checks.items()}
        with self.srv.atomic():
            for name, pos, quat in zip(self.robot_names, snap.body_pos, snap.body_quat):
                hb = h[name]
                hb.position = pos
                hb.wxyz = quat
            self._draw_pads(snap, on.get("pads", False))
            self._draw_cop(snap, on.get("cop", False))
            self._draw_forces(snap, on.get("forces", False))
            self._draw_support(snap, on.get("support", False))
            self._draw_plan(snap, on.get("footsteps", False), on.get("com", False))
            if wb.robot == "hume":
                self._draw_pip(snap, on.get("pip", False))
            self._sync_boards(snap.boards)
            self._follow(snap)
        self.srv.flush()

    def _follow(self, snap: Snapshot) -> None:
        """Keep each tab's camera target over the robot's root body; the tab's orbit and zoom stay its own."""
        if not len(snap.body_pos) or not self.wb._gui["follow"].value:
            return
        target = snap.body_pos[0, :2]
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")  # a tab just closed
            for c in list(self.srv.get_clients().values()):
                try:
                    shift = target - np.asarray(c.camera.look_at)[:2]
                    if np.linalg.norm(shift) > 2e-3:
                        c.camera.position = np.asarray(c.camera.position) + np.array([shift[0], shift[1], 0.0])
                except Exception:  # noqa: BLE001 - camera not known yet, or the tab is gone
                    pass
