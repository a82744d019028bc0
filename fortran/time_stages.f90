!> Time integrators on (x, z, u, w, rho), each step fused into one call so that Python is
!> not on the per-stage path:
!>   rk4_step         classic four-stage Runge-Kutta (METHOD §3), four force sweeps a step
!>   symplectic_step  the second-order symplectic predictor-corrector of DualSPHysics
!>                    (Crespo et al. 2015), two force sweeps a step
!>
!> Time step of both, from the state at the start of the step (METHOD §3):
!>   dt = min(Cr d/(c0 + |u|max), 0.25 sqrt(d/|a|max), dt_max)
!> Both treat the particle kinds alike: walls are never integrated (their rho and velocity
!> are set by extrapolation in every sweep); inflow and outflow buffers are integrated with
!> the rates fluid_rates gives them (dx/dt = u, everything else zero), so they move with
!> their own velocity and keep u, w and rho as the first sweep of the step left them.
module weirsph_time_stages
  use weirsph_kinds, only: dp, ik
  use weirsph_parameters, only: physics, flag_on, flag_laminar_viscosity, flag_turbulence, flag_turbulence_held, par_dx, &
                                par_c0, par_nu, par_eddy_interval, nstate, ix, iz, iu, iw, irho
  use weirsph_particle_kinds, only: kind_fluid, is_wall
  use weirsph_store, only: particle_store, sweep_work
  use weirsph_neighbour_walk, only: neighbour_search
  use weirsph_sweep, only: force_sweep
  use weirsph_turbulence, only: largest_eddy_viscosity
  implicit none
  private
  public :: rk4_step, symplectic_step, stable_dt, stage_update, scheme_layout

  !> C of the eddy viscosity's step limit dt <= C d^2/max nu_t (k dt for a closure held over k
  !> steps). The closure's sum (turbulence.f90, walk 2; the walls take no part) has the largest
  !> eigenvalue 3.85 nu/d^2 on the square lattice, 3.85 on a jump's disordered water and 4.01 on
  !> the steady weir's at H/dx = 40 (scripts/viscous_stability.py), and nu_t varying below its
  !> largest only lowers it: an explicit Euler step of it (the held closure; the symplectic step
  !> too) is stable up to C = 2/3.85 = 0.519 (0.499 on the weir), RK4 up to 0.723. C = 0.25
  !> keeps a factor of two below the first. The
  !> laminar viscosity keeps Morris et al.'s 0.125: its no-slip dummies make the sum stiffer at a
  !> wall, which that analysis does not cover.
  real(dp), parameter, public :: eddy_diffusion_number = 0.25_dp

  !> status codes returned by rk4_step and symplectic_step
  integer(ik), parameter, public :: step_ok = 0, step_left_grid = 1, step_not_finite = 2
  !> the integrators of a step call (api.f90: time_step), by code
  integer(ik), parameter, public :: step_scheme_rk4 = 1, step_scheme_symplectic = 2, n_schemes = 2

