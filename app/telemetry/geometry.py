"""The robot's links as meshes for rerun, one merged mesh per link in the link frame (app.meshes does the geoms)."""
from __future__ import annotations

from typing import NamedTuple

import numpy as np


class Mesh(NamedTuple):
    """One link's shown geoms merged into one mesh, in the link (body) frame.

    vertices/normals (n, 3) float32, faces (m, 3) uint32, colors (n, 4) uint8 RGBA.
    """

    path: str
    body: int
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    colors: np.ndarray


def flat_shaded(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, normals) with one vertex per face corner and the face normal: sharp edges (boxes)."""
    v = np.asarray(v, float)[np.asarray(f)].reshape(-1, 3)
    n = np.cross(v[1::3] - v[0::3], v[2::3] - v[0::3])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return v.astype(np.float32), np.arange(len(v), dtype=np.uint32).reshape(-1, 3), \
        np.repeat(n, 3, axis=0).astype(np.float32)


def smooth_shaded(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, area-weighted vertex normals): round surfaces (capsules, spheres, meshes)."""
    v, f = np.asarray(v, float), np.asarray(f, np.int64)
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return v.astype(np.float32), f.astype(np.uint32), n.astype(np.float32)


def box_mesh(half: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A centred box with half sizes `half` (3,) [m], flat shaded: (vertices, faces, normals)."""
    import mujoco

    from app import meshes

    return flat_shaded(*meshes.primitive(mujoco.mjtGeom.mjGEOM_BOX, np.asarray(half, float)))


class RobotGeometry:
    """The robot's links that carry shown geoms (groups 0-2, not the world body), one merged mesh per link.

    Attributes:
        body_ids: (nb,) MuJoCo body ids whose world poses are logged.
        body_paths: entity path per link, "world/robot/<body name>".
        meshes: one `Mesh` per link, entity "world/robot/<body>/mesh".
    """

    def __init__(self, model):
        import mujoco

        from app import meshes

        by_body: dict[int, list[int]] = {}
        for g in meshes.shown_geoms(model):
            b = int(model.geom_bodyid[g])
            if b != 0:
                by_body.setdefault(b, []).append(g)
        self.body_ids = np.array(sorted(by_body), dtype=np.int64)
        self.body_paths = [f"world/robot/{model.body(b).name or f'body{b}'}" for b in self.body_ids]
        self.meshes: list[Mesh] = []
        for b, path in zip(self.body_ids, self.body_paths):
            vs, fs, ns, cs, n0 = [], [], [], [], 0
            for g in by_body[int(b)]:
                shade = flat_shaded if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX else smooth_shaded
                v, f, nrm = shade(*meshes.geom_in_body(model, g))
                vs.append(v)
                fs.append(f + n0)
                ns.append(nrm)
                cs.append(np.tile(np.round(meshes.geom_rgba(model, g) * 255).astype(np.uint8), (len(v), 1)))
                n0 += len(v)
            self.meshes.append(Mesh(f"{path}/mesh", int(b), np.concatenate(vs), np.concatenate(fs),
                                    np.concatenate(ns), np.concatenate(cs)))
