!> The particle store as the core sees it during one call: records of pointers to the arrays
!> that Python owns (python/weirsph/particles.py), so that a routine takes the store, the
!> physics, the neighbour search and the work arrays as four arguments, not twenty.
!>
!> The records hold no data of their own: prepare_call (sweep.f90) associates them with the
!> arrays of the call from Python (dummies with the TARGET attribute, api.f90), and they are
!> not kept past it. The column layout of the blocks is parameters.f90's (ix .. irho, ip ..
!> iphi); the loops that stream whole columns (the stage updates of time_stages.f90) take the
!> blocks as explicit arrays, passed from these records without a copy (contiguous).
module weirsph_store
  use weirsph_kinds, only: dp, ik
  use weirsph_wall_distance, only: wall_index
  implicit none
  private
  public :: particle_store, sweep_work

  !> The first n of cap rows of the store: state and rates (cap, nstate), aux (naux, cap),
  !> m (cap), kind and face (cap).
  type :: particle_store
    integer(ik) :: cap = 0, n = 0
    real(dp), pointer, contiguous :: state(:, :) => null(), rates(:, :) => null(), aux(:, :) => null()
    real(dp), pointer, contiguous :: m(:) => null()
    integer(ik), pointer, contiguous :: kind(:) => null(), face(:) => null()
    !> the free-surface class of each particle (shifting.f90: 0 interior, 1 near, 2 surface), as
    !> the last free-surface pass left it; read by the tensile-instability control
    integer(ik), pointer, contiguous :: surface(:) => null()
    !> the mirror point of each wall dummy across the wall's face (x, z), where the modified
    !> dynamic boundary condition extrapolates its pressure from, and the wall's curvature
    !> there [1/m] (> 0 where the wall is convex, the water turning round it), which the
    !> centripetal wall pressure reads (boundary_pressure.f90); zero for every other particle,
    !> and read only with flag_wall_mdbc or flag_wall_curvature
    real(dp), pointer, contiguous :: ghost(:, :) => null()
  end type particle_store

  !> The work arrays of a sweep and a step: packed (ldp rows, n_packed columns) of the
  !> neighbour blocks (neighbour_blocks.f90); y0 and acc (cap, nstate), the start of a step
  !> and RK4's weighted sum of rates (time_stages.f90; unassociated for a lone sweep, acc
  !> for the symplectic step); turb (ldt rows in cell order, n_turb columns), the turbulence
  !> closure's nu_t, q and L (turbulence.f90), rewritten by every sweep that runs it; walls,
  !> the wall particles' index for the distances beyond the support (wall_distance.f90; none
  !> unless attached: attach_walls, sweep.f90).
  type :: sweep_work
    integer(ik) :: ldp = 0, ldt = 0
    real(dp), pointer, contiguous :: packed(:, :) => null(), turb(:, :) => null()
    real(dp), pointer, contiguous :: y0(:, :) => null(), acc(:, :) => null()
    type(wall_index) :: walls
  end type sweep_work
end module weirsph_store