contains

  !> Name of each integrator, by code (exported by api.f90: core_names).
  pure subroutine scheme_layout(names)
    character(len=*), intent(out) :: names(n_schemes)
    names(step_scheme_rk4) = "rk4_step"
    names(step_scheme_symplectic) = "symplectic_step"
  end subroutine scheme_layout

  !> Largest stable dt for the current rates; bad = first fluid particle whose speed or
  !> acceleration is not finite (0 if none).
  subroutine stable_dt(cap, n, state, kind, rates, prm, courant, dt_max, dt, bad)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(in) :: state(cap, *), rates(cap, *)
    integer(ik), intent(in) :: kind(*)
    type(physics), intent(in) :: prm
    real(dp), intent(in) :: courant, dt_max
    real(dp), intent(out) :: dt
    integer(ik), intent(out) :: bad
    integer(ik) :: i, first_bad
    real(dp) :: u2max, a2max, u2, a2
    u2max = 0.0_dp
    a2max = 0.0_dp
    first_bad = huge(first_bad)
    ! max and min reductions do not depend on the order: the same dt and bad on any thread count
    !$omp parallel do schedule(static) default(none) shared(n, state, kind, rates) private(i, u2, a2) &
    !$omp reduction(max: u2max, a2max) reduction(min: first_bad)
    do i = 1, n
      if (kind(i) /= kind_fluid) cycle
      u2 = state(i, iu)**2 + state(i, iw)**2
      a2 = rates(i, iu)**2 + rates(i, iw)**2
      if (.not. (u2 + a2 < huge(1.0_dp))) then
        first_bad = min(first_bad, i)
        cycle
      end if
      u2max = max(u2max, u2)
      a2max = max(a2max, a2)
    end do
    !$omp end parallel do
    bad = 0
    if (first_bad /= huge(first_bad)) then
      bad = first_bad
      dt = 0.0_dp
      return
    end if
    dt = min(dt_max, courant*prm%v(par_dx)/(prm%v(par_c0) + sqrt(u2max)))
    if (a2max > 0.0_dp) dt = min(dt, 0.25_dp*sqrt(prm%v(par_dx)/sqrt(a2max)))
    ! viscous diffusion (Morris et al. 1997, eq. 10): dt <= 0.125 d^2/nu
    if (flag_on(prm, flag_laminar_viscosity)) dt = min(dt, 0.125_dp*prm%v(par_dx)**2/prm%v(par_nu))
  end subroutine stable_dt

  !> y = y0 + h k for every particle that is not a wall (walls are set by extrapolation).
  subroutine stage_update(cap, n, kind, y0, k, h, y)
    integer(ik), intent(in) :: cap, n
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(in) :: y0(cap, *), k(cap, *), h
    real(dp), intent(inout) :: y(cap, *)
    integer(ik) :: i, c
    !$omp parallel default(none) shared(n, kind, y0, k, h, y) private(i, c)
    do c = 1, nstate
      !$omp do schedule(static)
      do i = 1, n
        if (is_wall(kind(i))) cycle
        y(i, c) = y0(i, c) + h*k(i, c)
      end do
      !$omp end do nowait
    end do
    !$omp end parallel
  end subroutine stage_update

  !> y = x on the first n rows (every column), split over the threads like the other loops.
  subroutine copy_rows(cap, n, x, y)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(in) :: x(cap, *)
    real(dp), intent(inout) :: y(cap, *)
    integer(ik) :: i, c
    !$omp parallel default(none) shared(n, x, y) private(i, c)
    do c = 1, nstate
      !$omp do schedule(static)
      do i = 1, n
        y(i, c) = x(i, c)
      end do
      !$omp end do nowait
    end do
    !$omp end parallel
  end subroutine copy_rows

  !> Start of an RK4 step: y0 = y and acc = k1 on every row, then the first stage
  !> y = y0 + h k1 on the particles that are not walls.
  subroutine rk4_begin(cap, n, kind, y, k, h, y0, acc)
    integer(ik), intent(in) :: cap, n
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(inout) :: y(cap, *)
    real(dp), intent(in) :: k(cap, *), h
    real(dp), intent(inout) :: y0(cap, *), acc(cap, *)
    integer(ik) :: i, c
    ! column by column (five streams at a time, not twenty); a static schedule gives each
    ! thread the same rows in every column, so no barrier is needed between columns
    !$omp parallel default(none) shared(n, kind, y, k, h, y0, acc) private(i, c)
    do c = 1, nstate
      !$omp do schedule(static)
      do i = 1, n
        y0(i, c) = y(i, c)
        acc(i, c) = k(i, c)
        if (.not. is_wall(kind(i))) y(i, c) = y(i, c) + h*k(i, c)
      end do
      !$omp end do nowait
    end do
    !$omp end parallel
  end subroutine rk4_begin

  !> acc = acc + w k and the next stage y = y0 + h k, for the particles that are not walls.
  subroutine rk4_stage(cap, n, kind, y0, k, w, h, acc, y)
    integer(ik), intent(in) :: cap, n
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(in) :: y0(cap, *), k(cap, *), w, h
    real(dp), intent(inout) :: acc(cap, *), y(cap, *)
    integer(ik) :: i, c
    !$omp parallel default(none) shared(n, kind, y0, k, w, h, acc, y) private(i, c)
    do c = 1, nstate
      !$omp do schedule(static)
      do i = 1, n
        if (is_wall(kind(i))) cycle
        acc(i, c) = acc(i, c) + w*k(i, c)
        y(i, c) = y0(i, c) + h*k(i, c)
      end do
      !$omp end do nowait
    end do
    !$omp end parallel
  end subroutine rk4_stage

  !> Last stage: acc = acc + k4, y = y0 + h acc (h = dt/6), for the particles that are not walls.
  subroutine rk4_finish(cap, n, kind, y0, k, h, acc, y)
    integer(ik), intent(in) :: cap, n
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(in) :: y0(cap, *), k(cap, *), h
    real(dp), intent(inout) :: acc(cap, *), y(cap, *)
    integer(ik) :: i, c
    !$omp parallel default(none) shared(n, kind, y0, k, h, acc, y) private(i, c)
    do c = 1, nstate
      !$omp do schedule(static)
      do i = 1, n
        if (is_wall(kind(i))) cycle
        acc(i, c) = acc(i, c) + k(i, c)
        y(i, c) = y0(i, c) + h*acc(i, c)
      end do
      !$omp end do nowait
    end do
    !$omp end parallel
  end subroutine rk4_finish

  !> The start of every step: a force sweep at the state of the step's start and the
  !> stable dt from its rates. status = step_ok, or step_left_grid / step_not_finite with
  !> bad the particle (index) that caused it (dt = 0 then).
  subroutine step_prologue(store, prm, search, work, courant, dt_max, dt, status, bad)
    type(particle_store), intent(in) :: store
    type(physics), intent(in) :: prm
    type(neighbour_search), intent(in) :: search
    type(sweep_work), intent(in) :: work
    real(dp), intent(in) :: courant, dt_max
    real(dp), intent(out) :: dt
    integer(ik), intent(out) :: status, bad
    real(dp) :: numax

    dt = 0.0_dp
    bad = 0
    call force_sweep(store, prm, search, work, status)
    if (status /= 0) then
      bad = status
      status = step_left_grid
      return
    end if
    call stable_dt(store%cap, store%n, store%state, store%kind, store%rates, prm, courant, dt_max, dt, bad)
    ! the eddy viscosity's diffusion: dt <= C d^2/nu_t (eddy_diffusion_number C); a held closure
    ! that serves k steps is an explicit step of k dt for it: k dt <= C d^2/nu_t
    if (bad == 0 .and. flag_on(prm, flag_turbulence)) then
      numax = largest_eddy_viscosity(store, search, work%ldt, work%turb, flag_on(prm, flag_turbulence_held))
      if (flag_on(prm, flag_turbulence_held)) numax = max(1.0_dp, prm%v(par_eddy_interval))*numax
      if (numax > 0.0_dp) dt = min(dt, eddy_diffusion_number*prm%v(par_dx)**2/numax)
    end if
    status = step_ok
    if (bad /= 0) status = step_not_finite
  end subroutine step_prologue

  !> One RK4 step (work%y0, work%acc its work arrays). On status /= 0 the state is left at
  !> the start of the step's failing stage and bad names the particle (index) that caused it.
  subroutine rk4_step(store, prm, search, work, courant, dt_max, dt, status, bad)
    type(particle_store), intent(in) :: store
    type(physics), intent(in) :: prm
    type(neighbour_search), intent(in) :: search
    type(sweep_work), intent(in) :: work
    real(dp), intent(in) :: courant, dt_max
    real(dp), intent(out) :: dt
    integer(ik), intent(out) :: status, bad
    integer(ik) :: cap, n

    call step_prologue(store, prm, search, work, courant, dt_max, dt, status, bad)
    if (status /= step_ok) return
    cap = store%cap
    n = store%n
    ! the stage loops are fused where they touch the same rows (fewer thread barriers),
    ! each doing the same arithmetic as the separate loops would
    call rk4_begin(cap, n, store%kind, store%state, store%rates, 0.5_dp*dt, work%y0, work%acc)
    call force_sweep(store, prm, search, work, status, later_stage=.true.)
    if (status /= 0) go to 900
    call rk4_stage(cap, n, store%kind, work%y0, store%rates, 2.0_dp, 0.5_dp*dt, work%acc, store%state)
    call force_sweep(store, prm, search, work, status, later_stage=.true.)
    if (status /= 0) go to 900
    call rk4_stage(cap, n, store%kind, work%y0, store%rates, 2.0_dp, dt, work%acc, store%state)
    call force_sweep(store, prm, search, work, status, later_stage=.true.)
    if (status /= 0) go to 900
    call rk4_finish(cap, n, store%kind, work%y0, store%rates, dt/6.0_dp, work%acc, store%state)
    return

