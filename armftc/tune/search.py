"""The search: CMA-ES (pycma) in the unit cube, one generation evaluated as one batch, a
journal that survives Ctrl-C and crashes.

pycma does the optimization (its ``bounds = [0, 1]`` transformation keeps every candidate
inside the cube); this module only feeds it generations, keeps them and resumes them. The
candidates come from pycma's sampler through a seeded ``numpy.random.Generator`` (the
``randn`` option), not from NumPy's global generator, so a pickled strategy resumes with
the very candidates an uninterrupted run draws. The objective of a tuning is deterministic
(every candidate meets the same training vehicles), so pycma's noise handling is not used;
``restarts`` are IPOP restarts (population doubled, from the start point) when pycma's own
termination criteria fire before the budget is spent.

Journal (a folder): ``generations/gen-NNNNNN.parquet``, the rows of each finished
generation (written first, atomically), then ``state.pkl`` (the strategy after that
generation, the counters; replaced atomically). A restart reads ``state.pkl`` and drops any
generation file after it, so nothing finished is lost and nothing half-done is kept.
"""

from __future__ import annotations

import dataclasses
import math
import os
import pickle
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

__all__ = ["Randn", "SearchState", "Journal", "run_search"]


class Randn:
    """pycma's ``randn(lam, n)`` from a seeded generator (picklable, with its state)."""

    def __init__(self, seed: int):
        self.generator = np.random.Generator(np.random.PCG64(seed))

    def __call__(self, *shape):
        return self.generator.standard_normal(shape)


@dataclasses.dataclass
class SearchState:
    """Where a search stands after a generation."""

    es: object                      # the cma.CMAEvolutionStrategy
    generation: int = 0             # generations finished
    evaluations: int = 0            # candidates evaluated
    restart: int = 0                # restarts done
    seconds: float = 0.0            # wall seconds spent in generations (across resumes)
    best: float = math.inf          # best objective so far
    stopped: str = ""               # why pycma stopped the current strategy ("" running)


def _new_es(x0, sigma0: float, popsize: int, seed: int):
    import cma
    opts = {"bounds": [0.0, 1.0], "popsize": int(popsize), "seed": int(seed) + 1,
            "randn": Randn(seed), "verbose": -9}
    es = cma.CMAEvolutionStrategy(list(map(float, x0)), float(sigma0), opts)
    # pycma's (unused, verbose -9) data logger keeps cwd + "outcmaes/": keep the pickled
    # journal free of this machine's paths
    es.logger.name_prefix = "outcmaes/"
    return es


class Journal:
    """The search's folder (module docstring)."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.gens = self.folder / "generations"

    def load(self) -> SearchState | None:
        p = self.folder / "state.pkl"
        if not p.is_file():
            return None
        state = pickle.loads(p.read_bytes())
        for f in self.gens.glob("gen-*.parquet"):      # after the state: not finished
            if int(f.stem.split("-")[1]) >= state.generation:
                f.unlink()
        return state

    def save(self, state: SearchState, rows: list[dict]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq
        self.gens.mkdir(parents=True, exist_ok=True)
        path = self.gens / f"gen-{state.generation - 1:06d}.parquet"
        tmp = path.with_name(path.name + ".tmp")
        pq.write_table(pa.Table.from_pylist(rows), tmp)
        os.replace(tmp, path)
        p = self.folder / "state.pkl"
        tmp = p.with_name("state.pkl.tmp")
        tmp.write_bytes(pickle.dumps(state))
        os.replace(tmp, p)

    def rows(self) -> list[dict]:
        import pyarrow.parquet as pq
        out = []
        for f in sorted(self.gens.glob("gen-*.parquet")):
            out += pq.read_table(f).to_pylist()
        return out


def run_search(evaluate: Callable[[Sequence[np.ndarray]], list[dict]], x0, *,
               sigma0: float = 0.25, popsize: int | None = None, seed: int = 1,
               evaluations: int | None = None, seconds: float | None = None,
               restarts: int = 0, journal: Journal | None = None,
               progress: Callable[[SearchState, list[dict]], None] | None = None) -> list[dict]:
    """Minimize over the unit cube with CMA-ES until the budget (``evaluations``
    candidates, whole generations only, and/or ``seconds`` of wall time) is spent or pycma
    stops with no restart left. ``evaluate(xs)`` returns one row per candidate with its
    "objective" (a finite float). Returns every row of the search (the resumed ones too),
    each with "generation", "evaluation" (its index), "restart" and "x" (the candidate).
    """
    if evaluations is None and seconds is None:
        raise ValueError("run_search: expected a budget (evaluations and/or seconds)")
    dim = len(x0)
    pop0 = popsize if popsize is not None else 4 + int(3 * math.log(dim))
    state = journal.load() if journal is not None else None
    if state is None:
        state = SearchState(es=_new_es(x0, sigma0, pop0, seed))
    history: list[dict] = [] if journal is None else journal.rows()
    while True:
        lam = state.es.popsize
        if evaluations is not None and state.evaluations + lam > evaluations:
            break
        if seconds is not None and state.seconds >= seconds:
            break
        stop = state.es.stop()
        if stop:
            if state.restart >= restarts:
                state.stopped = ", ".join(sorted(stop))
                break
            state.restart += 1
            state.es = _new_es(x0, sigma0, pop0 * 2 ** state.restart, seed + state.restart)
            continue
        t0 = time.perf_counter()
        xs = state.es.ask()
        rows = evaluate(xs)
        fs = [float(r["objective"]) for r in rows]
        if len(fs) != len(xs) or not all(map(math.isfinite, fs)):
            raise ValueError(f"run_search: evaluate must give one finite objective per "
                             f"candidate, got {fs}")
        state.es.tell(xs, fs)
        for i, (x, r) in enumerate(zip(xs, rows)):
            r.update(generation=state.generation, evaluation=state.evaluations + i,
                     restart=state.restart, x=[float(v) for v in x])
        state.generation += 1
        state.evaluations += len(xs)
        state.seconds += time.perf_counter() - t0
        state.best = min(state.best, min(fs))
        if journal is not None:
            journal.save(state, rows)
        history += rows
        if progress is not None:
            progress(state, rows)
    return history
