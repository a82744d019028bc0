"""An eddy-viscosity turbulence closure: a Fortran term (``fortran/turbulence.f90``) switched on
by ``[effects] turbulence``, one of

``"sps"``
    the sub-particle-scale closure of Dalrymple & Rogers (2006, Coastal Eng. 53: 141-147):
    Smagorinsky's nu_t = (Cs dx)^2 |S| (Cs = ``smagorinsky_coefficient``, 0.12) and the
    isotropic stress q = (2/3) C_I dx^2 |S|^2 (C_I = ``sps_isotropic_coefficient``, 0.0066);
``"mixing_length"``
    Prandtl's nu_t = l^2 |S| with l = min(``mixing_length``, kappa y), y the distance from the
    nearest wall face (kappa = ``von_karman``, 0.41): the nearest visible dummy within the
    kernel's support, else the nearest wall particle of the wall index
    (:func:`weirsph.core.wall_index`), which the simulation builds where l_max/kappa reaches
    past the support;
``"constant"``
    nu_t = ``eddy_viscosity`` everywhere.

|S| = sqrt(2 S:S) from a consistent (renormalised) velocity gradient; the stress enters as
the Morris et al. (1997) sum with mu = rho nu_t, the walls free-slip for it (no stress
through a wall); the step obeys dt <= 0.25 dx^2 / max nu_t (half the explicit Euler step's bound for
the sum, scripts/viscous_stability.py).  With ``wall_roughness`` ks > 0
the walls are rough instead: a log-law wall function gives the water next to them the bed
shear rho u*^2, u* from |u_t|/u* = ln(30 y/ks)/kappa.  Off by default: a scene without it
runs none of it.
"""

from __future__ import annotations

from .base import Term

#: the closures of ``[effects] turbulence`` (``"none"``: off)
MODELS = ("sps", "mixing_length", "constant")


def eddy_record(scene) -> dict:
    """The core's record entries of the closure a scene names (fortran/parameters.f90):
    nu_t = eddy_nu0 + min(eddy_length, eddy_kappa y)^2 |S| (eddy_kappa = 0: no wall damping)
    and the isotropic stress's C_I (eddy_ci)."""
    model = scene["effects"]["turbulence"]
    if model == "sps":
        rec = {"eddy_nu0": 0.0, "eddy_length": float(scene["smagorinsky_coefficient"]) * scene.dx,
               "eddy_kappa": 0.0, "eddy_ci": float(scene["sps_isotropic_coefficient"])}
    elif model == "mixing_length":
        rec = {"eddy_nu0": 0.0, "eddy_length": float(scene["mixing_length"]),
               "eddy_kappa": float(scene["von_karman"]), "eddy_ci": 0.0}
    elif model == "constant":
        rec = {"eddy_nu0": float(scene["eddy_viscosity"]), "eddy_length": 0.0, "eddy_kappa": 0.0, "eddy_ci": 0.0}
    else:
        raise ValueError(f"turbulence model {model!r} is not one of {MODELS}")
    ks = float(scene["wall_roughness"])
    rec["wall_roughness"] = ks
    rec["wall_kappa"] = float(scene["von_karman"]) if ks > 0 else 0.0
    if scene["turbulence_update"] == "step":   # read with the held closure only (flag turbulence_held)
        rec["eddy_interval"] = float(scene["turbulence_interval"])
    return rec


class Turbulence(Term):
    """du_i/dt += (1/rho_i) sum_j V_j (rho_i nu_i + rho_j nu_j) F r^2/(r^2 + 0.01 d^2) (u_i - u_j)
    - L_i sum_j V_j (q_j - q_i) grad_i W_ij, over the water and the buffers (no wall), and,
    with a wall_roughness, the log law's bed shear -u*^2 w_i u_t/|u_t| next to the walls."""

    name = "turbulence"
    order = 121
    scene_keys = ("effects.turbulence", "smagorinsky_coefficient", "sps_isotropic_coefficient", "mixing_length",
                  "von_karman", "eddy_viscosity", "wall_roughness", "turbulence_update", "turbulence_interval")
    terms = frozenset({"turbulence"})
    optional_terms = frozenset({"turbulence_held"})

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return scene["effects"]["turbulence"] != "none"

    def __init__(self, compiled):
        super().__init__(compiled)
        # turbulence_update = "step": the walks in a step's first sweep, held over the rest
        if compiled.scene["turbulence_update"] == "step":
            self.terms = self.terms | self.optional_terms

    def record(self) -> dict:
        return eddy_record(self.c.scene)
