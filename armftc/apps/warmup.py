"""Compiling the engine ahead of time, and saying so when it happens.

numba compiles the kernels the first time they run after installing (or after a kernel was
edited) and caches the machine code on disk (beside the package, or numba's user-wide cache
where that is read-only); every later process loads it in a fraction of a second. The first
compile of the closed loop of one law takes tens of seconds on a small machine, during which
a command would otherwise print nothing.

* :func:`compile_notice` prints one line before a run when the loop it is about to use has
  no cached code for this CPU (``compiling the engine, once after installing: ...``);
* ``armftc-warmup`` (``python -m armftc.apps.warmup``) compiles every cached kernel, for
  both built-in laws and every built-in plant, so that no later run waits.
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["is_cached", "compile_notice", "warm_up", "main", "cli"]

#: What the first compile of one law's closed loop, with everything it calls, costs on the
#: project's reference machine (2 cores), in seconds.
FIRST_LOOP_S = 40


def _magic_tuple():
    from numba.core.registry import cpu_target
    return cpu_target.target_context.codegen().magic_tuple()


def is_cached(dispatcher) -> bool | None:
    """Whether numba's on-disk cache holds code of ``dispatcher`` for this CPU and the
    kernel's current source (None: cannot tell, e.g. under NUMBA_DISABLE_JIT)."""
    try:
        cache = dispatcher._cache
        index = cache._cache_file._load_index()   # {} when missing or the source changed
        magic = _magic_tuple()
    except Exception:  # noqa: BLE001 - numba's cache internals moved: do not guess
        return None
    return any(key[1] == magic for key in index)


def _kernels_for(controller) -> list:
    """The cached kernels a run of ``controller`` starts with: the closed loop of a built-in
    law, or the Python loop's plant steps for any other controller (a user's compiled law's
    loop is compiled in every process, and never cached)."""
    from armftc.engine import effects as E
    from armftc.engine.loop import BUILTIN_LOOPS
    loop = BUILTIN_LOOPS.get(getattr(controller, "law", None))
    return [loop] if loop is not None else [E.mj_step_full, E.simplified_step_full]


def compile_notice(controller=None, *, stream=None) -> bool:
    """Print one line on ``stream`` (stderr) if a run of ``controller`` (None: of the
    built-in laws) will compile the engine first; returns whether it did."""
    import numba

    if numba.config.DISABLE_JIT:
        return False
    from armftc.engine import loop as L
    targets = _kernels_for(controller) if controller is not None else \
        [L.closed_loop_armftc, L.closed_loop_rise]
    if all(is_cached(t) is not False for t in targets):
        return False
    print(f"compiling the engine, once after installing: about {FIRST_LOOP_S} s on 2 cores, "
          "then cached (armftc-warmup compiles all of it ahead)",
          file=stream or sys.stderr, flush=True)
    return True


def warm_up(verbose: bool = True) -> float:
    """Run every built-in law on every built-in plant for a few steps, in the compiled loop
    and in the Python loop, so that numba compiles (and caches) all the engine's kernels.
    Returns the wall seconds it took."""
    import armftc
    from armftc.controllers import make_controller
    from armftc.sim.factory import PlantOptions, make_vehicle_plant
    from armftc.vehicles.presets import preset

    t0 = time.perf_counter()
    cases = [(plant, law, engine) for plant in ("simplified", "mujoco-4dof", "mujoco")
             for law in ("armftc", "rise") for engine in ("auto", "python")]
    for vehicle, actuators in (("paper", "ideal"), ("bluerov2-heavy", "thrusters")):
        params = preset(vehicle).params
        for plant_name, law, engine in cases:
            t = time.perf_counter()
            plant, _ = make_vehicle_plant(plant_name, params, dt=1e-3, options=PlantOptions(
                vehicle=vehicle, actuators=actuators, current=(0.1, 0.0, 0.0)))
            armftc.simulate(plant, make_controller(law, params), armftc.Helix(), 0.01,
                            disturbance=armftc.PaperDisturbance(),
                            sensor_noise=armftc.SensorNoise(),
                            run=armftc.RunOptions(engine=engine))
            if verbose:
                print(f"  {vehicle:<15} {actuators:<9} {plant_name:<12} {law:<7} "
                      f"{'compiled' if engine == 'auto' else 'python'} loop: "
                      f"{time.perf_counter() - t:5.1f} s", flush=True)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="armftc-warmup",
        description="Compile armftc's engine now (numba caches it on disk), so that no later "
                    "run waits for it: every built-in law on every built-in plant, in the "
                    "compiled and the Python loop.")
    p.add_argument("--quiet", action="store_true", help="print only the total")
    args = p.parse_args(argv)
    import numba
    if numba.config.DISABLE_JIT:
        raise ValueError("NUMBA_DISABLE_JIT is set: nothing to compile")
    from armftc.engine import loop as L
    before = {name: is_cached(d) for name, d in
              (("ARM-FTC loop", L.closed_loop_armftc), ("RISE loop", L.closed_loop_rise))}
    print("armftc-warmup: " + ", ".join(f"{k} {'cached' if v else 'not cached'}"
                                        for k, v in before.items()), flush=True)
    took = warm_up(verbose=not args.quiet)
    print(f"armftc-warmup: the engine is compiled and cached ({took:.1f} s; cache in "
          f"{L.closed_loop_armftc._cache._cache_path})")
    return 0


def cli() -> None:
    """Console entry point ``armftc-warmup``."""
    from armftc.apps.cli import run_main
    sys.exit(run_main(main))


if __name__ == "__main__":
    cli()
