!> One force sweep: every right-hand side for every particle from the current state.
!>
!>   1. cell list (neighbour search)
!>   2. fluid and buffer pressure from the Tait EOS (METHOD §1)
!>   3. dummy-wall pressure extrapolated from the fluid (METHOD §4)
!>   4. inflow-buffer pressure extrapolated from the fluid (METHOD §5), if the scene has one
!>   5. fluid pair sums (METHOD §3)
module weirsph_sweep
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, ix, iz, irho, ip, ic, ivol, ihrc2, iphi, naux
  use weirsph_particle_kinds, only: is_wall
  use weirsph_eos, only: tait_pressure, tait_sound_speed
  use weirsph_cell_list, only: build_cell_list
  use weirsph_walls, only: wall_pressure
  use weirsph_pair_sums, only: fluid_rates
  use weirsph_open_boundaries, only: inflow_pressure
  implicit none
  private
  public :: force_sweep, fluid_eos

contains

  !> Pressure, sound speed, volume, rho/(2 c^2) and phi = g . x of every non-wall particle.
  subroutine fluid_eos(cap, n, state, m, kind, aux, prm)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(in) :: state(cap, *), m(*)
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(inout) :: aux(naux, *)
    type(sph_params), intent(in) :: prm
    integer(ik) :: i
    real(dp) :: rho, c
    !$omp parallel do schedule(static) default(none) shared(n, state, m, kind, aux, prm) private(i, rho, c)
    do i = 1, n
      if (is_wall(kind(i))) cycle
      rho = state(i, irho)
      c = tait_sound_speed(rho, prm%rho0, prm%c0)
      aux(ip, i) = tait_pressure(rho, prm%rho0, prm%c0)
      aux(ic, i) = c
      aux(ivol, i) = m(i)/rho
      aux(ihrc2, i) = 0.5_dp*rho/(c*c)
      aux(iphi, i) = prm%gx*state(i, ix) + prm%gz*state(i, iz)
    end do
    !$omp end parallel do
  end subroutine fluid_eos

  !> Evaluate all rates. status = 0, or the index of a particle outside the grid.
  subroutine force_sweep(cap, n, state, m, kind, face, aux, rates, prm, grid, cell_of, cell_start, order, status)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(inout) :: state(cap, *)
    real(dp), intent(in) :: m(*)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: aux(naux, *), rates(cap, *)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(out) :: cell_of(*), cell_start(*), order(*)
    integer(ik), intent(out) :: status

    call build_cell_list(n, state(:, ix), state(:, iz), grid%xmin, grid%zmin, grid%size, grid%ncx, grid%ncz, &
                         cell_of, cell_start, order, status)
    if (status /= 0) return
    call fluid_eos(cap, n, state, m, kind, aux, prm)
    call wall_pressure(cap, n, state, kind, face, aux, prm, grid, cell_of, cell_start, order)
    if (prm%inflow) call inflow_pressure(cap, n, state, m, kind, face, aux, prm, grid, cell_of, cell_start, order)
    call fluid_rates(cap, n, state, m, kind, face, aux, rates, prm, grid, cell_of, cell_start, order)
  end subroutine force_sweep
end module weirsph_sweep
