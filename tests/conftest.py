"""Test configuration: one OpenMP thread unless a test asks for more.

OpenMP threads spin while they wait; on a shared or busy machine a multi-threaded run can
be tens of times slower than a single-threaded one, so the suite runs single-threaded and
the thread-count tests set their counts explicitly (weirsph.set_threads).
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
