"""The time loop: integrator steps in Fortran, effects and output in Python.

* :mod:`~weirsph.solver.stepping`: :class:`Simulation`, a compiled scene's state advanced
  step by step (the Fortran core's steps, the effects between them, the series samples);
* :mod:`~weirsph.solver.health`: the instability detector, the checks of that state that
  raise :class:`InstabilityError`;
* :mod:`~weirsph.solver.walls`: the wall cores, the regions behind the walls' first dummy
  layer that the containment check watches;
* :mod:`~weirsph.solver.orchestration`: a run from its directory's claim to its closed run
  file (:func:`run`, :func:`resume`), its signals, checkpoints, profile and summary line.

The operating system's limits on a run (memory, disk) are :mod:`weirsph.io.system`'s.
"""

from .health import InstabilityError
from .orchestration import SMALL_RUN, RunInterrupted, RunSummary, resume, run, set_threads
from .stepping import SERIES, Simulation

__all__ = ["Simulation", "SERIES", "InstabilityError", "RunInterrupted", "RunSummary", "run", "resume",
           "set_threads", "SMALL_RUN"]
