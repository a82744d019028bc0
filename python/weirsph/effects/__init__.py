"""Effects: the optional physics and bookkeeping a scene switches on, each behind the
:class:`Effect` protocol (:mod:`weirsph.effects.base`), one module per effect.

:data:`REGISTRY` maps an effect's name (as the compiled scene lists it, the run file's
``effects`` parameter writes it and a checkpoint keys its state) to its class;
:func:`build_effects` makes the effects a compiled scene asks for, in the order they run.

Adding an effect: a module here with its class, a subclass of :class:`Effect` (or of
:class:`Term` for a Fortran term without a Python hook, its term named in
:data:`weirsph.effects.base.TERMS`) that declares its name, its place in the run order
(``order``), when a scene switches it on (``enabled``), its scene keys, its Fortran terms and
its record entries; and the module's line in ``meson.build``.  Every module of this package
is imported here, and each class that declares an ``order`` registers itself as it is
defined, so :data:`REGISTRY` and ``compile_scene`` find it; the solver needs no change: it
asks every effect the protocol's questions.
"""

from __future__ import annotations

import importlib
import pkgutil
from types import MappingProxyType

from ..compile import EFFECT_CLASSES
from .base import TERMS, Effect, Term, plain_number
from .gates import Gates
from .inflow import InflowBuffer
from .outflow import OutflowBuffer
from .probes import Probes
from .sinks import Sinks
from .steady_stop import SteadyStop
from .tailwater import TailwaterOutflow
from .terms import CentripetalWallPressure, HydrostaticCorrection, MirroredWallPressure, ThinPlates, WallPressure, WallRepulsion, WallSuction
from .viscosity import LaminarViscosity

# every module of the package, so that each effect class is defined, hence registered
for _module in pkgutil.iter_modules(__path__):
    importlib.import_module(f"{__name__}.{_module.name}")

#: effect name -> class, every registered effect in the order they run
#: (:data:`weirsph.compile.EFFECT_CLASSES`, of which this is a read-only view)
REGISTRY = MappingProxyType(EFFECT_CLASSES)


def build_effects(compiled) -> list[Effect]:
    """The effects ``compiled.effects`` names, built from the compiled scene, in its order
    (the order they run)."""
    unknown = [name for name in compiled.effects if name not in REGISTRY]
    if unknown:
        raise ValueError(f"unknown effects {', '.join(unknown)} (known: {', '.join(REGISTRY)})")
    return [REGISTRY[name](compiled) for name in compiled.effects]


__all__ = [
    "REGISTRY", "TERMS", "CentripetalWallPressure", "Effect", "Gates", "HydrostaticCorrection", "InflowBuffer", "LaminarViscosity", "MirroredWallPressure", "OutflowBuffer", "Probes",
    "Sinks", "SteadyStop", "TailwaterOutflow", "Term", "ThinPlates", "WallPressure", "WallRepulsion", "WallSuction", "build_effects", "plain_number",
]