900 bad = status
    status = step_left_grid
  end subroutine rk4_step

  !> Corrector of the symplectic step: from the start-of-step state y0, the half-step state
  !> in y and the rates k evaluated there, overwrite y with the state at the end of the step
  !> (every particle that is not a wall):
  !>   u^{n+1}   = u^n + dt (du/dt)^{n+1/2}
  !>   x^{n+1}   = x^{n+1/2} + (dt/2) u^{n+1}
  !>   rho^{n+1} = rho^n (2 - eps)/(2 + eps),  eps = -((drho/dt)^{n+1/2}/rho^{n+1/2}) dt
  subroutine symplectic_corrector(cap, n, kind, y0, k, dt, y)
    integer(ik), intent(in) :: cap, n
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(in) :: y0(cap, *), k(cap, *), dt
    real(dp), intent(inout) :: y(cap, *)
    integer(ik) :: i
    real(dp) :: u1, w1, eps
    !$omp parallel do schedule(static) default(none) shared(n, kind, y0, k, dt, y) private(i, u1, w1, eps)
    do i = 1, n
      if (is_wall(kind(i))) cycle
      u1 = y0(i, iu) + dt*k(i, iu)
      w1 = y0(i, iw) + dt*k(i, iw)
      y(i, ix) = y(i, ix) + 0.5_dp*dt*u1
      y(i, iz) = y(i, iz) + 0.5_dp*dt*w1
      y(i, iu) = u1
      y(i, iw) = w1
      eps = -k(i, irho)/y(i, irho)*dt
      y(i, irho) = y0(i, irho)*(2.0_dp - eps)/(2.0_dp + eps)
    end do
    !$omp end parallel do
  end subroutine symplectic_corrector

  !> One step of the symplectic scheme of DualSPHysics (Crespo et al. 2015, "DualSPHysics:
  !> open-source parallel CFD solver based on SPH", Comput. Phys. Commun. 187, 204-216;
  !> DualSPHysics wiki, SPH formulation §3.7.2; after Leimkuhler, Reich & Skeel 1996 and
  !> Monaghan 2005, Rep. Prog. Phys. 68, 1703): a predictor half step with the rates at t^n,
  !>   x^{n+1/2} = x^n + (dt/2) u^n,  u^{n+1/2} = u^n + (dt/2) a^n,  rho^{n+1/2} = rho^n + (dt/2) D^n,
  !> one sweep there, then symplectic_corrector. Why this scheme: it is the standard
  !> second-order integrator of weakly compressible SPH; for forces that depend on position
  !> only it is position Verlet (drift-kick-drift), symplectic and time-reversible, so the
  !> acoustic oscillations of a weakly compressible fluid are neither damped nor amplified
  !> by the integrator (|omega dt| < 2), unlike explicit midpoint RK2, which amplifies them
  !> slightly at every step; the density update is the midpoint rule for d(ln rho)/dt
  !> (positive for |eps| < 2, far beyond any stable dt). Two force sweeps a step against RK4's four, and every step is
  !> self-contained (no rates carried between calls, which particle insertion and deletion
  !> between steps would invalidate). On status /= 0 the state is left at the start of the
  !> step's failing stage and bad names the particle (index) that caused it, as rk4_step.
  !> work%y0 is its work array.
  subroutine symplectic_step(store, prm, search, work, courant, dt_max, dt, status, bad)
    type(particle_store), intent(in) :: store
    type(physics), intent(in) :: prm
    type(neighbour_search), intent(in) :: search
    type(sweep_work), intent(in) :: work
    real(dp), intent(in) :: courant, dt_max
    real(dp), intent(out) :: dt
    integer(ik), intent(out) :: status, bad

    call step_prologue(store, prm, search, work, courant, dt_max, dt, status, bad)
    if (status /= step_ok) return
    call copy_rows(store%cap, store%n, store%state, work%y0)

    call stage_update(store%cap, store%n, store%kind, work%y0, store%rates, 0.5_dp*dt, store%state)
    call force_sweep(store, prm, search, work, status, later_stage=.true.)
    if (status /= 0) then
      bad = status
      status = step_left_grid
      return
    end if
    call symplectic_corrector(store%cap, store%n, store%kind, work%y0, store%rates, dt, store%state)
  end subroutine symplectic_step
end module weirsph_time_stages
