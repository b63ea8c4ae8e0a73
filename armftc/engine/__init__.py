"""The compiled engine: one implementation of the plants' steps, the control laws, the
references and the disturbances (:mod:`armftc.engine.kernels`), the closed loop of one
vehicle over many steps (:mod:`armftc.engine.loop`), and batches of vehicles
(:mod:`armftc.sim.batch`)."""
