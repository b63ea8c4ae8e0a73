"""Running controllers on plants: the one plant factory (:mod:`~armftc.sim.factory`), the
closed loop of one vehicle (:mod:`~armftc.sim.runner`), batches of vehicles on all cores
(:mod:`~armftc.sim.batch`), the metrics and the outcome of a run, and progress reporting.

May import the layers below it (engine, model, vehicles, plants, controllers); never
:mod:`armftc.viz`, :mod:`armftc.campaign` or :mod:`armftc.apps`.
"""
