"""The Effect protocol: one declared interface for every optional piece of physics or
bookkeeping a compiled scene switches on (METHOD §5-7).

An effect declares itself in its class, and nothing else names it:

  name            its key in the registry, in the run file's ``effects`` parameter and in
                  a checkpoint
  order           its place in the run order, the smallest first (its after_step hook and
                  its series run in it); a class that declares one is registered as it is
                  defined (:func:`weirsph.compile.register_effect`) and listed by
                  ``compile_scene`` whenever
  enabled         (a classmethod) holds for the scene, its particles at t = 0 and its thin
                  plates at t = 0
  scene_keys      the scene keys that are its own (``scene/schema.py``; dotted below a
                  table: ``effects.wall_suction``, ``wall.remove_at``): those ``enabled``
                  reads and those that set it up
  example         for an effect that no built-in scene switches on as it is: a built-in
                  scene and the overrides with which it does (``tests/test_effects_base.py``
                  compiles it)
  particle_fields the per-particle fields of the core's layout that exist for its terms
                  alone (names of :data:`weirsph.core.AUX`); none of today's effects has one

An effect may do any of these, and every one has a default that does nothing, so the
solver asks every effect the same questions and never tests for a hook or a name:

  terms           the Fortran terms of the right-hand side it switches on (:data:`TERMS`);
                  a pure Fortran term (wall pressure, thin plates, the hydrostatic
                  correction, the wall repulsion) is an effect with this, its record entries
                  and its declarations, and no hook
  optional_terms  terms an instance adds to its ``terms`` where its scene asks for them
  record          the entries of the core's parameter record its terms read, by name
                  (fortran/parameters.f90: a term's own constants, e.g. a viscosity; the
                  record's shared constants dx, rho0, c0, gx, gz come from the compiled
                  scene's parameters)
  adds_energy     whether energy enters the scene through it (an inflow): the energy-growth
                  check runs only when no effect adds energy
  start           puts its initial particles into the simulation's store at t = 0
  after_step      acts on the store after every step (change kinds, add, delete particles)
  series_names,   the /series it samples (names; widths of the 2-D ones; constant arrays
  series_widths,  written once, such as a profile's elevations)
  constants
  sample          one row of those series
  observe         sees each sampled /series row, after the loop's health checks
  stop_requested  True once it asks the loop to end the run (the steady stop)
  run_attributes  attributes it adds to the run file when the run ends
  next_event      the next time [s] the loop must step to exactly (a gate's removal)
  injected,       particles it has created and removed, for the bookkeeping
  deleted         injected - deleted = present - initial
  state_dict,     everything of it that changes during a run (what a checkpoint stores
  load_state_dict under /effects/<name>); ``checkpointed`` is False for an effect that has
                  no checkpoint group (a pure Fortran term)

An effect is built from the compiled scene alone (``cls(compiled)``, which it does not
change) and acts on the simulation handed to its hooks, only through the simulation's
public attributes and methods (``store``, ``t``, ``last_dt``, ``wall_cores``,
``rebuild_walls``).  It keeps no reference to the store: a checkpoint replaces it.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import ClassVar, Mapping

import numpy as np

from .. import core
from ..compile import register_effect

#: flags of the core's flag word that the time loop sets for a step, never a term of an effect:
#: turbulence_reuse, a step between two walks of a closure held over steps (solver/stepping.py)
STEP_FLAGS = frozenset({"turbulence_reuse"})

#: the Fortran terms an effect can switch on (what the right-hand side needs from it): each
#: flag of the core's flag word (hydrostatic_correction, wall_repulsion, inflow_pressure, ...:
#: fortran/parameters.f90) but the step flags, and two that run wherever their particles are,
#: with no flag
TERMS = (frozenset(core.FLAGS) - STEP_FLAGS) | frozenset({
    "wall_pressure",           #: dummy-particle pressures of the walls (METHOD §4)
    "thin_plates",             #: one set of dummy columns per face of a thin plate
})

_EMPTY: Mapping = MappingProxyType({})


class Effect:
    """Base of every effect: the protocol above, each part with its do-nothing default.

    A subclass sets ``name`` (its key in the registry, in the run file's ``effects``
    parameter and in a checkpoint), declares when it runs (``order``, ``enabled``) and
    overrides what it does.  A subclass without ``order`` of its own is not registered: it
    runs only where a caller lists it in a compiled scene's ``effects``.
    """

    name: ClassVar[str] = ""
    #: place in the run order (None: not registered)
    order: ClassVar[int | None] = None
    scene_keys: ClassVar[tuple[str, ...]] = ()
    #: (built-in scene, overrides) that switch it on, where no built-in scene as it is does
    example: ClassVar[tuple[str, Mapping] | None] = None
    particle_fields: ClassVar[tuple[str, ...]] = ()
    terms: ClassVar[frozenset[str]] = frozenset()
    #: terms an instance adds to ``terms`` where its scene's settings ask for them (a variant
    #: of its term, e.g. the turbulence closure held over the step)
    optional_terms: ClassVar[frozenset[str]] = frozenset()
    adds_energy: ClassVar[bool] = False
    checkpointed: ClassVar[bool] = True
    #: names of the state_dict entries
    state_keys: ClassVar[tuple[str, ...]] = ()

    series_names: tuple[str, ...] = ()
    #: columns of each 2-D series (absent: a scalar series)
    series_widths: Mapping[str, int] = _EMPTY
    #: arrays written once beside the series (e.g. the bins of a 2-D series)
    constants: Mapping[str, np.ndarray] = _EMPTY
    injected: int = 0
    deleted: int = 0

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if not cls.name:
            raise TypeError(f"effect class {cls.__name__} sets no name")
        unknown = (cls.terms | cls.optional_terms) - TERMS
        if unknown:
            raise TypeError(f"effect {cls.name}: unknown Fortran terms {sorted(unknown)} (known: {sorted(TERMS)})")
        if "order" in cls.__dict__ and cls.order is not None:
            if getattr(cls.enabled, "__func__", cls.enabled) is Effect.enabled.__func__:
                raise TypeError(f"effect {cls.name} declares its order but not when it is enabled")
            register_effect(cls)

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        """Whether a scene switches the effect on.

        Parameters
        ----------
        scene : weirsph.scene.Scene
            The validated scene.
        store : weirsph.particles.ParticleStore
            Its particles at t = 0 (fluid and dummies), read only.
        plates : tuple
            (count, (4, MAX_THIN_PLATES) geometry) of its thin plates at t = 0.
        """
        return False

    def __init__(self, compiled):
        self.c = compiled

    # --- the time loop's hooks
    def start(self, sim) -> None:
        """Put the effect's initial particles into ``sim.store`` (a fresh run's t = 0)."""

    def after_step(self, sim) -> None:
        """Act on ``sim.store`` after a step (``sim.t`` is the new time)."""

    def sample(self, sim) -> dict:
        """One row of the effect's series (keys: ``series_names``)."""
        return {}

    def observe(self, sim, row: dict) -> None:
        """See a /series row (every series, the effect's own included) once it has passed
        the loop's checks."""

    def stop_requested(self) -> bool:
        """Whether the effect asks the loop to end the run now (asked after ``observe``)."""
        return False

    def record(self) -> dict:
        """Entries of the core's parameter record that this effect's terms read, by name."""
        return {}

    def run_attributes(self) -> dict:
        """Attributes the effect adds to the run file when the run ends."""
        return {}

    def next_event(self) -> float:
        """The next time [s] the loop must step to exactly (inf: none)."""
        return math.inf

    # --- checkpoint state
    def state_dict(self) -> dict:
        """Everything of the effect that changes during a run, as plain numbers and numpy
        arrays; what it derives from the scene alone is rebuilt, not stored."""
        return {key: getattr(self, key) for key in self.state_keys}

    def load_state_dict(self, state: dict) -> None:
        """Put back a :meth:`state_dict` into an effect built from the same scene."""
        self._check_keys(state)
        for key in self.state_keys:
            setattr(self, key, plain_number(state[key]))

    def release_stop(self) -> None:
        """Stop asking the loop to end (a run resumed past the stop it asked for); default: nothing."""

    def _check_keys(self, state: dict) -> None:
        missing = sorted(set(self.state_keys) - set(state))
        extra = sorted(set(state) - set(self.state_keys))
        if missing or extra:
            raise ValueError(
                f"effect '{self.name}': state " + "; ".join(
                    part for part in (f"lacks {', '.join(missing)}" if missing else "",
                                      f"has unknown {', '.join(extra)}" if extra else "") if part
                )
            )


class Term(Effect):
    """A pure Fortran term: it switches on ``terms`` in the right-hand side and has no
    Python hook, no series and no checkpoint group."""

    name: ClassVar[str] = "term"
    checkpointed: ClassVar[bool] = False


def plain_number(v):
    """A stored scalar back as a Python int or float (arrays are left alone)."""
    if isinstance(v, np.ndarray) and v.ndim == 0:
        v = v[()]
    if isinstance(v, (np.integer, np.bool_)):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v
