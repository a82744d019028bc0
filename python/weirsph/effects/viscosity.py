"""Laminar viscosity (Morris, Fox & Zhu 1997): a Fortran term switched on by a scene's
kinematic viscosity ``nu`` > 0 [m^2/s].

The term itself is ``viscous_pair`` in ``fortran/pair_terms.f90``; with it the dummy walls
carry the no-slip velocity (``fortran/boundary_pressure.f90``; it is their velocity in
every term, so the continuity equation's velocity divergence next to a wall sees it too)
and the step obeys dt <= 0.125 d^2/nu (``fortran/time_stages.f90``).  Off by default (nu = 0): a scene without
it runs none of it.
"""

from __future__ import annotations

from .base import Term


class LaminarViscosity(Term):
    """du_i/dt += (nu/rho_i) sum_j V_j (rho_i + rho_j) F r^2/(r^2 + 0.01 d^2) (u_i - u_j)."""

    name = "laminar_viscosity"
    order = 120
    scene_keys = ("nu",)
    terms = frozenset({"laminar_viscosity"})
    example = ("hydrostatic_tank", {"nu": 1e-6})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return scene["nu"] > 0

    def record(self) -> dict:
        return {"nu": float(self.c.scene["nu"])}
