"""Probes: measurements a scene declares, sampled every series_interval into /series
(METHOD §7; the estimators are those of :mod:`weirsph.analysis.estimators`).

  gauge      free-surface elevation at x (mean over `width` if given) -> /series/<name> [m]
  discharge  volume flux through the vertical section x (optionally only z in [z0, z1]; the
             mean over the sections dx apart across `width` about x if given: steady flow
             has one flux along a reach, and its mean fluctuates less) -> /series/<name> [m^2/s]
  nappe      upper and lower nappe envelopes in X = x/h0, Z = z/h0 about the weir crest as
             the lattice builds it (free-surface particles of the water connected over the
             crest, :func:`weirsph.analysis.free_surface.nappe_envelopes`)
             -> /series/<name>_upper, <name>_lower (samples x bins), <name>_X (bin centres)
  profile    SPH-interpolated u, w or p along the vertical section x, z in [z0, z1]
             -> /series/<name> (samples x points), <name>_z (point elevations)
  pool       free-surface elevation of the water resting on the bed at x (the pool under a
             nappe, which a gauge would miss under the jet;
             :func:`weirsph.analysis.free_surface.pool_level`) -> /series/<name> [m]
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from ..analysis import estimators as P
from ..analysis import free_surface
from ..compile import lattice_crest
from ..scene import nappe_h0
from .base import Effect


class Probes(Effect):
    name = "probes"
    order = 60
    scene_keys = ("probe",)
    # everything a probe needs is derived from the scene: no state to checkpoint
    state_keys = ()

    @classmethod
    def enabled(cls, scene, store, plates) -> bool:
        return bool(scene["probe"])

    def __init__(self, compiled):
        super().__init__(compiled)
        sc = compiled.scene
        dx = compiled.dx
        self.specs = [dict(p) for p in sc["probe"]]  # private copies: the scene stays plain data
        names = []
        widths = {}
        constants = {}
        weir = sc["weir"]
        for p in self.specs:
            if p["type"] in ("gauge", "discharge", "pool"):
                names.append(p["name"])
            elif p["type"] == "nappe":
                h0 = nappe_h0(sc.data, p)
                p["_h0"] = h0
                X0, X1 = p["X"]
                nb = max(2, int(round((X1 - X0) * h0 / dx)))
                p["_bins"] = np.linspace(X0, X1, nb)
                for suffix in ("_upper", "_lower"):
                    names.append(p["name"] + suffix)
                    widths[p["name"] + suffix] = nb
                constants[p["name"] + "_X"] = p["_bins"]
            else:
                z = np.linspace(p["z"][0], p["z"][1], int(p["points"]))
                p["_z"] = z
                names.append(p["name"])
                widths[p["name"]] = z.size
                constants[p["name"] + "_z"] = z
        self.series_names = tuple(names)
        self.series_widths = MappingProxyType(widths)
        self.constants = MappingProxyType(constants)
        self.crest = lattice_crest(sc) if weir else None

    def sample(self, sim) -> dict:
        s = sim.store
        dx = self.c.dx
        x, z, k = s.x, s.z, s.kinds
        vol = s.field("vol")
        out = {}
        for p in self.specs:
            name = p["name"]
            if p["type"] == "gauge":
                if p["width"]:  # mean level over sections dx apart across the width
                    out[name] = float(np.nanmean(P.free_surface_level(x, z, k, _reach(p, dx), dx)))
                else:
                    out[name] = float(P.free_surface_level(x, z, k, p["x"], dx))
            elif p["type"] == "discharge":
                kk = k if p["z"] is None else np.where((z >= p["z"][0]) & (z < p["z"][1]), k, -1)
                if p["width"]:  # mean over sections dx apart across the reach: the flux averaged over it
                    out[name] = float(np.mean(P.section_discharge(x, z, s.u, vol, kk, _reach(p, dx), dx, window="tent")))
                else:
                    out[name] = float(P.section_discharge(x, z, s.u, vol, kk, p["x"], dx, window="tent"))
            elif p["type"] == "pool":
                out[name] = free_surface.pool_level(x, z, vol, k, p["x"], p["bed"], dx, solids=self.c.scene.solids(sim.t))
            elif p["type"] == "nappe":
                up, lo = free_surface.nappe_envelopes(x, z, vol, k, self.crest[0], self.crest[1], p["_h0"], dx,
                                                      p["_bins"], solids=self.c.scene.solids(sim.t))
                out[name + "_upper"] = up
                out[name + "_lower"] = lo
            else:
                values = {"u": s.u, "w": s.w, "p": s.p}[p["quantity"]]
                out[name] = P.vertical_profile(x, z, values, vol, k, p["x"], p["_z"], dx)
        return out


def _reach(p: dict, dx: float) -> np.ndarray:
    """The sections dx apart across a probe's ``width`` about its x [m]."""
    return p["x"] + np.arange(-0.5 * p["width"], 0.5 * p["width"] + 1e-12, dx)
