"""Robust gain tuning: search a controller's gains against the uncertain vehicles of a
campaign (CMA-ES through pycma), then validate the best gains on vehicles the search never
saw (docs/tuning.md).

    from armftc.tune import load_tune_spec, tune
    spec = load_tune_spec("scenarios/campaigns/tune_armftc.toml")
    result = tune(spec, "tune_armftc")     # resumable; best_gains.toml, summary.md, ...
    result.best_gains

Modules: :mod:`~armftc.tune.spec` (the ``[tune]`` table: controller, search space, budget,
objective, validation), :mod:`~armftc.tune.objective` (a candidate's score from its
campaign rows), :mod:`~armftc.tune.search` (the CMA-ES loop, its journal and resume),
:mod:`~armftc.tune.validate` (the validation campaigns, intervals, paired comparisons, the
stability map), :mod:`~armftc.tune.report` (best_gains.toml, summary.md, the convergence
plot, the recording), :mod:`~armftc.tune.run` (all of it, in an output folder).

May import the layers below it (campaign, sim, viz, controllers, ...); never
:mod:`armftc.apps`.
"""

from armftc.tune.objective import Score, score_rows
from armftc.tune.run import TuneResult, tune
from armftc.tune.spec import Dimension, TuneSpec, load_tune_spec

__all__ = ["TuneSpec", "Dimension", "load_tune_spec", "tune", "TuneResult", "Score",
           "score_rows"]
