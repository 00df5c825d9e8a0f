"""MJCF geoms -> triangle meshes for the browser workbench (viser), one merged mesh per body.

Every MuJoCo geom type a robot or a scene uses becomes vertices and faces in its geom frame: box, sphere,
capsule, cylinder, ellipsoid, plane (a finite quad; size 0 means infinite and is drawn `plane_half` wide),
height field and mesh. The geoms of one body are merged into one mesh in the body frame with per-vertex
colours, so the viewer moves one handle per body (the pose is `data.xpos`/`data.xquat` of that body).

Colours follow MuJoCo: `geom_rgba`, or the material's `mat_rgba` when the geom has a material and keeps the
default grey. Groups follow MuJoCo's viewer: groups 0-2 are shown by default, 3-5 hidden.

No viser import here: the viewer is in `app/workbench/`; this module is unit-tested on the bundled models.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Iterable

import mujoco
import numpy as np
import trimesh
import trimesh.creation

G = mujoco.mjtGeom
DEFAULT_RGBA = np.array([0.5, 0.5, 0.5, 1.0], np.float32)  # MuJoCo's default geom colour
VISIBLE_GROUPS = (0, 1, 2)


@dataclass
class BodyMesh:
    """All shown geoms of one body, merged, in the body frame.

    Attributes:
        body_id, name: the MuJoCo body.
        vertices: (n, 3) float32 [m], body frame.
        faces: (f, 3) uint32, counter-clockwise seen from outside.
        colors: (n, 4) uint8 RGBA per vertex.
        geom_ids: the geoms merged into it.
    """

    body_id: int
    name: str
    vertices: np.ndarray
    faces: np.ndarray
    colors: np.ndarray
    geom_ids: tuple[int, ...]

    def to_trimesh(self) -> trimesh.Trimesh:
        return trimesh.Trimesh(self.vertices, self.faces, vertex_colors=self.colors, process=False)

    @property
    def opaque(self) -> bool:
        return bool(np.all(self.colors[:, 3] == 255))


def quat_to_mat(wxyz: np.ndarray) -> np.ndarray:
    """(3, 3) rotation of a unit quaternion (w, x, y, z)."""
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(wxyz, float))
    return mat.reshape(3, 3)


def primitive(geom_type: int, size: np.ndarray, plane_half: float = 10.0,
              sphere_subdivisions: int = 2, sections: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) and faces (f, 3) of a primitive geom in its own frame, MuJoCo size conventions.

    Args:
        geom_type: an `mjtGeom` primitive (plane, sphere, capsule, ellipsoid, cylinder, box).
        size: `geom_size` (3,): half sizes for box, radius (+ half length) for sphere/capsule/cylinder,
            radii for ellipsoid, (half x, half y, grid) for plane.
        plane_half: half extent in [m] of a plane whose size is 0 (infinite in MuJoCo).
    """
    s = np.asarray(size, float)
    if geom_type == G.mjGEOM_BOX:
        tm = trimesh.creation.box(extents=2.0 * s[:3])
    elif geom_type == G.mjGEOM_SPHERE:
        tm = trimesh.creation.icosphere(subdivisions=sphere_subdivisions, radius=s[0])
    elif geom_type == G.mjGEOM_ELLIPSOID:
        tm = trimesh.creation.icosphere(subdivisions=sphere_subdivisions, radius=1.0)
        tm.vertices = tm.vertices * s[:3]
    elif geom_type == G.mjGEOM_CAPSULE:
        tm = trimesh.creation.capsule(height=2.0 * s[1], radius=s[0], count=[sections, sections // 2])
    elif geom_type == G.mjGEOM_CYLINDER:
        tm = trimesh.creation.cylinder(radius=s[0], height=2.0 * s[1], sections=sections)
    elif geom_type == G.mjGEOM_PLANE:
        hx = s[0] if s[0] > 0 else plane_half
        hy = s[1] if s[1] > 0 else plane_half
        v = np.array([[-hx, -hy, 0.0], [hx, -hy, 0.0], [hx, hy, 0.0], [-hx, hy, 0.0]])
        return v, np.array([[0, 1, 2], [0, 2, 3]])
    else:
        raise ValueError(f"geom type {geom_type} is not a primitive")
    return np.asarray(tm.vertices, float), np.asarray(tm.faces, np.int64)


def mesh_asset(m: mujoco.MjModel, mesh_id: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a mesh asset, in the mesh frame the compiler produced (geom frame)."""
    va, nv = m.mesh_vertadr[mesh_id], m.mesh_vertnum[mesh_id]
    fa, nf = m.mesh_faceadr[mesh_id], m.mesh_facenum[mesh_id]
    return m.mesh_vert[va:va + nv].astype(float), m.mesh_face[fa:fa + nf].astype(np.int64)


def hfield_asset(m: mujoco.MjModel, hfield_id: int) -> tuple[np.ndarray, np.ndarray]:
    """Top surface of a height field as a triangle grid, geom frame (elevation 0..1 scaled by size[2])."""
    nr, nc = m.hfield_nrow[hfield_id], m.hfield_ncol[hfield_id]
    rx, ry, zt, _ = m.hfield_size[hfield_id]
    adr = m.hfield_adr[hfield_id]
    h = m.hfield_data[adr:adr + nr * nc].reshape(nr, nc)
    xs, ys = np.linspace(-rx, rx, nc), np.linspace(-ry, ry, nr)
    X, Y = np.meshgrid(xs, ys)
    v = np.stack([X.ravel(), Y.ravel(), (h * zt).ravel()], axis=1)
    i = np.arange(nr * nc).reshape(nr, nc)
    a, b, c, d = i[:-1, :-1].ravel(), i[:-1, 1:].ravel(), i[1:, 1:].ravel(), i[1:, :-1].ravel()
    return v, np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])


def geom_mesh(m: mujoco.MjModel, g: int, plane_half: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (n, 3) [m] and faces (f, 3) of geom `g` in its own frame."""
    t = int(m.geom_type[g])
    if t == G.mjGEOM_MESH:
        return mesh_asset(m, int(m.geom_dataid[g]))
    if t == G.mjGEOM_HFIELD:
        return hfield_asset(m, int(m.geom_dataid[g]))
    return primitive(t, m.geom_size[g], plane_half=plane_half)


def geom_rgba(m: mujoco.MjModel, g: int) -> np.ndarray:
    """RGBA in [0, 1] as MuJoCo draws it: the material's colour when the geom keeps the default grey."""
    rgba = m.geom_rgba[g].astype(np.float32)
    mat = int(m.geom_matid[g])
    if mat >= 0 and np.allclose(rgba, DEFAULT_RGBA):
        return m.mat_rgba[mat].astype(np.float32)
    return rgba


def geom_in_body(m: mujoco.MjModel, g: int, plane_half: float = 10.0) -> tuple[np.ndarray, np.ndarray]:
    """Geom `g`'s mesh in its body frame: v_body = R(geom_quat) v_geom + geom_pos."""
    v, f = geom_mesh(m, g, plane_half)
    return v @ quat_to_mat(m.geom_quat[g]).T + m.geom_pos[g], f


def shown_geoms(m: mujoco.MjModel, groups: Iterable[int] = VISIBLE_GROUPS,
                exclude: Callable[[int], bool] | None = None) -> list[int]:
    """Geoms in `groups` with nonzero alpha, not excluded, of a type this module converts."""
    ok_types = {G.mjGEOM_PLANE, G.mjGEOM_HFIELD, G.mjGEOM_SPHERE, G.mjGEOM_CAPSULE, G.mjGEOM_ELLIPSOID,
                G.mjGEOM_CYLINDER, G.mjGEOM_BOX, G.mjGEOM_MESH}
    groups = set(groups)
    return [g for g in range(m.ngeom)
            if int(m.geom_group[g]) in groups and geom_rgba(m, g)[3] > 0 and int(m.geom_type[g]) in ok_types
            and not (exclude is not None and exclude(g))]


def merge(m: mujoco.MjModel, geoms: list[int], plane_half: float = 10.0
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge geoms of one body into (vertices float32, faces uint32, colors uint8 RGBA), body frame."""
    vs, fs, cs, n = [], [], [], 0
    for g in geoms:
        v, f = geom_in_body(m, g, plane_half)
        vs.append(v)
        fs.append(f + n)
        cs.append(np.tile(np.round(geom_rgba(m, g) * 255).astype(np.uint8), (len(v), 1)))
        n += len(v)
    return (np.concatenate(vs).astype(np.float32), np.concatenate(fs).astype(np.uint32),
            np.concatenate(cs))


def body_meshes(m: mujoco.MjModel, groups: Iterable[int] = VISIBLE_GROUPS, include_world: bool = False,
                exclude: Callable[[int], bool] | None = None, plane_half: float = 10.0) -> list[BodyMesh]:
    """One `BodyMesh` per body that has shown geoms (world body 0 only with `include_world`)."""
    by_body: dict[int, list[int]] = {}
    for g in shown_geoms(m, groups, exclude):
        b = int(m.geom_bodyid[g])
        if b == 0 and not include_world:
            continue
        by_body.setdefault(b, []).append(g)
    out = []
    for b, geoms in sorted(by_body.items()):
        v, f, c = merge(m, geoms, plane_half)
        out.append(BodyMesh(b, m.body(b).name, v, f, c, tuple(geoms)))
    return out


def geom_world_aabbs(m: mujoco.MjModel, d: mujoco.MjData, geoms: Iterable[int]) -> np.ndarray:
    """(k, 2, 3) world axis-aligned boxes [min, max] of geoms at the current state, from MuJoCo's
    `geom_aabb` (centre and half sizes in the geom frame) and `geom_xpos`/`geom_xmat`."""
    geoms = list(geoms)
    out = np.zeros((len(geoms), 2, 3))
    for i, g in enumerate(geoms):
        c, h = m.geom_aabb[g, :3], m.geom_aabb[g, 3:]
        R = d.geom_xmat[g].reshape(3, 3)
        cw = d.geom_xpos[g] + R @ c
        hw = np.abs(R) @ h
        out[i] = cw - hw, cw + hw
    return out
