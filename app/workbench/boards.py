"""Boards under the feet: the Boards tab, the board actions (drop, layout, edit, delete) and their scene items.

A board is refused whole when it would intersect the robot at its current pose. Sizes in [m] (the height
field of the tab in [cm]).

See also: `models.terrain` (the `Board` record and its MJCF geom), `app.workbench.geometry` (layouts, boxes).
"""
from __future__ import annotations

import math
from typing import Any, Callable

import mujoco
import numpy as np
import viser

from app import meshes
from app.workbench.geometry import (FEET, LAYOUTS, board_aabb, foot_index, layout_boards, next_landing,
                                    plan_to_world, planned_to_actual,
                                    overlapping, plan_time)
from models.terrain import Board

BOARD_RGB = (194, 153, 107)


def refresh_derived(s: Any) -> None:
    """`MjSpec.recompile` keeps the state but returns MjData with zero sensordata and no contacts until the
    next step: the next tick's sensors would read a 1 ms drop-out (all pads open, no foot force; enough to
    make Hume fall after a few boards). `mj_forward` recomputes them from the same state."""
    mujoco.mj_forward(s.sim.model, s.sim.data)


class BoardsPanel:
    """Workbench mixin: the Boards tab and the board actions. Uses the Workbench's `server`, `session`,
    `lock`, `_gui`, `guard`, `_user_boards` and `_board_counter`."""

    # ----- GUI ---------------------------------------------------------------------------------------------
    def _build_boards(self) -> None:
        srv, g, G = self.server, self._gui, self.guard
        g["board_h"] = srv.gui.add_slider("height [cm]", 0.1, 8.0, 0.1, 3.0)
        g["board_l"] = srv.gui.add_number("length [m]", 0.30, min=0.05, max=2.0, step=0.01)
        g["board_w"] = srv.gui.add_number("width [m]", 0.20, min=0.05, max=2.0, step=0.01)
        g["drop_l"] = srv.gui.add_button("Drop board under left foot", icon=viser.Icon.ARROW_BAR_TO_DOWN)
        g["drop_r"] = srv.gui.add_button("Drop board under right foot", icon=viser.Icon.ARROW_BAR_TO_DOWN)
        with srv.gui.add_folder("Paper layouts"):
            g["layout"] = srv.gui.add_dropdown("layout", list(LAYOUTS))
            g["layout_foot"] = srv.gui.add_dropdown("foot", list(FEET), initial_value="right")
            g["layout_go"] = srv.gui.add_button("Place layout")
        g["clear_boards"] = srv.gui.add_button("Delete all boards")
        self._boards_folder = srv.gui.add_folder("Boards in the scene")
        with self._boards_folder:
            g["no_boards"] = srv.gui.add_markdown("*none*")
        g["drop_l"].on_click(G(lambda e: self.drop_board(0)))
        g["drop_r"].on_click(G(lambda e: self.drop_board(1)))
        g["layout_go"].on_click(G(lambda e: self.place_layout(g["layout"].value,
                                                              FEET.index(g["layout_foot"].value))))
        g["clear_boards"].on_click(G(lambda e: [self.delete_board(b.name) for b in list(self._user_boards)]))

    # ----- checks ------------------------------------------------------------------------------------------
    def _board_size(self, height: float | None = None, length: float | None = None,
                    width: float | None = None) -> tuple[float, float, float]:
        """Board size [m]: the arguments, else the Boards tab's fields."""
        g = getattr(self, "_gui", {})
        h = height if height is not None else g["board_h"].value / 100.0
        L = length if length is not None else float(g["board_l"].value)
        W = width if width is not None else float(g["board_w"].value)
        if not 0.0 < h <= 0.08:
            raise ValueError(f"board height {h * 100:g} cm is outside 0-8 cm")
        if not (0.05 <= L <= 2.0 and 0.05 <= W <= 2.0):
            raise ValueError(f"board length {L:g} m and width {W:g} m must lie in [0.05, 2] m")
        return h, L, W

    def _robot_boxes(self, s: Any) -> tuple[np.ndarray, list[int]]:
        m, d = s.sim.model, s.sim.data
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
        return meshes.geom_world_aabbs(m, d, geoms), geoms

    def _check_clear(self, s: Any, b: Board, margin: float = 0.003) -> None:
        boxes, geoms = self._robot_boxes(s)
        hit = overlapping(board_aabb(b, margin), boxes)
        if hit.any():
            m = s.sim.model
            names = sorted({m.body(int(m.geom_bodyid[geoms[i]])).name for i in np.flatnonzero(hit)})
            raise ValueError(f"board refused: it would intersect the robot ({', '.join(names[:4])}"
                             f"{', ...' if len(names) > 4 else ''}) at its current pose")

    def _new_name(self, s: Any) -> str:
        taken = {b.name for b in s.terrain.boards}
        while True:
            self._board_counter += 1
            name = f"board{self._board_counter}"
            if name not in taken:
                return name

    # ----- actions (called from callbacks and tests; all take the lock) -------------------------------------
    def add_boards(self, boards: list[Board]) -> list[Board]:
        """Check every board against the robot's current geometry, then add them all (or none)."""
        with self.lock:
            s = self.session
            for b in boards:
                b.validate()
                self._check_clear(s, b)
            for b in boards:
                b.name = b.name or self._new_name(s)
                s.add_board(b)
                self._user_boards.append(b)
            refresh_derived(s)
        return boards

    def drop_board(self, side: int, height: float | None = None, length: float | None = None,
                   width: float | None = None) -> Board:
        """A board where the left (side 0) or right (1) foot lands next: the end of its swing if it swings
        now, else of its next one. Sizes in [m] (default: the Boards tab). Refused if it would hit the robot."""
        h, L, W = self._board_size(height, length, width)
        with self.lock:
            s = self.session
            nxt = next_landing(s, foot_index(s, side))
            if nxt is None:
                raise ValueError(f"board refused: no landing of the {FEET[side]} foot is planned now")
            _, p = nxt
            return self.add_boards([Board(float(p[0]), float(p[1]), L, W, h, yaw=plan_to_world(s)[2])])[0]

    def place_layout(self, kind: str, side: int, height: float | None = None, length: float | None = None,
                     width: float | None = None) -> list[Board]:
        """One of the paper's board layouts (`LAYOUTS`) at the next touchdowns of the left (0) or right (1) foot."""
        h, L, W = self._board_size(height, length, width)
        with self.lock:
            s = self.session
            if getattr(s, "pattern", None) is None:
                raise ValueError("board layouts are placed on a planned walk; this robot plans step by step")
            boards = layout_boards(kind, s.pattern, plan_time(s), foot_index(s, side), h, L, W)
            drift = plan_to_world(s)
            for b in boards:  # where the robot, drifted from its plan, will step
                b.x, b.y = (float(v) for v in planned_to_actual(drift, np.array([b.x, b.y])))
                b.yaw += drift[2]
            return self.add_boards(boards)

    def _find_board(self, s: Any, name: str) -> Board:
        for b in s.terrain.boards:
            if b.name == name:
                return b
        raise ValueError(f"no board named {name!r}")

    def edit_board(self, name: str, x: float | None = None, y: float | None = None, height: float | None = None,
                   length: float | None = None, width: float | None = None) -> Board:
        """Move or resize a board in place: model geom_pos/geom_size (+ rbound and aabb), spec and record."""
        with self.lock:
            s = self.session
            b = self._find_board(s, name)
            new = Board(**{**b.as_dict(), **{k: v for k, v in dict(x=x, y=y, height=height, length=length,
                                                                        width=width).items() if v is not None}})
            new.validate()
            self._check_clear(s, new, margin=0.0)
            m = s.sim.model
            g = m.geom(name).id
            m.geom_pos[g] = new.geom_centre
            m.geom_size[g] = new.geom_half_size
            # mj_setConst would recompute these but also resets qpos (measured): set them by hand.
            m.geom_rbound[g] = float(np.linalg.norm(new.geom_half_size))
            m.geom_aabb[g] = np.concatenate([np.zeros(3), new.geom_half_size])
            spec = getattr(s, "spec", None)
            if spec is not None:
                sg = spec.geom(name)
                sg.pos, sg.size = new.geom_centre.tolist(), new.geom_half_size.tolist()
            for k in ("x", "y", "height", "length", "width"):
                setattr(b, k, getattr(new, k))
            for ub in self._user_boards:
                if ub.name == name:
                    for k in ("x", "y", "height", "length", "width"):
                        setattr(ub, k, getattr(new, k))
            s.events.append((s.t, "board", f"{name} moved to ({b.x:.3f}, {b.y:.3f}) h={b.height:.3f}"))
            return b

    def delete_board(self, name: str) -> None:
        with self.lock:
            s = self.session
            b = self._find_board(s, name)
            if hasattr(s, "remove_board"):
                s.remove_board(name)
            else:
                spec = getattr(s, "spec", None)
                if spec is None:
                    raise ValueError("this session cannot delete boards (no spec)")
                spec.delete(spec.geom(name))
                m, d = spec.recompile(s.sim.model, s.sim.data)
                s.sim.replace_model(m, d)
                s.terrain.boards.remove(b)
                s.events.append((s.t, "board", f"{name} deleted"))
            refresh_derived(s)
            self._user_boards = [u for u in self._user_boards if u.name != name]


