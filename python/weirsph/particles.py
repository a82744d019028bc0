"""The particle store: one Fortran-ordered block per field group, owned by Python.

The Fortran core (``fortran/parameters.f90``) reads the first ``n`` rows of blocks of shape
``(capacity, k)``; the blocks' widths and the names of their columns are the core's own
export (:data:`weirsph.core.STATE`, :data:`weirsph.core.AUX`), so a field added there needs
nothing here.  Capacity grows by doubling, so adding particles inside the time loop
reallocates at most log2(N) times.
"""

from __future__ import annotations

import numpy as np

from .core import AUX, LANES, N_PACKED, N_TURB, STATE

# particle kinds (fortran/particle_kinds.f90)
FLUID, WALL, WALL_FIRST, INFLOW, OUTFLOW = 0, 1, 2, 3, 4
#: kind written to output frames for a thin plate's ghost dummies (a wall kind in the core,
#: but standing in the other side's water, so plots and ParaView must tell them apart)
GHOST = 5


def output_kinds(store) -> np.ndarray:
    """The live rows' kinds as written to frames: ghost dummies of thin plates as GHOST."""
    kinds = store.kinds.copy()
    face = store.face[: store.n]
    kinds[(face > 0) & (face % 2 == 0)] = GHOST
    return kinds

#: state (and rates) columns as the core names them: x, z, u, w, rho
STATE_FIELDS = STATE
#: aux columns as the core names them: p, c, V, rho/(2 c^2), phi = g . x
AUX_FIELDS = AUX


