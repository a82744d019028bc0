"""Transitional alias of :mod:`weirsph.analysis.estimators` (the snapshot probes moved there).

Only the effects' probe monitor still imports ``weirsph.probes``; this module re-exports the
estimators unchanged for it and is removed when that import follows the move.
"""

from .analysis.estimators import *  # noqa: F401,F403
from .analysis.estimators import __all__  # noqa: F401
