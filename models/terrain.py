"""Terrain and obstacle builders: boards (boxes) on the floor, added to the MuJoCo scene through MjSpec.

Boards use the scene's `terrain` default class, so they have exactly the floor's contact (solref, solimp,
friction). The controller never learns about them: the pattern generator always plans for flat ground.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np


# Collision boxes reach SKIRT_M below a board's bottom, into the floor (static world geoms do not collide with
# each other). A thin box lets a fast swing foot tunnel: MuJoCo's box contact flips its normal once the
# penetration passes the half thickness, and the swing foot's light effective mass makes the soft contact
# penetrate ~15 mm before it carries load (measured on a 2 cm board: the foot went through it and stood on the
# floor). The skirt keeps the top surface where it was and makes every board at least 5 cm thick.
SKIRT_M = 0.05


@dataclass
class Board:
    """An axis-aligned box on the floor. All in [m], world frame.

    Attributes:
        x, y: centre of the board's footprint.
        length, width: extent along x and y.
        height: top surface height above the floor (0 < height).
        z0: height of the board's bottom (stacked plates use z0 > 0).
        yaw: rotation about z in [rad].
        name: unique geom name.
    """

    x: float
    y: float
    length: float
    width: float
    height: float
    z0: float = 0.0
    yaw: float = 0.0
    name: str = ""

    def validate(self) -> None:
        for key in ("length", "width", "height"):
            v = getattr(self, key)
            if not np.isfinite(v) or v <= 0.0:
                raise ValueError(f"board {self.name or '?'}: {key}={v} must be a positive number of metres")
        if self.height > 0.3:
            raise ValueError(f"board {self.name}: height={self.height} m is above the 0.3 m limit")

    @property
    def half_size(self) -> np.ndarray:
        return np.array([self.length / 2, self.width / 2, self.height / 2])

    @property
    def centre(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z0 + self.height / 2])

    @property
    def geom_half_size(self) -> np.ndarray:
        """Half size of the collision box: the board plus a skirt of SKIRT_M below its bottom (see SKIRT_M)."""
        return np.array([self.length / 2, self.width / 2, (self.height + SKIRT_M) / 2])

    @property
    def geom_centre(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z0 + (self.height - SKIRT_M) / 2])

    def as_dict(self) -> dict:
        return {"name": self.name, "x": self.x, "y": self.y, "length": self.length, "width": self.width,
                "height": self.height, "z0": self.z0, "yaw": self.yaw}


@dataclass
class Terrain:
    """A list of boards. `spec()` builds the scene spec with them.

    Attributes:
        boards: the boards, world frame.
        start_height: height of the ground under the start pose in [m] (a platform the walk starts on); the
            session raises the robot's initial pose by it. The controller is not told.
    """

    boards: list[Board] = field(default_factory=list)
    start_height: float = 0.0

    def add(self, board: Board) -> Board:
        board.validate()
        if not board.name:
            board.name = f"board{len(self.boards)}"
        if any(b.name == board.name for b in self.boards):
            raise ValueError(f"a board named {board.name!r} exists already")
        self.boards.append(board)
        return board


def add_board_geom(spec: mujoco.MjSpec, board: Board) -> None:
    """Add one board geom to `spec` (terrain class, static, world body)."""
    d = spec.find_default("terrain")
    quat = [np.cos(board.yaw / 2), 0.0, 0.0, np.sin(board.yaw / 2)]
    spec.worldbody.add_geom(d, name=board.name, type=mujoco.mjtGeom.mjGEOM_BOX, size=board.geom_half_size.tolist(),
                            pos=board.geom_centre.tolist(), quat=quat, rgba=[0.76, 0.6, 0.42, 1.0])


def build_spec(scene_path: str, terrain: Terrain) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(scene_path))
    for b in terrain.boards:
        add_board_geom(spec, b)
    return spec
