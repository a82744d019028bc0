"""The pure Fortran terms: effects that switch on a term of the right-hand side and have
no Python hook (METHOD §3-4).  Each declares when a scene runs it and the record entries
its term reads; the term itself is Fortran's."""

from __future__ import annotations

from ..particles import WALL, WALL_FIRST
from .base import Term


class WallPressure(Term):
    """Dummy-particle pressures of the walls, extrapolated from the fluid (METHOD §4): on
    wherever the scene has wall dummies at t = 0."""

    name = "wall_pressure"
    order = 10
    terms = frozenset({"wall_pressure"})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return store.count(WALL) + store.count(WALL_FIRST) > 0


class MirroredWallPressure(Term):
    """The modified dynamic boundary condition (English et al. 2021): each wall dummy's
    pressure extrapolated linearly from the first-order consistent interpolation at its ghost
    point across the wall's face (``fortran/boundary_pressure.f90``), kept within the values the
    hydrostatic extrapolation averages, so that the wall carries the water's own pressure
    gradient as far as the water's values reach, where the hydrostatic extrapolation knows
    gravity alone; on where the scene asks for it and has wall dummies."""

    name = "mdbc"
    order = 12
    scene_keys = ("effects.mdbc",)
    terms = frozenset({"mdbc"})
    example = ("hydrostatic_tank", {"effects.mdbc": True})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene.effects["mdbc"]) and store.count(WALL) + store.count(WALL_FIRST) > 0


class CentripetalWallPressure(Term):
    """The walls' extrapolated pressure with the centripetal acceleration of water turning along
    a curved wall, besides gravity (``fortran/boundary_pressure.f90``): each source adds
    rho kappa u_t^2 n . (x_b - x_f), kappa the wall's curvature at the dummy's mirror point (zero
    on flat faces and at corners); on where the scene asks for it and has wall dummies."""

    name = "wall_curvature"
    order = 13
    scene_keys = ("effects.wall_curvature",)
    terms = frozenset({"wall_curvature"})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene.effects["wall_curvature"]) and store.count(WALL) + store.count(WALL_FIRST) > 0


class ThinPlates(Term):
    """Plates thinner than ``wall_layers``: one set of dummy columns per face, each seen
    only from its own side (``fortran/thin_plates.f90``); on wherever such a plate is
    present at t = 0."""

    name = "thin_plates"
    order = 80
    terms = frozenset({"thin_plates"})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return plates[0] > 0


class HydrostaticCorrection(Term):
    """The hydrostatic correction Pi_ij of the continuity equation (METHOD §3)."""

    name = "hydrostatic_correction"
    order = 90
    scene_keys = ("effects.hydrostatic_correction",)
    terms = frozenset({"hydrostatic_correction"})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene.effects["hydrostatic_correction"])


class WallRepulsion(Term):
    """The repulsive force of the first dummy layer, strength ``repulsion_d`` = D [m^2/s^2]
    (METHOD §4): on where the scene asks for it and has a first dummy layer."""

    name = "wall_repulsion"
    order = 100
    scene_keys = ("effects.wall_repulsion", "repulsion_coefficient")
    terms = frozenset({"wall_repulsion"})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene.effects["wall_repulsion"]) and store.count(WALL_FIRST) > 0

    def record(self) -> dict:
        return {"repulsion_d": self.c.repulsion_d}


class WallSuction(Term):
    """Dummy pressures below zero kept, not clamped (METHOD §4): the wall holds the water that
    a convex crest turns faster than gravity would (the ogee above its design head)."""

    name = "wall_suction"
    order = 110
    scene_keys = ("effects.wall_suction",)
    terms = frozenset({"wall_suction"})
    example = ("hydrostatic_tank", {"effects.wall_suction": True})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene.effects["wall_suction"])
