"""weirsph: 2-D weakly compressible SPH for free-surface hydraulics.

Typical driver script::

    import weirsph
    scene = weirsph.load_scene("hydrostatic_tank", resolution=30)
    result = weirsph.run(scene, out="runs/tank")
    drift = result.energy_drift()

A run started with ``checkpoint_every=SECONDS`` can be continued after a crash or a kill
with ``weirsph.resume("runs/tank")``.
"""

import os as _os

# weirsph's heavy work runs in its own OpenMP threads (set_threads); numpy's OpenBLAS thread
# pool, which weirsph does not use for anything heavy, otherwise starts a thread per core
# that competes for the same cores (2 % of the samples of a two-thread run on two cores).
# Takes effect when weirsph is imported before numpy (the command line always is); an
# explicit OPENBLAS_NUM_THREADS wins.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from .analysis import Frame, Result
from .io.checkpoint import CheckpointError
from .compile import compile_scene
from .io.output import RunFileError
from .scene import Scene, SceneError, builtin_scenes, load_scene
from .solver import InstabilityError, RunInterrupted, Simulation, resume, run, set_threads

__version__ = "0.1.0"
__all__ = [
    "CheckpointError", "Frame", "Result", "Scene", "SceneError", "InstabilityError", "RunInterrupted", "RunFileError",
    "Simulation", "builtin_scenes", "compile_scene", "load_scene", "resume", "run", "set_threads",
]
