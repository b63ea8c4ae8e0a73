"""The paper's mathematics and the world the vehicle moves in: the vehicle's parameters
(:mod:`~armftc.model.params`), kinematics, the simplified 4-DOF model, the 4 x 32 regression
matrix, the reference trajectories, the disturbances, the water (current, sensor noise) and
the 6-DOF hydrodynamic terms derived from the parameters.

Owns no simulation state and draws nothing. May import :mod:`armftc.engine` (whose kernels
evaluate the same formulas) and :mod:`armftc.errors`; nothing else of armftc.
"""
