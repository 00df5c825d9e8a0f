"""models/terrain.py: board geometry in the compiled MuJoCo scene.

Checks that a board's top surface sits at its declared height, that its collision box reaches SKIRT_M below its
bottom (so a thin board is thick for the contact), and that a light body with the robot's pad contact, pushed down
like a servo-driven swing foot, stays on a 1 cm board instead of tunnelling to the floor. Does not test the
robot's contact stiffness (tests/test_lola_model.py does).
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


def test_swing_foot_like_pad_stays_on_thin_board() -> None:
    """A 2 kg body carrying one robot pad, pushed with 200 N: it sinks ~9 mm (the mass-scaled contact, see
    models/lola.xml), more than half of a 1 cm board; without the skirt it went through to the floor."""
    assert _max_sink_mm(2.0, 200.0, 0.5) < 10.0
