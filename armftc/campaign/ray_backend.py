"""The Ray engine of a campaign (``--backend ray``): the same chunks as the local pool, as
Ray tasks on a local Ray instance or a cluster (``address``). armftc must be importable on
every node (``pip install 'armftc[cluster]'`` there).

Ray resubmits a task whose worker died (``max_retries``); the rows, rebuilt from the spec and
the run indices alone, are the same as with the local pool.
"""

from __future__ import annotations

__all__ = ["run_chunks"]


def run_chunks(spec_dict: dict, chunks: list[list[int]], finished, *,
               address: str | None = None, retries: int = 2) -> int:
    """Run ``chunks`` as Ray tasks and hand each chunk's rows to ``finished`` as it comes
    back. Starts (and stops) a local Ray instance unless one is running or ``address``
    names a cluster. Returns the number of chunks retried (Ray does not say: 0)."""
    import ray

    from armftc.campaign.run import run_spec_chunk

    started = False
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 configure_logging=False)
        started = True
    task = ray.remote(max_retries=retries)(run_spec_chunk)
    pending = [task.remote(spec_dict, chunk) for chunk in chunks]
    try:
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                finished(ray.get(ref))
    except BaseException:
        for ref in pending:
            ray.cancel(ref, force=True)
        raise
    finally:
        if started:
            ray.shutdown()
    return 0
