!> Dummy-particle walls (METHOD §4): each dummy particle takes the pressure extrapolated
!> from its fluid neighbours with the hydrostatic term of Adami, Hu & Adams (2012)
!> (extrapolation.f90, kernel weights), clipped at zero (no wall suction); rho_w from the
!> inverse Tait EOS, volume dx^2, velocity zero (walls at rest). A dummy with no fluid
!> neighbour has p = 0, rho = rho0.
module weirsph_walls
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, ix, iz, iu, iw, irho, ip, ic, ivol, ihrc2, iphi, naux
  use weirsph_particle_kinds, only: is_wall
  use weirsph_eos, only: tait_density, tait_sound_speed
  use weirsph_extrapolation, only: hydrostatic_extrapolation
  implicit none
  private
  public :: wall_pressure

contains

  subroutine wall_pressure(cap, n, state, kind, face, aux, prm, grid, cell_of, cell_start, order)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(inout) :: state(cap, *)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: aux(naux, *)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)
    integer(ik) :: i
    real(dp) :: pw, rhow, cw
    logical :: found

    ! walls read only fluid-source rows and write only their own rows: no race; dynamic
    ! chunks, as the dummies sit together at the end of the store or between the fluid
    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(cap, n, state, kind, face, aux, prm, grid, cell_of, cell_start, order) private(i, pw, rhow, cw, found)
    do i = 1, n
      if (.not. is_wall(kind(i))) cycle
      call hydrostatic_extrapolation(i, cap, state, kind, face, aux, prm, grid, cell_of, cell_start, order, &
                                     .false., pw, found)
      pw = max(0.0_dp, pw)
      rhow = tait_density(pw, prm%rho0, prm%c0)
      cw = tait_sound_speed(rhow, prm%rho0, prm%c0)
      state(i, irho) = rhow
      state(i, iu) = 0.0_dp
      state(i, iw) = 0.0_dp
      aux(ip, i) = pw
      aux(ic, i) = cw
      aux(ivol, i) = prm%dx*prm%dx
      aux(ihrc2, i) = 0.5_dp*rhow/(cw*cw)
      aux(iphi, i) = prm%gx*state(i, ix) + prm%gz*state(i, iz)
    end do
    !$omp end parallel do
  end subroutine wall_pressure
end module weirsph_walls
