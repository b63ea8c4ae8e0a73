"""The vehicles: :class:`~armftc.vehicles.vehicle.Vehicle` (an MJCF model with its
parameters written in), where the package's MJCF files live
(:mod:`~armftc.vehicles.assets`), and the thrusters read from a model's actuators with their
allocation (:mod:`~armftc.vehicles.actuators`).

May import :mod:`armftc.model`, :mod:`armftc.engine` and :mod:`armftc.errors`.
"""

#: Names accepted by ``--actuators``: the per-axis clip (ideal), or the MJCF's thrusters
#: (:class:`~armftc.vehicles.actuators.Thrusters`).
ACTUATORS = ("ideal", "thrusters")
