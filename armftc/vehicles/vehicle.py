"""One vehicle description, built once and handed to everything that needs the vehicle.

A :class:`Vehicle` is the MJCF file, its compiled model with the vehicle's parameters
written in, the name of the vehicle's body and the :class:`~armftc.model.params.AUVParams`. The
MuJoCo plant simulates a copy of its model, the Rerun logger draws the hull from its geoms
(:func:`armftc.viz.shapes.hull_shapes`) and the frame renderer draws its scene, so a
``--model`` given once is what the physics, the recording and the frames all show::

    vehicle = Vehicle.load("my_hull.xml")          # or Vehicle.load() for models/auv.xml
    plant = MujocoPlant(vehicle=vehicle)
    logger = RerunLogger(vehicle=vehicle)
    renderer = FrameRenderer(vehicle=vehicle)

Two joint layouts are understood: a free joint (the 6-DOF plant) and x, y, z slides plus a
yaw hinge (the 4-DOF plant). :meth:`Vehicle.set_pose` places the body from a world position
and orientation in either, which is how the renderer draws any plant's states.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import math
from pathlib import Path

import mujoco
import numpy as np

from armftc.vehicles.assets import model_path
from armftc.model.params import AUVParams
from armftc.vehicles.presets import PAPER, preset

__all__ = ["Vehicle", "DEFAULT_MODELS", "BODY", "write_params"]

#: Model file of each plant ``dof`` (inside the package's ``models/``): the paper vehicle's.
DEFAULT_MODELS = PAPER.models

#: Name of the vehicle's body in the MJCF.
BODY = "auv"

_FREE, _SLIDES_AND_YAW = "free", "slides+yaw"


def _compile(path: Path, *, not_simple: str | None = None) -> mujoco.MjModel:
    """A fresh copy of the compiled ``path`` (see :func:`_compiled`)."""
    st = path.stat()
    return copy.copy(_compiled(str(path), st.st_mtime_ns, st.st_size, not_simple))


@functools.lru_cache(maxsize=16)
def _compiled(path: str, mtime_ns: int, size: int, not_simple: str | None) -> mujoco.MjModel:
    """Compile ``path`` once per process and version of the file (a campaign loads the same
    model for every run; compiling is most of the cost of a short run's setup); with
    ``not_simple``, through MjSpec with that body's "simple" flag off, so that an inertial
    frame moved off the body frame after compiling stays valid."""
    try:
        if not_simple is None:
            return mujoco.MjModel.from_xml_path(str(path))
        spec = mujoco.MjSpec.from_file(str(path))
        spec.body(not_simple).simple = 0
        return spec.compile()
    except Exception as exc:  # mujoco raises ValueError with a multi-line XML report
        lines = [line.strip() for line in str(exc).strip().splitlines() if line.strip()]
        # its first line is only "XML parse error 8:"; the cause and the line number follow
        reason = " ".join(lines).replace(": Error=", ": ") if lines else type(exc).__name__
        raise ValueError(f"could not load MJCF model {path}: {reason}") from None


#: the model fields a step reads that removing what only draws must leave unchanged
#: (:func:`physics_model` checks each)
_DYNAMICS_FIELDS = ("body_mass", "body_inertia", "body_ipos", "body_iquat", "body_pos",
                    "body_quat", "body_simple", "body_sameframe", "body_parentid",
                    "body_jntadr", "body_dofadr", "body_subtreemass", "jnt_type", "jnt_axis",
                    "jnt_pos", "jnt_qposadr", "jnt_dofadr", "dof_damping", "dof_armature",
                    "dof_frictionloss", "dof_invweight0", "actuator_trntype",
                    "actuator_trnid", "actuator_gear", "actuator_dyntype", "actuator_dynprm",
                    "actuator_gaintype", "actuator_gainprm", "actuator_biastype",
                    "actuator_biasprm", "actuator_ctrlrange", "actuator_ctrllimited",
                    "actuator_forcerange", "actuator_forcelimited", "site_pos", "site_quat",
                    "site_bodyid", "qpos0")


def physics_model(path: Path, body: str = BODY) -> mujoco.MjModel:
    """A fresh copy of ``path`` compiled without what only draws it: its textures,
    materials, meshes, cameras, lights, and the geoms that cannot act (every geom when the
    model disables contacts, else those that collide with nothing), unless the model takes
    its inertia from its geoms. Sites stay (thrusters act at them). Where removing them
    would change how the model steps (a dynamics field of :data:`_DYNAMICS_FIELDS`, the
    sizes of the state, an option), the full model."""
    st = path.stat()
    return copy.copy(_physics_compiled(str(path), st.st_mtime_ns, st.st_size, body))


@functools.lru_cache(maxsize=16)
def _physics_compiled(path: str, mtime_ns: int, size: int, body: str) -> mujoco.MjModel:
    full = _compiled(path, mtime_ns, size, None)
    b = mujoco.mj_name2id(full, mujoco.mjtObj.mjOBJ_BODY, body)
    not_simple = body if b > 0 and full.body_simple[b] else None
    if not_simple is not None:
        full = _compiled(path, mtime_ns, size, not_simple)
    spec = mujoco.MjSpec.from_file(path)
    if not_simple is not None:
        spec.body(body).simple = 0
    if spec.compiler.inertiafromgeom == mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE:
        return full
    no_contact = bool(full.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT)
    for g in list(spec.geoms):
        if no_contact or (g.contype == 0 and g.conaffinity == 0):
            spec.delete(g)
    for kind in (spec.cameras, spec.lights, spec.textures, spec.materials):
        for e in list(kind):
            spec.delete(e)
    if not len(spec.geoms):
        for e in list(spec.meshes):
            spec.delete(e)
    try:
        m = spec.compile()
    except Exception:       # e.g. a mesh a remaining geom needed: keep the full model
        return full
    same = (m.nq, m.nv, m.nu, m.na, m.nbody, m.njnt, m.nsite) == (
        full.nq, full.nv, full.nu, full.na, full.nbody, full.njnt, full.nsite)
    for name in ("timestep", "gravity", "density", "viscosity", "wind", "magnetic",
                 "integrator", "disableflags", "enableflags"):
        same = same and np.array_equal(np.asarray(getattr(m.opt, name)),
                                       np.asarray(getattr(full.opt, name)))
    for name in _DYNAMICS_FIELDS:
        same = same and np.array_equal(getattr(m, name), getattr(full, name))
    return m if same else full


def write_params(model: mujoco.MjModel, body_id: int, params: AUVParams) -> None:
    """Write the rigid body of ``params`` into a compiled model: mass, inertia and CG of the
    body (principal axes = body axes) and gravity; the body's ``cg`` marker site, where it
    has one, moves to the CG. Run ``mj_setConst`` afterwards for the constants derived from
    them."""
    model.body_mass[body_id] = params.mass
    model.body_inertia[body_id] = params.inertia
    model.body_ipos[body_id] = params.cg
    model.body_iquat[body_id] = (1.0, 0.0, 0.0, 0.0)   # principal axes = body axes
    model.opt.gravity[:] = (0.0, 0.0, -params.gravity)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "cg")
    if site >= 0 and model.site_bodyid[site] == body_id:
        model.site_pos[site] = params.cg


@dataclasses.dataclass(frozen=True, eq=False)
class Vehicle:
    """The vehicle: MJCF ``path``, compiled ``model`` (mass, inertia and CG from ``params``),
    ``body`` name and ``params``. Build it with :meth:`load`."""

    path: Path
    model: mujoco.MjModel
    params: AUVParams
    body: str = BODY

    @classmethod
    def load(cls, model: str | Path | None = None, *, params: AUVParams | None = None,
             dof: int = 6, body: str = BODY) -> "Vehicle":
        """Compile an MJCF file and write ``params`` (default: the paper's vehicle) into it.

        Args:
          model: a bare file name of the package's models, a path on disk, or None for the
            default of ``dof`` (``auv.xml`` for 6, ``auv_4dof.xml`` for 4).
          params: mass, inertia and CG of the body, and gravity.
          dof: which default model None means.
          body: the vehicle's body in the MJCF.

        Raises ValueError for a missing or malformed file, or a model without ``body``.
        """
        if dof not in DEFAULT_MODELS:
            raise ValueError(f"dof: expected 6 (free body) or 4 (slides + yaw hinge), got {dof!r}")
        params = AUVParams() if params is None else params
        if not isinstance(params, AUVParams):
            raise ValueError(f"params: expected AUVParams, got {type(params).__name__}")
        path = model_path(DEFAULT_MODELS[dof] if model is None else model)
        m = _compile(path)
        b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, body)
        if b <= 0:  # -1: none; 0: the world body, which cannot be the vehicle
            raise ValueError(f"model {path} has no body named {body!r}"
                             + (" other than the world" if b == 0 else ""))
        if m.body_simple[b]:
            # A body whose inertia the compiler took at the body frame (no <inertial>, e.g.
            # from its geoms) is compiled "simple": M's structure assumes that frame, and the
            # CG written below would break it (MuJoCo stops with a FatalError, or couples
            # nothing). Compile again with the flag off.
            m = _compile(path, not_simple=body)
        write_params(m, b, params)
        return cls(path=path, model=m, params=params, body=body)

    @classmethod
    def preset(cls, name: str, *, dof: int = 6, params: AUVParams | None = None) -> "Vehicle":
        """A named vehicle (``"paper"``, ``"bluerov2-heavy"``): its MJCF for ``dof`` and
        the preset's parameters (:mod:`armftc.vehicles.presets`; or ``params``, e.g. a drawn
        variation of them)."""
        vp = preset(name)
        if dof not in DEFAULT_MODELS:
            raise ValueError(f"dof: expected 6 (free body) or 4 (slides + yaw hinge), got {dof!r}")
        params = vp.params if params is None else params
        return cls.load(vp.models[dof], params=params, dof=dof)

    def physics_only(self) -> "Vehicle":
        """The same vehicle on a model without what only draws it (see
        :func:`physics_model`): what the lockstep engine and a batch's plants step. It flies
        exactly what this one flies, bit for bit, in a model of a few kilobytes instead of
        megabytes (the skybox texture, the meshes), which N vehicles stepped in turn must
        otherwise share the caches with."""
        m = physics_model(self.path, self.body)
        write_params(m, self.body_id, self.params)
        return dataclasses.replace(self, model=m)

    # ------------------------------------------------------------------ structure
    @functools.cached_property
    def body_id(self) -> int:
        return int(self.model.body(self.body).id)

    def joint_types(self) -> list[int]:
        """mjtJoint types of the joints of the vehicle's body, in order."""
        m, b = self.model, self.body_id
        return [int(m.jnt_type[j]) for j in range(m.njnt) if m.jnt_bodyid[j] == b]

    @functools.cached_property
    def layout(self) -> str | None:
        """"free" (one free joint), "slides+yaw" (x, y, z slides and a yaw hinge through the
        body origin) or None (anything else)."""
        jt = mujoco.mjtJoint
        types, m = self.joint_types(), self.model
        if types == [jt.mjJNT_FREE] and m.nv == 6:
            return _FREE
        if types == [jt.mjJNT_SLIDE] * 3 + [jt.mjJNT_HINGE] and m.nv == 4:
            # q = [u, v, w, r] of the 4-DOF model needs world-axis slides and a vertical
            # hinge through the body origin (so the Jacobians' rate term vanishes too)
            j = m.body_jntadr[self.body_id]
            axes = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
            if np.allclose(m.jnt_axis[j:j + 4], axes) and np.allclose(m.jnt_pos[j + 3], 0.0):
                return _SLIDES_AND_YAW
        return None

    def set_pose(self, data: mujoco.MjData, position, quat) -> None:
        """Write world ``position`` (3,) and orientation ``quat`` [w, x, y, z] into
        ``data.qpos`` (a slides + yaw model keeps only the yaw of ``quat``)."""
        m = self.model
        a = int(m.jnt_qposadr[m.body_jntadr[self.body_id]])
        if self.layout == _FREE:
            data.qpos[a:a + 3] = position
            data.qpos[a + 3:a + 7] = quat
        elif self.layout == _SLIDES_AND_YAW:
            w, x, y, z = (float(v) for v in quat)
            data.qpos[a:a + 3] = position
            data.qpos[a + 3] = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        else:
            raise ValueError(f"model {self.path}: body {self.body!r} needs a free joint, or x, "
                             f"y, z slides and a yaw hinge, to be placed from a pose")

    def __repr__(self) -> str:
        return f"Vehicle({str(self.path)!r}, body={self.body!r}, layout={self.layout!r})"