class ParticleStore:
    """Fields of ``n`` particles inside arrays of ``capacity`` rows.

    Attributes
    ----------
    state : (capacity, len(STATE)) float64, Fortran order. x [m], z [m], u [m/s], w [m/s], rho [kg/m^3].
    rates : (capacity, len(STATE)) float64. Time derivatives of ``state``.
    aux : (capacity, len(AUX)) float64, C order (a particle's values side by side; Fortran takes
        ``aux.T``, shape (len(AUX), capacity)). p [Pa], c [m/s], V [m^2], rho/(2 c^2) [kg s^2/m^5],
        phi = g . x [m^2/s^2] (the last two for the hydrostatic correction).
    y0, acc : (capacity, len(STATE)) float64. The steps' work arrays (RK4 uses both, the symplectic step y0).
    m : (capacity,) float64. Mass per unit width [kg/m].
    kind : (capacity,) int32. Particle kind (FLUID, WALL, ...).
    face : (capacity,) int32. Thin-plate face code of a dummy particle, 0 for all others
        (``fortran/thin_plates.f90``).
    ghost : (capacity, 3) float64, Fortran order. A wall dummy's mirror point across the wall's
        face [m] and the wall's curvature there [1/m], > 0 where it is convex
        (:func:`weirsph.compile.wall_ghosts`; the modified dynamic boundary condition's and the
        centripetal wall pressure's).
    cell_of, order : (capacity,) int32. Cell-list work arrays of the neighbour search.
    packed : (capacity + LANES, N_PACKED) float64, Fortran order. The sweeps' work array: the
        neighbours' fields in cell order (``fortran/neighbour_blocks.f90``). Rewritten by
        every sweep, so it is not per-particle data: rows never move with a particle, and
        checkpoints do not hold it.
    turbulence : (capacity + LANES, N_TURB) float64, Fortran order. The turbulence closure's work
        array (``fortran/turbulence.f90``): nu_t [m^2/s], the isotropic stress q [m^2/s^2] and the
        renormalisation L_xx, L_xz, L_zz of each particle, a row per particle in cell order as
        ``packed`` (row k: particle ``order[k] - 1``; :meth:`eddy_fields` puts them back in the
        store's order), rewritten by every sweep that runs the closure, from the state alone.
    """

    #: every per-particle array: name -> (columns, or None for a 1-D array; dtype).  Every
    #: array has ``capacity`` rows and is allocated, grown, moved on delete and saved in a
    #: checkpoint (:mod:`weirsph.io.checkpoint`) from this table, so a new per-particle array
    #: needs only a line here
    ARRAYS = {
        "state": (len(STATE), np.float64),
        "rates": (len(STATE), np.float64),
        "aux": (len(AUX), np.float64),
        "y0": (len(STATE), np.float64),
        "acc": (len(STATE), np.float64),
        "m": (None, np.float64),
        "kind": (None, np.int32),
        "face": (None, np.int32),
        # the free-surface class the last free-surface pass found (0 interior, 1 near the surface,
        # 2 surface: fortran/shifting.f90), which the tensile-instability control reads
        "surface": (None, np.int32),
        # each wall dummy's mirror point (x, z) across the wall's face, from which the modified
        # dynamic boundary condition extrapolates its pressure, and the wall's curvature there
        # (fortran/boundary_pressure.f90; compile.py: wall_ghosts); zero for every other
        # particle and where neither effect that reads it is on
        "ghost": (3, np.float64),
        "cell_of": (None, np.int32),
        "order": (None, np.int32),
    }
    #: arrays kept in C order, a particle's row contiguous: the pair loops gather every
    #: column of ``aux`` for each neighbour, so one or two cache lines serve all five (Fortran
    #: receives the transpose, an F-ordered (4, capacity) view, without a copy)
    ROW_MAJOR = frozenset({"aux"})
    #: arrays that the solver derives again after a step: a checkpoint written before they
    #: existed is read with them zero
    DERIVED = frozenset({"surface", "ghost"})

    #: the columns of ``turbulence`` that the core writes in the store's order (a closure's
    #: acceleration held over steps, x and z, and its nu_t: fortran/parameters.f90,
    #: it_held_x .. it_held_nu): per-particle data, which the rows' moves carry along
    HELD = slice(N_TURB - 3, N_TURB)

    def __init__(self, capacity: int = 1024):
        self.n = 0
        self._allocate(max(int(capacity), 16))

    def _allocate(self, capacity: int) -> None:
        old = self.__dict__.get("state")
        n = self.n
        new = {}
        for name, (cols, dtype) in self.ARRAYS.items():
            shape = (capacity,) if cols is None else (capacity, cols)
            new[name] = np.zeros(shape, dtype=dtype, order="C" if name in self.ROW_MAJOR else "F")
        if old is not None:
            for name, arr in new.items():
                arr[:n] = getattr(self, name)[:n]
        self.__dict__.update(new)
        self.packed = np.zeros((capacity + LANES, N_PACKED), order="F")
        old_turbulence = self.__dict__.get("turbulence")
        self.turbulence = np.zeros((capacity + LANES, N_TURB), order="F")
        if old_turbulence is not None:
            self.turbulence[:n, self.HELD] = old_turbulence[:n, self.HELD]
        self.capacity = capacity

    def copy(self) -> "ParticleStore":
        """An independent store of the same capacity holding the same particles (every
        array, every row)."""
        out = ParticleStore(self.capacity)
        for name in self.ARRAYS:
            getattr(out, name)[...] = getattr(self, name)
        out.turbulence[: self.n, self.HELD] = self.turbulence[: self.n, self.HELD]
        out.n = self.n
        return out

    def reserve(self, capacity: int) -> None:
        """Make room for at least ``capacity`` particles (doubling)."""
        if capacity > self.capacity:
            new = self.capacity
            while new < capacity:
                new *= 2
            self._allocate(new)

    def add(self, x, z, u, w, rho, m, kind, face=0) -> slice:
        """Append particles; returns the slice of rows they occupy."""
        x = np.atleast_1d(np.asarray(x, dtype=float))
        k = len(x)
        self.reserve(self.n + k)
        s = slice(self.n, self.n + k)
        for name in self.ARRAYS:  # nothing of a deleted particle's row survives into a new one
            getattr(self, name)[s] = 0
        for col, val in enumerate((x, z, u, w, rho)):
            self.state[s, col] = val
        self.m[s] = m
        self.kind[s] = kind
        self.face[s] = face
        self.aux[s, AUX_FIELDS.index("vol")] = self.m[s] / self.state[s, STATE_FIELDS.index("rho")]  # V = m/rho until the next sweep
        # no held closure yet: a held nu_t of -1 marks it (solver/stepping.py walks again)
        self.turbulence[s, self.HELD] = 0.0
        self.turbulence[s, N_TURB - 1] = -1.0
        self.n += k
        return s

    def delete(self, rows: np.ndarray) -> int:
        """Remove particles by row index; the last rows move into the holes (O(k)).

        Deleted particles take part in no later sum. Returns the number removed.
        """
        rows = np.unique(np.asarray(rows, dtype=np.int64))
        k = rows.size
        if k == 0:
            return 0
        n = self.n
        keep_tail = np.setdiff1d(np.arange(n - k, n), rows, assume_unique=True)
        holes = rows[rows < n - k]
        for name in self.ARRAYS:
            arr = getattr(self, name)
            arr[holes] = arr[keep_tail]
        self.turbulence[holes, self.HELD] = self.turbulence[keep_tail, self.HELD]
        self.n = n - k
        return k

    def permute(self, perm: np.ndarray) -> None:
        """Put row perm[k] of every array in row k (perm a permutation of the live rows): the
        store in another order, the particles themselves unchanged."""
        n = self.n
        perm = np.asarray(perm, dtype=np.int64)
        if perm.shape != (n,):
            raise ValueError(f"permute: {perm.shape[0] if perm.ndim else 0} rows given for a store of {n}")
        for name in self.ARRAYS:
            arr = getattr(self, name)
            arr[:n] = arr[:n][perm]
        self.turbulence[:n, self.HELD] = self.turbulence[:n, self.HELD][perm]

    def eddy_fields(self) -> np.ndarray:
        """The turbulence closure's fields of the live particles as the last sweep that ran it
        left them, in the store's order: (n, N_TURB), columns nu_t [m^2/s], q [m^2/s^2], L_xx,
        L_xz, L_zz, the wall function's acceleration (x, z) [m/s^2], then the acceleration held
        over the step (x, z) [m/s^2] and its nu_t [m^2/s] (``core.N_TURB``;
        ``fortran/parameters.f90``).  The first
        columns the core writes in the cell list's order, the held ones in the store's (both
        put in the store's order here).  Valid until the store's rows move (a delete, a
        permute, a new sweep)."""
        cells = N_TURB - 3   # fortran/parameters.f90: n_turb_cells; it_held_x, it_held_z, it_held_nu last
        out = np.zeros((self.n, N_TURB))
        out[self.order[: self.n] - 1, :cells] = self.turbulence[: self.n, :cells]
        out[:, cells:] = self.turbulence[: self.n, cells:]
        return out

    # named views of the live rows
    def field(self, name: str) -> np.ndarray:
        if name in STATE_FIELDS:
            return self.state[: self.n, STATE_FIELDS.index(name)]
        if name in AUX_FIELDS:
            return self.aux[: self.n, AUX_FIELDS.index(name)]
        if name in ("m", "kind", "face"):
            return getattr(self, name)[: self.n]
        raise KeyError(name)

    x = property(lambda self: self.field("x"))
    z = property(lambda self: self.field("z"))
    u = property(lambda self: self.field("u"))
    w = property(lambda self: self.field("w"))
    rho = property(lambda self: self.field("rho"))
    p = property(lambda self: self.field("p"))
    kinds = property(lambda self: self.kind[: self.n])
    masses = property(lambda self: self.m[: self.n])

    def mask(self, kind: int) -> np.ndarray:
        return self.kind[: self.n] == kind

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.mask(kind)))
