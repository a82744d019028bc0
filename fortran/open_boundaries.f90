!> Inflow buffer particles (METHOD §5, after Federico et al. 2012): pressure extrapolated
!> from the neighbouring fluid particles a assuming hydrostatic variation,
!>
!>   p_b = sum_a (p_a + rho_a g (z_a - z_b)) W_ba V_a / sum_a W_ba V_a   (extrapolation.f90),
!>
!> clipped at zero; rho_b from the inverse Tait EOS, V_b = m_b/rho_b. A buffer particle
!> with no fluid neighbour keeps the state Python gave it (hydrostatic in the imposed
!> depth). Velocity is prescribed, so untouched. Outflow particles are frozen: nothing here.
module weirsph_open_boundaries
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, irho, ip, ic, ivol, ihrc2, iphi, naux
  use weirsph_particle_kinds, only: kind_inflow
  use weirsph_eos, only: tait_density, tait_sound_speed
  use weirsph_extrapolation, only: hydrostatic_extrapolation
  implicit none
  private
  public :: inflow_pressure

contains

  subroutine inflow_pressure(cap, n, state, m, kind, face, aux, prm, grid, cell_of, cell_start, order)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(inout) :: state(cap, *)
    real(dp), intent(in) :: m(*)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: aux(naux, *)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)
    integer(ik) :: i
    real(dp) :: pb, rhob, cb
    logical :: found

    ! buffer rows are not sources (is_fluid_source), so each iteration reads no row it writes
    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(cap, n, state, m, kind, face, aux, prm, grid, cell_of, cell_start, order) private(i, pb, rhob, cb, found)
    do i = 1, n
      if (kind(i) /= kind_inflow) cycle
      call hydrostatic_extrapolation(i, cap, state, kind, face, aux, prm, grid, cell_of, cell_start, order, &
                                     .true., pb, found)
      if (.not. found) cycle
      pb = max(0.0_dp, pb)
      rhob = tait_density(pb, prm%rho0, prm%c0)
      cb = tait_sound_speed(rhob, prm%rho0, prm%c0)
      state(i, irho) = rhob
      aux(ip, i) = pb
      aux(ic, i) = cb
      aux(ivol, i) = m(i)/rhob
      aux(ihrc2, i) = 0.5_dp*rhob/(cb*cb)  ! (phi: fluid_eos has set it)
    end do
    !$omp end parallel do
  end subroutine inflow_pressure
end module weirsph_open_boundaries
