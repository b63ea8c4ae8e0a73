"""Cost of a tuning's evaluations: candidates per minute, and the share of the wall time
spent outside the simulation batches.

    python benchmarks/bench_tune.py [--spec scenarios/campaigns/tune_armftc.toml]
                                    [--generations 1] [--threads N]

Evaluates ``--generations`` generations of the spec's population (its own training
vehicles: by default 50 vehicles x 30 s on the 6-DOF plant) exactly as ``armftc-tune``
does (:func:`armftc.tune.run.evaluate_candidates`, candidates drawn by pycma from the start
point), after one short warm-up so that the compiled engine is loaded. Outside the batches
is everything a tuning adds around the simulations: building each candidate's campaign and
its runs (the drawn vehicles, the controllers), classifying and scoring the rows, pycma's
ask and tell. The goal is under 5 %. Timing lives here, never in tests.
"""

from __future__ import annotations

import argparse
import os
import time

from armftc.tune.run import evaluate_candidates
from armftc.tune.search import _new_es
from armftc.tune.spec import TuneSpec, load_tune_spec


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=" ".join(__doc__.split("\n\n")[0].split()))
    ap.add_argument("--spec", default="scenarios/campaigns/tune_armftc.toml")
    ap.add_argument("--generations", type=int, default=1)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    args = ap.parse_args(argv)
    spec = load_tune_spec(args.spec)
    warm = TuneSpec.from_dict({**spec.raw, "draws": 1, "duration": 0.05,
                               "grid": {**spec.raw.get("grid", {})}})
    evaluate_candidates(warm, [warm.x0()], threads=args.threads)
    es = _new_es(spec.x0(), spec.sigma0, spec.population, spec.seed)
    timing: dict = {}
    t0 = time.perf_counter()
    steps = 0
    for _ in range(args.generations):
        xs = es.ask()
        rows = evaluate_candidates(spec, xs, threads=args.threads, timing=timing)
        es.tell(xs, [r["objective"] for r in rows])
        steps += sum(r["steps"] for r in rows)
    wall = time.perf_counter() - t0
    n = args.generations * spec.population
    outside = wall - timing["batch_s"]
    print(f"{n} candidates of {spec.campaign.n_runs} vehicles x {spec.campaign.duration:g} s "
          f"({spec.campaign.grid['plant']}) on {args.threads} threads: {wall:.1f} s, "
          f"{60 * n / wall:.1f} candidates per minute, {steps / wall / 1e6:.3f} M "
          f"vehicle-steps/s")
    print(f"outside the simulation batches: {outside:.2f} s = {100 * outside / wall:.1f} % "
          f"of the wall time (goal: under 5 %)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
