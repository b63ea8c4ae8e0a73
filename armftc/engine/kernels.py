"""The compiled laws: the one implementation of every plant step, control law, reference and
disturbance of armftc.

Each function here is a numba kernel on plain float64 arrays. The Python classes
(:class:`~armftc.plants.MujocoPlant`, :class:`~armftc.plants.SimplifiedPlant`,
:class:`~armftc.controllers.ARMFTC`, :class:`~armftc.controllers.RISE`,
:class:`~armftc.model.references.Helix`, :class:`~armftc.model.disturbances.PaperDisturbance`) call them
one step at a time; the closed loop of :mod:`armftc.engine.loop` calls the same kernels
without returning to Python, for one vehicle (``simulate``) or for each vehicle of a batch.

The arithmetic follows the expressions of the docstrings of those classes term by term and
in the same order (docs/model.md), so that a change of one is a change of all.

Packed arrays (offsets in :mod:`armftc.engine.layout`):

* hydrodynamic parameters ``hp`` (20,): added mass (6), linear (6) and quadratic (6) drag,
  buoyancy B and the displaced mass B / g;
* MuJoCo plant workspace ``ws``: Jacobians, T, b, the coupled solve's buffers, the body
  velocity ``nu6``, the world velocity and the continuous yaw (:func:`mj_workspace_size`);
* ARM-FTC gains ``g`` and state ``cs``; RISE gains and state (``ARMFTC_*``, ``RISE_*``).
"""

from __future__ import annotations

# The kernels live in modules by job; this module is their one namespace (``K.helix``,
# ``K.mj_plant_step``, ``K.armftc_law``), for the plants, the laws and the loop.
from armftc.engine._base import *  # noqa: F401,F403
from armftc.engine._base import _TWO_PI, _jit  # noqa: F401
from armftc.engine.signals import *  # noqa: F401,F403
from armftc.engine.model4 import *  # noqa: F401,F403
from armftc.engine.model4 import _current_at, _eta_dot4  # noqa: F401
from armftc.engine.mujoco_step import *  # noqa: F401,F403
from armftc.engine.mujoco_step import _jacobian  # noqa: F401
from armftc.engine.laws import *  # noqa: F401,F403
from armftc.engine.laws import _sign  # noqa: F401