class BoardItems:
    """Scene mixin: each board's box, move gizmo and size fields, kept in step with the session's boards.
    Uses the Scene's `wb`, `srv` and `board_items`."""

    def _sync_boards(self, boards: list[dict]) -> None:
        names = {b["name"] for b in boards}
        for name in [n for n in self.board_items if n not in names]:
            for item in self.board_items.pop(name).values():
                if hasattr(item, "remove"):
                    item.remove()
        for b in boards:
            it = self.board_items.get(b["name"])
            if it is None:
                self._add_board_items(b)
            elif it["state"] != b:
                it["box"].position = (b["x"], b["y"], b["z0"] + b["height"] / 2)
                it["box"].dimensions = (b["length"], b["width"], b["height"])
                it["gizmo"].position = (b["x"], b["y"], b["z0"] + b["height"])
                it["state"] = dict(b)
        self.wb._gui["no_boards"].visible = not boards

    def _add_board_items(self, b: dict) -> None:
        wb, sc, name = self.wb, self.srv.scene, b["name"]
        quat = (math.cos(b["yaw"] / 2), 0.0, 0.0, math.sin(b["yaw"] / 2))
        box = sc.add_box(f"/boards/{name}", dimensions=(b["length"], b["width"], b["height"]), color=BOARD_RGB,
                         position=(b["x"], b["y"], b["z0"] + b["height"] / 2), wxyz=quat)
        gizmo = sc.add_transform_controls(f"/gizmos/{name}", scale=0.25, active_axes=(True, True, False),
                                          disable_rotations=True, position=(b["x"], b["y"], b["z0"] + b["height"]))
        with wb._boards_folder:
            folder = self.srv.gui.add_folder(name)
        with folder:
            # a scenario's own boards may exceed the drop limits (step_off's platform is ~4 m long): widen to fit
            h_cm, L, W = round(b["height"] * 100, 2), round(b["length"], 3), round(b["width"], 3)
            hh = self.srv.gui.add_number("height [cm]", h_cm, min=0.1, max=max(8.0, h_cm), step=0.1)
            ll = self.srv.gui.add_number("length [m]", L, min=0.05, max=max(2.0, L), step=0.01)
            ww = self.srv.gui.add_number("width [m]", W, min=0.05, max=max(2.0, W), step=0.01)
            dl = self.srv.gui.add_button(f"Delete {name}", color="red")
        G = wb.guard

        def moved(_e, name=name, gizmo=gizmo):
            try:
                wb.edit_board(name, x=float(gizmo.position[0]), y=float(gizmo.position[1]))
            except ValueError:
                st = self.board_items[name]["state"]
                gizmo.position = (st["x"], st["y"], st["z0"] + st["height"])
                raise

        def sized(field: str, handle: Any, scale: float) -> Callable[[Any], None]:
            def cb(_e) -> None:
                st = self.board_items[name]["state"]
                if abs(float(handle.value) / scale - st[field]) < 1e-12:
                    return
                try:
                    wb.edit_board(name, **{field: float(handle.value) / scale})
                except ValueError:
                    handle.value = round(st[field] * scale, 4)  # refused: the field shows the board again
                    raise
            return G(cb)

        gizmo.on_update(G(moved))
        hh.on_update(sized("height", hh, 100.0))
        ll.on_update(sized("length", ll, 1.0))
        ww.on_update(sized("width", ww, 1.0))
        dl.on_click(G(lambda e: wb.delete_board(name)))
        self.board_items[name] = {"box": box, "gizmo": gizmo, "folder": folder, "state": dict(b)}
