"""The engine's codes, one owner for each: what a kind number means to the kernels and
what a status code says. Every module that hands the kernels a kind, or reads a status back,
names it from here.
"""

from __future__ import annotations

#: plant kinds of the closed loop
PLANT_SIMPLIFIED, PLANT_MUJOCO = 0, 1
#: reference kinds (:func:`armftc.engine.kernels.reference`)
REF_HELIX, REF_CONSTANT = 0, 1
#: disturbance kinds (:func:`armftc.engine.kernels.disturbance`)
DIST_NONE, DIST_PAPER = 0, 1

#: status codes the plant steps and the closed loop return
ST_OK, ST_MUJOCO_WARNING, ST_NOT_POSITIVE_DEFINITE = 0, 1, 2
ST_NONFINITE_STATE, ST_NONFINITE_COMMAND, ST_TIME_BACKWARDS = 3, 4, 5
STATUS = {ST_OK: "ok", ST_MUJOCO_WARNING: "MuJoCo warning",
          ST_NOT_POSITIVE_DEFINITE: "mass matrix not positive definite",
          ST_NONFINITE_STATE: "non-finite state", ST_NONFINITE_COMMAND: "non-finite command",
          ST_TIME_BACKWARDS: "time went backwards"}


# ----------------------------------------------------------------------------- bundles
# The closed loop's arguments travel as these named tuples (numba types each field on its
# own, so a bundle costs nothing at run time); every field keeps the meaning its name says
# in armftc.engine.loop.closed_loop.
from collections import namedtuple  # noqa: E402

#: the control steps k0 .. k1 - 1 to run, the rows kept, the clock: ``steps`` (1,) int64 is
#: the plant's step count (its time is steps * dt), advanced by the loop
Span = namedtuple("Span", "k0 k1 n_rows decimation t0 control_dt substeps dt steps")
#: the 4-DOF model's arrays: state [eta, q] (8,), model parameters, RK4 workspace
Simplified = namedtuple("Simplified", "state mp ws")
#: a MuJoCo plant: model and data by address, the body, nv, live views of MjData, the
#: hydrodynamic parameters, the workspace and the environment arrays (armftc.engine.effects)
Mujoco = namedtuple("Mujoco", "model data body nv qvel qfrc_applied qfrc_passive qfrc_bias "
                              "xpos xmat xquat warning hp ws mjx")
#: one plant: its kind (PLANT_*), both kinds' arrays (placeholders for the other), its
#: actuator and current arrays ``fx`` (armftc.engine.effects) and its per-axis limits
PlantArgs = namedtuple("PlantArgs", "kind simplified mujoco fx tau_max")
#: a compiled law's constants and state, the state indices kept in each row (telemetry),
#: where the sliding variable s (4,) starts in the state (-1: none)
LawArgs = namedtuple("LawArgs", "params state tel_idx s_lo")
#: the reference and the disturbance (kind, parameters), and sensor noise on what the law
#: sees (on, sigma and bias, generator state)
Signals = namedtuple("Signals", "ref_kind ref_p dist_kind dist_p noise_on sn sn_rng")
#: where results go: the extra columns' offsets, the reaching threshold, the capsize angle,
#: the rows (row j = k // decimation at rows[j - row0]), the online statistics, scratch (96,)
Outputs = namedtuple("Outputs", "c_ext reach_threshold capsize_rad rows row0 acc buf")
#: a plant's thrusters for the kernels: packed parameters (armftc.engine.effects TP_*), the
#: 6 x n wrench matrix, the allocation's matrix, limits, facet normals and offsets, scratch
ThrusterArrays = namedtuple("ThrusterArrays", "tp B6 Ba lo hi normals offsets work")
#: a plant's effects: the current and its generator, whether thrusters act, their arrays,
#: the set-points (data.ctrl on the MuJoCo plants), the thrusts (data.act there), the
#: achieved wrench (6,), the applied [X, Y, Z, N] (4,) and scratch ``aux``
#: (armftc.engine.effects AUX_*)
Effects = namedtuple("Effects", "cur rng th_on th ctrl act ach tau_a aux")
