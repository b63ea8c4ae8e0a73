"""Shared test fixtures."""

import os

import pytest

if os.environ.get("MUTANT_UNDER_TEST"):
    # mutmut runs the tests once in its own process, then forks a child per mutant: torch's
    # OpenMP team does not survive a fork (the child waits at its barrier until mutmut's
    # timeout, which would count a hang as a kill), so under mutmut torch gets no team
    try:
        import torch
    except ImportError:
        pass
    else:
        torch.set_num_threads(1)

    def _forgive_rerun_the_fork():
        # the recordings the parent's tests left make rr.init in a forked child raise "Fork
        # detected during flush" (Rerun 0.46, in the cleanup of the parent's orphans), which
        # would count every mutant whose tests record as killed: the child skips that cleanup
        try:
            from rerun import bindings
        except ImportError:
            return
        flush = bindings.flush_and_cleanup_orphaned_recordings

        def guarded():
            try:
                flush()
            except RuntimeError as exc:
                if "Fork detected" not in str(exc):
                    raise
        bindings.flush_and_cleanup_orphaned_recordings = guarded

    os.register_at_fork(after_in_child=_forgive_rerun_the_fork)


@pytest.fixture
def strict_rerun():
    """Rerun strict mode (as ``rr.script_setup`` sets it): a malformed log call raises."""
    import rerun as rr

    before = rr.strict_mode()
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(before)


def _replay_campaign(spec):
    """Every run of ``spec`` as the lockstep batch on one thread and on two (the same rows),
    then each row replayed as its single run (its plant, controller, noise and run options
    from :func:`armftc.campaign.run.build_run`): the same metrics. Returns (rows, setups,
    each row's rms_error)."""
    import json

    import armftc
    from armftc.campaign.run import build_run, run_chunk
    runs = list(range(spec.n_runs))
    one, two = run_chunk(spec, runs, threads=1), run_chunk(spec, runs, threads=2)
    assert [r["metrics_json"] for r in one] == [r["metrics_json"] for r in two]
    setups, errors = [], []
    for i, row in enumerate(one):
        s = build_run(spec, i)
        r = armftc.simulate(s.plant, s.controller, s.reference, spec.duration,
                            disturbance=s.disturbance, eta0=s.eta0, sensor_noise=s.noise,
                            run=s.run_options(spec))
        m = json.loads(row["metrics_json"])
        assert m["rms_error"] == r.metrics["rms_error"], i
        setups.append(s)
        errors.append(m["rms_error"])
    return one, setups, errors


@pytest.fixture
def replay_campaign():
    """:func:`_replay_campaign`: a campaign's rows are the same on one and two threads and
    each is its single run's."""
    return _replay_campaign
