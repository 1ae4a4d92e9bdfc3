"""Dask: a LocalCluster gives exactly the in-process numbers for the same seed."""

from __future__ import annotations

import distributed
import numpy as np
import pytest

from swingdrive.analysis.tolerance import monte_carlo, monte_carlo_sweep
from swingdrive.design import Design
from swingdrive.exceptions import ConfigError

D = Design()


def test_local_cluster_equals_in_process():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        remote = monte_carlo(D, None, samples=3000, seed=8, step_deg=3.0, chunk_mib=0.1, scheduler=cl.scheduler_address)
        with distributed.Client(cl) as client:
            rigid_remote = monte_carlo(D, None, samples=600, seed=8, step_deg=6.0, combine="rigid", scheduler=client)
    local = monte_carlo(D, None, samples=3000, seed=8, step_deg=3.0, chunk_mib=0.1)
    assert remote.info["chunks"] > 2  # really spread over several tasks
    for key in ("peak_to_peak", "max_abs", "rms", "mean", "order_amplitude"):
        assert np.array_equal(getattr(remote, key), getattr(local, key)), key  # bitwise: same draws, same products
    rigid_local = monte_carlo(D, None, samples=600, seed=8, step_deg=6.0, combine="rigid")
    assert np.array_equal(rigid_remote.peak_to_peak, rigid_local.peak_to_peak)
    assert np.array_equal(rigid_remote.jam, rigid_local.jam)


def test_design_sweep_uses_common_random_numbers():
    designs = [D, Design(swing_coefficient=0.16)]
    a, b = monte_carlo_sweep(designs, None, samples=500, seed=1, step_deg=4.0)
    assert np.array_equal(a.peak_to_peak, monte_carlo(D, None, samples=500, seed=1, step_deg=4.0).peak_to_peak)
    assert not np.array_equal(a.peak_to_peak, b.peak_to_peak)  # the design changes the TE
    # same assemblies on both designs: per-assembly results strongly correlated (common random numbers)
    assert np.corrcoef(a.peak_to_peak, b.peak_to_peak)[0, 1] > 0.8


def test_bad_scheduler_is_a_config_error():
    with pytest.raises(ConfigError, match=r"scheduler='': must be a dask.distributed address"):
        monte_carlo(D, None, samples=10, step_deg=6.0, scheduler="")


def test_streamed_run_on_a_cluster_equals_in_process_and_stops_on_a_callback_error():
    from swingdrive.analysis.tolerance import Cancelled

    kw = dict(samples=3000, seed=8, step_deg=4.0, chunk_mib=0.05, store_limit=500, spec_rad=2.9e-4)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        with distributed.Client(cl) as client:
            remote = monte_carlo(D, None, scheduler=client, **kw)
            calls = []

            def stop(done, total):
                calls.append(done)
                raise Cancelled()

            with pytest.raises(Cancelled):
                monte_carlo(D, None, samples=300_000, seed=8, step_deg=6.0, chunk_mib=0.02, scheduler=client,
                            callback=stop)
            assert len(calls) == 1  # stopped at the first chunk, the queued tasks cancelled
    # bitwise: same blocks merged in the same order, whichever worker computed them
    assert remote.streamed and remote.summary() == monte_carlo(D, None, **kw).summary()
