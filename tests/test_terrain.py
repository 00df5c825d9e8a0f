"""models/terrain.py: board geometry in the compiled MuJoCo scene.

Checks that a board's top surface sits at its declared height, that its collision box reaches SKIRT_M below its
bottom (so a thin board is thick for the contact), and that a heavy box dropped fast onto a 1 cm board stays on top
of it instead of tunnelling to the floor. Does not test the robot's contact parameters (tests/test_lola_model.py).
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

from models import LOLA_SCENE
from models.terrain import SKIRT_M, Board, Terrain, build_spec


@pytest.mark.parametrize("height, z0", [(0.01, 0.0), (0.04, 0.0), (0.02, 0.03)])
def test_board_top_at_height_and_skirt_below(height: float, z0: float) -> None:
    t = Terrain()
    t.add(Board(x=1.0, y=0.2, length=0.3, width=0.4, height=height, z0=z0, name="b"))
    m = build_spec(str(LOLA_SCENE), t).compile()
    g = m.geom("b").id
    top = m.geom_pos[g][2] + m.geom_size[g][2]
    bottom = m.geom_pos[g][2] - m.geom_size[g][2]
    assert top == pytest.approx(z0 + height, abs=1e-12)
    assert bottom == pytest.approx(z0 - SKIRT_M, abs=1e-12)
    assert 2 * m.geom_size[g][2] >= 0.05


def _max_sink_mm(mass: float, push: float, v0: float) -> float:
    """Drop a body carrying one robot pad (class `pad`) at v0 onto a 1 cm board, pushed down with `push` [N]
    like a servo-driven swing foot; the deepest penetration into the board in [mm] over 0.3 s."""
    t = Terrain()
    t.add(Board(x=0.0, y=0.0, length=0.5, width=0.5, height=0.01, name="thin"))
    spec = build_spec(str(LOLA_SCENE), t)
    body = spec.worldbody.add_body(name="probe", pos=[0.0, 0.0, 0.0151])
    body.add_freejoint()
    body.add_geom(spec.find_default("pad"), name="probe_pad", mass=mass)
    m = spec.compile()
    d = mujoco.MjData(m)
    probe, half = m.body("probe").id, m.geom_size[m.geom("probe_pad").id][2]
    d.qvel[2] = -v0
    lowest = np.inf
    for _ in range(300):
        d.xfrc_applied[probe, 2] = -push
        mujoco.mj_step(m, d)
        lowest = min(lowest, d.xpos[probe][2] - half)
    return 1000.0 * (0.01 - lowest)


def test_light_pushed_pad_stays_on_thin_board() -> None:
    """1 kg pushed with 600 N: the linear contact used before sank 70 mm (through board and skirt)."""
    assert _max_sink_mm(1.0, 600.0, 0.5) < 15.0


def test_pad_contact_hard_stop_bounds_swing_foot_sink() -> None:
    """A swing-foot-like 2 kg body with 200 N: 4.7 mm with the hard stop, 9.2 mm with the linear contact."""
    assert _max_sink_mm(2.0, 200.0, 0.5) < 6.5
