"""The Overlays tab and what it switches: pad states, CoP and boundaries, contact forces, support polygon,
planned footsteps and CoM, Hume's PIP prediction.

Drawn from a `Snapshot` copied under the lock; the controller signals read are "pads_raw", "code_enh",
"cop_foot", "boundaries", "lambda", "lambda_d", "pip_com_path" and "next_footstep" (each where present).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.workbench.geometry import boundary_segments, convex_hull, loop_segments, quat_z_axis, rect_segments

if TYPE_CHECKING:
    from app.workbench.scene import Snapshot

FOOT_RGB = ((30, 90, 230), (220, 40, 30))
PAD_RGB = {"open": (90, 90, 95), "raw": (70, 160, 255), "enh": (255, 160, 0), "both": (40, 190, 70)}


class OverlaysPanel:
    """Workbench mixin: the Overlays tab (one checkbox per overlay, camera follow, the legend)."""

    def _build_overlays(self) -> None:
        srv, g = self.server, self._gui
        legend = (f"pads: <span style='color:rgb{PAD_RGB['both']}'>■</span> raw and enhanced closed · "
                  f"<span style='color:rgb{PAD_RGB['enh']}'>■</span> enhanced only (CoP) · "
                  f"<span style='color:rgb{PAD_RGB['raw']}'>■</span> raw only (closing delay) · "
                  f"<span style='color:rgb{PAD_RGB['open']}'>■</span> open<br>"
                  "forces: light green per pad (1 mm/N, MuJoCo), dark green measured F_z and orange desired "
                  "F_z per foot (0.5 mm/N); CoP yellow, Fig. 10 boundaries magenta; support polygon cyan; "
                  "CoM purple (planned: light purple and the path); next touchdowns yellow")
        self.overlay_checks = {}
        items = [("pads", "Pads: raw / enhanced contact"), ("cop", "CoP per foot and boundaries (Fig. 10)"),
                 ("forces", "Contact forces (measured, desired)"), ("support", "Support polygon"),
                 ("footsteps", "Planned footsteps"), ("com", "CoM and planned CoM"),
                 ("pip", "Hume: PIP-predicted CoM path and next footstep")]
        for key, label in items:
            self.overlay_checks[key] = srv.gui.add_checkbox(label, True)
        g["follow"] = srv.gui.add_checkbox("Camera follows the robot", True)
        self.overlay_checks["pip"].visible = self.robot == "hume"
        srv.gui.add_html(f"<div style='font-size:0.8em'>{legend}</div>")


class OverlayDrawing:
    """Scene mixin: one `_draw_*` per overlay. Uses the Scene's `handles`, `pads`, `pad_lift`, `tcp_lift`,
    `coll_geoms`, `sole_half` and `_segments`."""

    def _draw_pads(self, snap: Snapshot, visible: bool) -> None:
        hp = self.handles.get("/ov/pads")
        if hp is None:
            return
        hp.visible = visible
        if not visible:
            return
        raw = np.asarray(snap.signals.get("pads_raw", np.zeros((2, 4), bool)), bool)
        enh_code = snap.signals.get("code_enh")
        cols = np.zeros((len(self.pads), 3), np.uint8)
        for i, (f, p, _) in enumerate(self.pads):
            r = bool(raw[f, p]) if raw.shape[0] > f and raw.shape[1] > p else False
            e = bool((int(enh_code[f]) >> p) & 1) if enh_code is not None else r
            cols[i] = PAD_RGB["both" if r and e else "enh" if e else "raw" if r else "open"]
        up = np.stack([quat_z_axis(q) for q in snap.pad_quat]) if len(snap.pad_quat) else np.zeros((0, 3))
        hp.batched_positions = np.concatenate([snap.pad_pos, snap.pad_pos + up * self.pad_lift[:, None]])
        hp.batched_wxyzs = np.concatenate([snap.pad_quat, snap.pad_quat])
        hp.batched_colors = np.concatenate([cols, cols])

    def _draw_cop(self, snap: Snapshot, visible: bool) -> None:
        hc = self.handles["/ov/cop"]
        sig = snap.signals
        if not visible or len(snap.tcp_pos) != 2:
            hc.visible = False
            self._segments("/ov/bounds", np.zeros((0, 2, 3)), (255, 60, 200), 0.004, False)
            return
        cop = sig.get("cop_foot")
        if cop is None and "lambda" in sig:  # fallback: CoP about the TCP from the measured wrench
            lam = np.asarray(sig["lambda"], float)
            with np.errstate(divide="ignore", invalid="ignore"):
                cop = np.where(lam[:, 2:3] > 30.0, np.column_stack([-lam[:, 1], lam[:, 0]]) / lam[:, 2:3], np.nan)
        cop = np.full((2, 2), np.nan) if cop is None else np.asarray(cop, float)
        pos, scl = np.zeros((2, 3)), np.zeros(2)
        for f in range(2):
            if np.all(np.isfinite(cop[f])):
                pos[f] = snap.tcp_pos[f] + snap.tcp_mat[f] @ np.array([cop[f, 0], cop[f, 1], self.tcp_lift[f] + 0.003])
                scl[f] = 0.014
        hc.batched_positions, hc.batched_scales, hc.visible = pos, scl, True
        segs = []
        for f, foot_b in enumerate(sig.get("boundaries") or []):
            for seg in boundary_segments(foot_b):
                p3 = np.column_stack([seg, np.full(2, self.tcp_lift[f])])
                segs.append(snap.tcp_pos[f] + p3 @ snap.tcp_mat[f].T)
        self._segments("/ov/bounds", np.array(segs).reshape(-1, 2, 3), (255, 60, 200), 0.004, True)

    def _draw_forces(self, snap: Snapshot, visible: bool) -> None:
        segs, cols = [], []
        if visible:
            for j in range(len(self.coll_geoms)):
                f = snap.geom_force[j]
                if f[2] > 1.0:
                    at = snap.geom_force_at[j] / f[2]
                    segs.append([at, at + 0.001 * f])  # 1 mm per N
                    cols.append([(40, 200, 90)] * 2)
            sig = snap.signals
            if len(snap.tcp_pos) == 2:
                for key, rgb, dx in (("lambda", (0, 130, 60), -0.03), ("lambda_d", (230, 120, 0), 0.03)):
                    if key in sig:
                        lam = np.asarray(sig[key], float)
                        for f in range(2):
                            base = snap.tcp_pos[f] + snap.tcp_mat[f] @ np.array([dx, 0.0, 0.0])
                            segs.append([base, base + np.array([0.0, 0.0, 0.0005 * lam[f, 2]])])  # 0.5 mm per N
                            cols.append([rgb] * 2)
        self._segments("/ov/forces", np.array(segs).reshape(-1, 2, 3),
                       np.array(cols, np.uint8).reshape(-1, 2, 3) if cols else (40, 200, 90), 0.006, visible)

    def _draw_support(self, snap: Snapshot, visible: bool) -> None:
        segs = np.zeros((0, 2, 3))
        if visible and len(snap.contact_pts) >= 3:
            hull = convex_hull(snap.contact_pts[:, :2])
            if len(hull) >= 3:
                segs = loop_segments(hull, float(np.min(snap.contact_pts[:, 2])) + 0.003)
        self._segments("/ov/support", segs, (0, 170, 200), 0.005, visible)

    def _draw_plan(self, snap: Snapshot, footsteps: bool, com: bool) -> None:
        h = self.handles
        if "/plan/footsteps" in h:
            h["/plan/footsteps"].visible = footsteps
        nxt = [rect_segments(td[1], self.sole_half, 0.003) for td in snap.touchdowns if td is not None]
        hn = h["/ov/next"]
        if footsteps and nxt:
            segs = np.concatenate(nxt + [np.zeros((8 - 4 * len(nxt), 2, 3))]) if len(nxt) < 2 else np.concatenate(nxt)
            hn.points = segs.astype(np.float32)
        hn.visible = footsteps and bool(nxt)
        for k in ("/plan/com", "/ov/com", "/ov/com_ground", "/ov/com_plan"):
            if k in h:
                h[k].visible = com
        if com:
            h["/ov/com"].position = snap.com
            h["/ov/com_ground"].position = (snap.com[0], snap.com[1], 0.002)
            planned = bool(np.all(np.isfinite(snap.com_plan)))
            h["/ov/com_plan"].visible = planned
            if planned:
                h["/ov/com_plan"].position = snap.com_plan

    def _draw_pip(self, snap: Snapshot, visible: bool) -> None:
        sig = snap.signals
        path = np.asarray(sig.get("pip_com_path", np.zeros((0, 3))), float).reshape(-1, 3)
        segs = np.stack([path[:-1], path[1:]], axis=1) if len(path) > 1 else np.zeros((0, 2, 3))
        self._segments("/ov/pip", segs, (255, 90, 160), 0.006, visible)
        nf = sig.get("next_footstep")
        segs = rect_segments(np.asarray(nf, float), self.sole_half, 0.004) if nf is not None else np.zeros((0, 2, 3))
        self._segments("/ov/pip_step", segs, (255, 90, 160), 0.008, visible)
