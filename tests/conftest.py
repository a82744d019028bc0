"""Test configuration: one OpenMP thread unless a test asks for more, and the hypothesis
profiles.

OpenMP threads spin while they wait; on a shared or busy machine a multi-threaded run can
be tens of times slower than a single-threaded one, so the suite runs single-threaded and
the thread-count tests set their counts explicitly (weirsph.set_threads).

Hypothesis runs the "ci" profile unless HYPOTHESIS_PROFILE names another: derandomized (the
examples are drawn from a seed derived from each test, so every run tries the same examples
and a failure reproduces on any machine) and without the example database (nothing read
from or written to .hypothesis/ changes what runs).  HYPOTHESIS_PROFILE=dev draws fresh
random examples each run and keeps the database, for exploration.  The per-test settings
(examples, deadlines, health checks) are the tests' own; they inherit derandomize and the
database from the profile loaded here, before the test modules are imported.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def serial_sweep(tmp_path_factory):
    """The tiny sweep (helpers.TINY_SWEEP) run once, serially, for every runs test."""
    from helpers import TINY_SWEEP
    from weirsph import runs

    return runs.run_sweep(TINY_SWEEP, tmp_path_factory.mktemp("serial"), serial=True, progress=False)


#: the modules that take longest (their runs' seconds on one core, measured on the 2-core AMD
#: EPYC), collected first: pytest-xdist's loadscope hands each module to one worker in the
#: order collected, so a long module collected last runs alone at the end (the suite took
#: 923 to 1,028 s with them in alphabetical order, one worker idle for its last minutes)
HEAVY_MODULES = ("test_stability", "test_weir_references", "test_portability", "test_scene_properties",
                 "test_open_boundaries", "test_tank", "test_effects_tailwater", "test_regression",
                 "test_polygon_walls", "test_scene_geometry", "test_plots", "test_studies_dambreak",
                 "test_readme", "test_studies_ogee", "test_cli_answer", "test_io_checkpoint", "test_scene_toml")


def pytest_collection_modifyitems(session, config, items):
    """Longest modules first (:data:`HEAVY_MODULES`), the rest in their order; every worker
    collects the same order, so the distribution stays deterministic."""
    rank = {name: k for k, name in enumerate(HEAVY_MODULES)}
    items.sort(key=lambda item: rank.get(item.module.__name__.rsplit(".", 1)[-1] if item.module else "",
                                         len(HEAVY_MODULES)))
