"""The vehicle's hull as Rerun shapes, from the geoms of its MJCF body.

MuJoCo geom types map to Rerun archetypes: sphere and ellipsoid to ``Ellipsoids3D``, box to
``Boxes3D``, capsule to ``Capsules3D`` (Rerun's capsule starts at its origin and extends
along +z, MuJoCo's is centred), cylinder to ``Cylinders3D`` and mesh to ``Mesh3D``; planes,
height fields and the like are skipped. Poses are expressed in the vehicle body's frame, so
the shapes are logged once, statically, under the entity that carries the body's transform.
"""

from __future__ import annotations

import mujoco
import numpy as np
import rerun as rr

from armftc.vehicles.vehicle import Vehicle

__all__ = ["hull_shapes"]


def _rgb(rgba) -> tuple[int, int, int, int]:
    return tuple(int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba)


def _xyzw(wxyz) -> np.ndarray:
    return np.array([wxyz[1], wxyz[2], wxyz[3], wxyz[0]], dtype=float)


def _rotate(wxyz, v) -> np.ndarray:
    w, x, y, z = wxyz
    q = np.array([x, y, z])
    v = np.asarray(v, dtype=float)
    return v + 2.0 * np.cross(q, np.cross(q, v) + w * v)


def hull_shapes(vehicle: Vehicle) -> list[tuple[str, object]]:
    """Rerun archetypes, in the body frame of the vehicle's body, for the visible geoms
    (group < 3, alpha > 0) of that body and its descendants. Returns (name, archetype)
    pairs to log statically under the hull entity; ValueError if there are none."""
    if not isinstance(vehicle, Vehicle):
        raise ValueError(f"vehicle: expected an armftc.Vehicle, got {type(vehicle).__name__}")
    m = vehicle.model
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    root = vehicle.body_id
    # world pose of the root body, to express geoms in its frame
    r_pos, r_mat = d.xpos[root].copy(), d.xmat[root].reshape(3, 3).copy()

    def in_root(i):
        pos = r_mat.T @ (d.geom_xpos[i] - r_pos)
        mat = r_mat.T @ d.geom_xmat[i].reshape(3, 3)
        q = np.empty(4)
        mujoco.mju_mat2Quat(q, mat.ravel())
        return pos, q

    def descends(b):
        while b != 0:
            if b == root:
                return True
            b = m.body_parentid[b]
        return root == 0

    out: list[tuple[str, object]] = []
    G = mujoco.mjtGeom
    for i in range(m.ngeom):
        if not descends(m.geom_bodyid[i]) or m.geom_group[i] >= 3 or m.geom_rgba[i][3] <= 0:
            continue
        name = m.geom(i).name or f"geom{i}"
        pos, q = in_root(i)
        size, color = m.geom_size[i], [_rgb(m.geom_rgba[i])]
        t = m.geom_type[i]
        if t == G.mjGEOM_SPHERE:
            arch = rr.Ellipsoids3D(centers=[pos], radii=[size[0]], colors=color,
                                   fill_mode="solid")
        elif t == G.mjGEOM_ELLIPSOID:
            arch = rr.Ellipsoids3D(centers=[pos], half_sizes=[size[:3]], quaternions=[_xyzw(q)],
                                   colors=color, fill_mode="solid")
        elif t == G.mjGEOM_BOX:
            arch = rr.Boxes3D(centers=[pos], half_sizes=[size[:3]], quaternions=[_xyzw(q)],
                              colors=color, fill_mode="solid")
        elif t == G.mjGEOM_CAPSULE:  # Rerun: from the origin to length along +z
            start = pos - _rotate(q, [0.0, 0.0, size[1]])
            arch = rr.Capsules3D(translations=[start], lengths=[2 * size[1]], radii=[size[0]],
                                 quaternions=[_xyzw(q)], colors=color)
        elif t == G.mjGEOM_CYLINDER:
            arch = rr.Cylinders3D(centers=[pos], lengths=[2 * size[1]], radii=[size[0]],
                                  quaternions=[_xyzw(q)], colors=color, fill_mode="solid")
        elif t == G.mjGEOM_MESH:
            mid = m.geom_dataid[i]
            v0, nv = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
            f0, nf = m.mesh_faceadr[mid], m.mesh_facenum[mid]
            mat = np.empty(9)
            mujoco.mju_quat2Mat(mat, q)
            verts = m.mesh_vert[v0:v0 + nv] @ mat.reshape(3, 3).T + pos
            arch = rr.Mesh3D(vertex_positions=verts, triangle_indices=m.mesh_face[f0:f0 + nf],
                             albedo_factor=color[0])
        else:
            continue
        out.append((name, arch))
    if not out:
        raise ValueError(f"model {vehicle.path}: body {vehicle.body!r} has no visible geom "
                         f"(group < 3, alpha > 0) to draw the vehicle from")
    return out
