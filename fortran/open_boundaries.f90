!> Inflow buffer particles (METHOD §5, after Federico et al. 2012): pressure extrapolated
!> from the neighbouring fluid particles a assuming hydrostatic variation,
!>
!>   p_b = sum_a (p_a + rho_a g . (x_b - x_a)) W_ba V_a / sum_a W_ba V_a,
!>
!> (for g = (0, -g) the term is rho_a g (z_a - z_b)), clipped at zero; rho_b from the
!> inverse Tait EOS, V_b = m_b/rho_b. A buffer particle with no fluid neighbour keeps the
!> state Python gave it (hydrostatic in the imposed depth). Velocity is prescribed, so
!> untouched. Outflow particles are frozen and need nothing here.
module weirsph_open_boundaries
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, ix, iz, irho, ip, ic, ivol, irc2
  use weirsph_particle_kinds, only: kind_inflow, is_fluid_source
  use weirsph_kernel, only: support_radius2, kernel_norm, kernel_tail
  use weirsph_eos, only: tait_density, tait_sound_speed
  use weirsph_cell_list, only: row_range
  implicit none
  private
  public :: inflow_pressure

contains

  subroutine inflow_pressure(cap, n, state, m, kind, aux, prm, grid, cell_of, cell_start, order)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(inout) :: state(cap, *)
    real(dp), intent(in) :: m(*)
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(inout) :: aux(cap, *)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)

    integer(ik) :: i, j, k, kfirst, klast, cx, cz, dcz
    real(dp) :: xi, zi, xij, zij, r2, wv, sw, swp, pb, rhob, cb
    real(dp) :: phi, inv_d2, r2max

    phi = kernel_norm(prm%dx)
    inv_d2 = 1.0_dp/(prm%dx*prm%dx)
    r2max = support_radius2(prm%dx)

    !$omp parallel do schedule(static) default(none) &
    !$omp shared(n, state, m, kind, aux, prm, grid, cell_of, cell_start, order, phi, inv_d2, r2max) &
    !$omp private(i, j, k, kfirst, klast, cx, cz, dcz, xi, zi, xij, zij, r2, wv, sw, swp, pb, rhob, cb)
    do i = 1, n
      if (kind(i) /= kind_inflow) cycle
      xi = state(i, ix)
      zi = state(i, iz)
      cx = mod(cell_of(i) - 1, grid%ncx)
      cz = (cell_of(i) - 1)/grid%ncx
      sw = 0.0_dp
      swp = 0.0_dp
      do dcz = -1, 1
        call row_range(cx, cz + dcz, grid%ncx, grid%ncz, cell_start, kfirst, klast)
        do k = kfirst, klast
          j = order(k)
          if (.not. is_fluid_source(kind(j))) cycle
          xij = xi - state(j, ix)
          zij = zi - state(j, iz)
          r2 = xij*xij + zij*zij
          if (r2 >= r2max) cycle
          wv = phi*(exp(-r2*inv_d2) - kernel_tail)*aux(j, ivol)
          sw = sw + wv
          swp = swp + (aux(j, ip) + state(j, irho)*(prm%gx*xij + prm%gz*zij))*wv
        end do
      end do
      if (sw <= 0.0_dp) cycle
      pb = max(0.0_dp, swp/sw)
      rhob = tait_density(pb, prm%rho0, prm%c0)
      cb = tait_sound_speed(rhob, prm%rho0, prm%c0)
      state(i, irho) = rhob
      aux(i, ip) = pb
      aux(i, ic) = cb
      aux(i, ivol) = m(i)/rhob
      aux(i, irc2) = rhob/(cb*cb)
    end do
    !$omp end parallel do
  end subroutine inflow_pressure
end module weirsph_open_boundaries
