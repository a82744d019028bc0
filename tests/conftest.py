"""Test configuration: one OpenMP thread unless a test asks for more.

OpenMP threads spin while they wait; on a shared or busy machine a multi-threaded run can
be tens of times slower than a single-threaded one, so the suite runs single-threaded and
the thread-count tests set their counts explicitly (weirsph.set_threads).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402


@pytest.fixture(scope="session")
def serial_sweep(tmp_path_factory):
    """The tiny sweep (helpers.TINY_SWEEP) run once, serially, for every runs test."""
    from helpers import TINY_SWEEP
    from weirsph import runs

    return runs.run_sweep(TINY_SWEEP, tmp_path_factory.mktemp("serial"), serial=True, progress=False)
