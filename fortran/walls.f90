!> Dummy-particle walls (METHOD §4): pressure of each dummy particle extrapolated from its
!> fluid neighbours with the hydrostatic term of Adami, Hu & Adams (2012),
!>
!>   p_w = (sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf,
!>
!> clipped at zero (no wall suction), rho_w from the inverse Tait EOS, volume dx^2.
!> A dummy with no fluid neighbour keeps p = 0, rho = rho0.
module weirsph_walls
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, ix, iz, iu, iw, irho, ip, ic, ivol, irc2
  use weirsph_particle_kinds, only: is_wall, is_fluid_source
  use weirsph_kernel, only: support_radius2, kernel_norm, kernel_tail
  use weirsph_eos, only: tait_density, tait_sound_speed
  use weirsph_cell_list, only: row_range
  implicit none
  private
  public :: wall_pressure

contains

  subroutine wall_pressure(cap, n, state, kind, aux, prm, grid, cell_of, cell_start, order)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(inout) :: state(cap, *)
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(inout) :: aux(cap, *)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)

    integer(ik) :: i, j, k, kfirst, klast, cx, cz, dcz
    real(dp) :: xi, zi, xij, zij, r2, w, sw, swp, swh, pw, rhow, cw
    real(dp) :: phi, inv_d2, r2max

    phi = kernel_norm(prm%dx)
    inv_d2 = 1.0_dp/(prm%dx*prm%dx)
    r2max = support_radius2(prm%dx)

    !$omp parallel do schedule(static) default(none) &
    !$omp shared(n, state, kind, aux, prm, grid, cell_of, cell_start, order, phi, inv_d2, r2max) &
    !$omp private(i, j, k, kfirst, klast, cx, cz, dcz, xi, zi, xij, zij, r2, w, sw, swp, swh, pw, rhow, cw)
    do i = 1, n
      if (.not. is_wall(kind(i))) cycle
      xi = state(i, ix)
      zi = state(i, iz)
      cx = mod(cell_of(i) - 1, grid%ncx)
      cz = (cell_of(i) - 1)/grid%ncx
      sw = 0.0_dp
      swp = 0.0_dp
      swh = 0.0_dp
      do dcz = -1, 1
        call row_range(cx, cz + dcz, grid%ncx, grid%ncz, cell_start, kfirst, klast)
        do k = kfirst, klast
          j = order(k)
          if (.not. is_fluid_source(kind(j))) cycle
          xij = xi - state(j, ix)
          zij = zi - state(j, iz)
          r2 = xij*xij + zij*zij
          if (r2 >= r2max) cycle
          w = phi*(exp(-r2*inv_d2) - kernel_tail)
          sw = sw + w
          swp = swp + aux(j, ip)*w
          swh = swh + state(j, irho)*(prm%gx*xij + prm%gz*zij)*w
        end do
      end do
      if (sw > 0.0_dp) then
        pw = max(0.0_dp, (swp + swh)/sw)
      else
        pw = 0.0_dp
      end if
      rhow = tait_density(pw, prm%rho0, prm%c0)
      cw = tait_sound_speed(rhow, prm%rho0, prm%c0)
      state(i, irho) = rhow
      state(i, iu) = 0.0_dp
      state(i, iw) = 0.0_dp
      aux(i, ip) = pw
      aux(i, ic) = cw
      aux(i, ivol) = prm%dx*prm%dx
      aux(i, irc2) = rhow/(cw*cw)
    end do
    !$omp end parallel do
  end subroutine wall_pressure
end module weirsph_walls
