"""The compiled engine: numba kernels on plain arrays, one implementation of every plant step,
control law, reference and disturbance, and the closed loop of one vehicle.

Modules by job: :mod:`~armftc.engine.signals` (references, disturbances, small kinematics),
:mod:`~armftc.engine.model4` (the paper's 4-DOF model), :mod:`~armftc.engine.mujoco_step`
(hydrodynamics and the MuJoCo step), :mod:`~armftc.engine.laws` (the regressor, ARM-FTC,
RISE), :mod:`~armftc.engine.effects` (thrusters, current, sensor noise, random numbers),
:mod:`~armftc.engine.allocation`, :mod:`~armftc.engine.loop` (the closed loop),
:mod:`~armftc.engine.layout` (kinds, status codes, the named bundles the kernels take);
:mod:`~armftc.engine.kernels` is the one namespace of the kernels of the first four.

Imports nothing else of armftc: the objects' side of the boundary is :mod:`armftc.sim.adapter`.
"""
