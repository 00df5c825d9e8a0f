"""Tests for app/meshes.py: MJCF geoms -> triangle meshes, checked against MuJoCo's own numbers.

References are independent of the conversion: MuJoCo's compiled `geom_aabb` (each geom's box in its own frame),
its world poses after `mj_forward`, closed-form volumes of the primitives, and the mesh asset MuJoCo compiled.
Runs on the bundled models with no network. Not tested here: how viser draws the meshes (the browser test).
"""
from __future__ import annotations

import numpy as np
import pytest
import mujoco
import trimesh

from app import meshes
from models import MODELS_DIR

G = mujoco.mjtGeom
SCENES = sorted(MODELS_DIR.glob("*_scene.xml"))

ALL_TYPES_XML = """
<mujoco>
  <asset>
    <mesh name="tet" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
    <hfield name="hf" nrow="3" ncol="4" size="0.5 0.4 0.1 0.05" elevation="0 1 0 0  0 0.5 0 0  1 0 0 0"/>
    <material name="red" rgba="1 0 0 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <geom name="hf" type="hfield" hfield="hf" pos="3 0 0"/>
    <body name="b" pos="0 0 1" euler="0.3 0.2 0.1">
      <freejoint/>
      <geom name="box" type="box" size="0.1 0.2 0.3" pos="0.1 0 0" euler="0.5 0 0" rgba="0 1 0 1"/>
      <geom name="sph" type="sphere" size="0.15" pos="0 0.5 0" material="red"/>
      <geom name="cap" type="capsule" fromto="0 0 0 0.3 0.2 0.1" size="0.05"/>
      <geom name="cyl" type="cylinder" size="0.07 0.12" pos="0 -0.5 0"/>
      <geom name="ell" type="ellipsoid" size="0.1 0.2 0.05" pos="0.5 0 0"/>
      <geom name="tet" type="mesh" mesh="tet" pos="-0.5 0 0"/>
      <geom name="hidden" type="box" size="0.1 0.1 0.1" group="3"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def all_types() -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_string(ALL_TYPES_XML)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    return m, d


def world_vertices(m, d, g: int) -> np.ndarray:
    v, _ = meshes.geom_mesh(m, g)
    return v @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]


@pytest.mark.parametrize("name,volume", [
    ("box", 8 * 0.1 * 0.2 * 0.3),
    ("sph", 4 / 3 * np.pi * 0.15 ** 3),
    ("cap", np.pi * 0.05 ** 2 * np.linalg.norm([0.3, 0.2, 0.1]) + 4 / 3 * np.pi * 0.05 ** 3),
    ("cyl", np.pi * 0.07 ** 2 * 0.24),
    ("ell", 4 / 3 * np.pi * 0.1 * 0.2 * 0.05),
])
def test_primitive_volume_matches_closed_form(all_types, name: str, volume: float) -> None:
    m, _ = all_types
    v, f = meshes.geom_mesh(m, m.geom(name).id)
    tm = trimesh.Trimesh(v, f, process=False)
    assert tm.is_watertight
    assert tm.volume > 0, "faces must point outward"
    assert tm.volume == pytest.approx(volume, rel=0.05)


@pytest.mark.parametrize("name", ["box", "sph", "cap", "cyl", "ell", "tet"])
def test_world_vertices_inside_mujoco_aabb(all_types, name: str) -> None:
    """Placed with MuJoCo's world pose, the mesh fills MuJoCo's own bounding box of the geom."""
    m, d = all_types
    g = m.geom(name).id
    vw = world_vertices(m, d, g)
    lo, hi = meshes.geom_world_aabbs(m, d, [g])[0]
    assert np.all(vw >= lo - 1e-6) and np.all(vw <= hi + 1e-6), "float32 mesh vertices"
    # The local box is tight for boxes and meshes: corners coincide.
    local = (vw - d.geom_xpos[g]) @ d.geom_xmat[g].reshape(3, 3)
    c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
    if m.geom_type[g] in (G.mjGEOM_BOX, G.mjGEOM_MESH):
        np.testing.assert_allclose(local.min(0), c - h, atol=1e-6)
        np.testing.assert_allclose(local.max(0), c + h, atol=1e-6)
    else:  # tessellated round shapes: inscribed, within 3 % of the radius
        np.testing.assert_allclose(local.max(0) - local.min(0), 2 * h, rtol=0.03)


def test_mesh_asset_matches_compiled_vertices(all_types) -> None:
    m, _ = all_types
    g = m.geom("tet").id
    v, f = meshes.geom_mesh(m, g)
    np.testing.assert_array_equal(v, m.mesh_vert[m.mesh_vertadr[0]:m.mesh_vertadr[0] + m.mesh_vertnum[0]])
    assert f.shape == (4, 3)


def test_plane_and_hfield(all_types) -> None:
    m, _ = all_types
    v, f = meshes.geom_mesh(m, m.geom("floor").id, plane_half=7.0)
    assert f.shape == (2, 3)
    np.testing.assert_allclose(np.abs(v[:, :2]).max(0), [7.0, 7.0])
    v, f = meshes.geom_mesh(m, m.geom("hf").id)
    assert len(v) == 3 * 4 and len(f) == 2 * 2 * 3
    np.testing.assert_allclose([v[:, 0].min(), v[:, 0].max(), v[:, 1].min(), v[:, 1].max()], [-0.5, 0.5, -0.4, 0.4])
    assert v[:, 2].max() == pytest.approx(0.1)


def test_colours_and_groups(all_types) -> None:
    m, _ = all_types
    bm = meshes.body_meshes(m)
    assert [b.name for b in bm] == ["b"], "world geoms only with include_world"
    b = bm[0]
    names = [m.geom(g).name for g in b.geom_ids]
    assert "hidden" not in names, "group 3 is hidden by default"
    assert np.isin(["box", "sph", "cap", "cyl", "ell", "tet"], names).all()
    # Per-vertex colours: the box is green, the sphere takes its material's red.
    n_box = len(meshes.geom_mesh(m, m.geom("box").id)[0])
    assert tuple(b.colors[0]) == (0, 255, 0, 255)
    assert tuple(b.colors[n_box]) == (255, 0, 0, 255)
    assert b.faces.max() < len(b.vertices) and b.colors.shape == (len(b.vertices), 4)
    world = meshes.body_meshes(m, include_world=True)
    assert world[0].body_id == 0 and len(world[0].geom_ids) == 2


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.name)
def test_bundled_scene_bodies_match_mujoco_pose(scene) -> None:
    """Every body mesh of a bundled robot, placed at the body's world pose, lies in its geoms' MuJoCo boxes."""
    m = mujoco.MjModel.from_xml_path(str(scene))
    d = mujoco.MjData(m)
    d.qpos[:] = m.qpos0 + np.random.default_rng(1).normal(scale=0.2, size=m.nq) * (m.jnt_type[0] != 0)
    mujoco.mj_forward(m, d)
    bms = meshes.body_meshes(m)
    assert len(bms) >= 5
    shown = {g for b in bms for g in b.geom_ids}
    robot_geoms = [g for g in meshes.shown_geoms(m) if m.geom_bodyid[g] != 0]
    assert shown == set(robot_geoms)
    for b in bms:
        R = d.xmat[b.body_id].reshape(3, 3)
        vw = b.vertices.astype(float) @ R.T + d.xpos[b.body_id]
        boxes = meshes.geom_world_aabbs(m, d, b.geom_ids)
        n = 0
        for g, (lo, hi) in zip(b.geom_ids, boxes):
            k = len(meshes.geom_mesh(m, g)[0])
            seg = vw[n:n + k]
            assert np.all(seg >= lo - 1e-5) and np.all(seg <= hi + 1e-5), m.geom(g).name
            n += k
        assert n == len(vw)


def test_lola_pads_are_group_2_and_visuals_group_1() -> None:
    """The workbench colours pads separately; the robot mesh of groups (1,) leaves them out."""
    m = mujoco.MjModel.from_xml_path(str(MODELS_DIR / "lola_scene.xml"))
    visual = {m.geom(g).name for b in meshes.body_meshes(m, groups=(1,)) for g in b.geom_ids}
    assert not any(n.startswith(("l_pad", "r_pad")) for n in visual)
    pads = {m.geom(g).name for b in meshes.body_meshes(m, groups=(2,)) for g in b.geom_ids}
    assert pads == {f"{s}_pad{i}" for s in "lr" for i in range(4)}
