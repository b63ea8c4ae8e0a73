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
