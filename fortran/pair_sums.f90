!> Right-hand sides of the fluid particles: one gather loop per particle i that writes only
!> to particle i (results do not depend on the thread count, nor on how the particles are
!> dealt out: dynamically, in chunks of 256, since walls and buffers cost next to nothing
!> here and fluid particles near a wall or the surface fewer pairs). METHOD §3:
!>
!>   Drho_i/Dt = rho_i sum_j V_j (u_i - u_j) . grad_i W_ij
!>             - sum_j c_ij V_j (rho_i - rho_j + Pi_ij) n_ij . grad_i W_ij          (continuity)
!>   Pi_ij     = (1/2)(rho_i/c_i^2 + rho_j/c_j^2) (-g . x_ij)                         (hydrostatic correction)
!>             = (aux(ihrc2, i) + aux(ihrc2, j)) (aux(iphi, j) - aux(iphi, i))          (as evaluated)
!>   Du_i/Dt   = -(1/m_i) sum_j (V_i^2 + V_j^2) pt_ij grad_i W_ij + g + f_rep        (Hu & Adams 2006)
!>   pt_ij     = (rho_j p_i + rho_i p_j)/(rho_i + rho_j)
!>
!> With grad_i W_ij = F x_ij and n_ij = -x_ij/r, n_ij . grad_i W_ij = -F r.
!> For g = (0, -g), -g . x_ij = g (z_i - z_j), the paper's form of Pi_ij.
!>
!> Wall repulsion (METHOD §4): first-layer dummies push fluid closer than r0 = dx with
!> f = D ((r0/r)^4 - (r0/r)^2) x_ij / r^2 (Monaghan 1994 form, soft exponents), which is
!> zero at r0 and so at rest on the uniform lattice.
module weirsph_pair_sums
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, ix, iz, iu, iw, irho, ip, ic, ivol, ihrc2, iphi, naux
  use weirsph_particle_kinds, only: kind_fluid, kind_wall_first, kind_inflow, kind_outflow
  use weirsph_kernel, only: support_radius2, kernel_norm, gauss_exp
  use weirsph_cell_list, only: row_range
  use weirsph_thin_plates, only: plate_near, pair_visible
  implicit none
  private
  public :: fluid_rates

contains

  subroutine fluid_rates(cap, n, state, m, kind, face, aux, rates, prm, grid, cell_of, cell_start, order)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(in) :: state(cap, *), m(*), aux(naux, *)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: rates(cap, *)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)

    integer(ik) :: i, j, k, kfirst, klast, cx, cz, dcz
    real(dp) :: xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, voli, phii
    real(dp) :: xij, zij, r2, r, f, volj, rhoj, pt, fm, q2, frep
    real(dp) :: sdiv, sdiff, sfx, sfz, srx, srz
    real(dp) :: fac, inv_d2, r2max, r02, gx, gz, drho
    logical :: use_corr, plates, near

    fac = -2.0_dp*kernel_norm(prm%dx)/(prm%dx*prm%dx)
    inv_d2 = 1.0_dp/(prm%dx*prm%dx)
    r2max = support_radius2(prm%dx)
    r02 = prm%dx*prm%dx
    use_corr = prm%correction /= 0.0_dp
    gx = prm%gx
    gz = prm%gz
    plates = prm%n_plates > 0

    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(n, state, m, kind, face, aux, rates, prm, grid, cell_of, cell_start, order) &
    !$omp shared(fac, inv_d2, r2max, r02, use_corr, plates, gx, gz) &
    !$omp private(i, j, k, kfirst, klast, cx, cz, dcz, xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, voli, phii) &
    !$omp private(xij, zij, r2, r, f, volj, rhoj, pt, fm, q2, frep, sdiv, sdiff, sfx, sfz, srx, srz, drho, near)
    do i = 1, n
      if (kind(i) /= kind_fluid) then
        ! buffers move with their own (prescribed or frozen) velocity; walls stay put
        if (kind(i) == kind_inflow .or. kind(i) == kind_outflow) then
          rates(i, ix) = state(i, iu)
          rates(i, iz) = state(i, iw)
        else
          rates(i, ix) = 0.0_dp
          rates(i, iz) = 0.0_dp
        end if
        rates(i, iu) = 0.0_dp
        rates(i, iw) = 0.0_dp
        rates(i, irho) = 0.0_dp
        cycle
      end if
      xi = state(i, ix)
      zi = state(i, iz)
      ui = state(i, iu)
      wi = state(i, iw)
      rhoi = state(i, irho)
      pi = aux(ip, i)
      ci = aux(ic, i)
      voli = aux(ivol, i)
      vi2 = voli*voli
      ai = aux(ihrc2, i)
      phii = aux(iphi, i)
      ! only a particle near a thin plate can have a neighbour hidden behind it
      near = plates
      if (near) near = plate_near(prm, xi, zi)
      cx = mod(cell_of(i) - 1, grid%ncx)
      cz = (cell_of(i) - 1)/grid%ncx
      sdiv = 0.0_dp
      sdiff = 0.0_dp
      sfx = 0.0_dp
      sfz = 0.0_dp
      srx = 0.0_dp
      srz = 0.0_dp
      do dcz = -1, 1
        call row_range(cx, cz + dcz, grid%ncx, grid%ncz, cell_start, kfirst, klast)
        do k = kfirst, klast
          j = order(k)
          xij = xi - state(j, ix)
          zij = zi - state(j, iz)
          r2 = xij*xij + zij*zij
          if (r2 >= r2max .or. j == i) cycle
          if (near) then
            if (.not. pair_visible(prm, xi, zi, state(j, ix), state(j, iz), face(j))) cycle
          end if
          f = fac*gauss_exp(r2*inv_d2)
          r = sqrt(r2)
          volj = aux(ivol, j)
          rhoj = state(j, irho)
          ! continuity: velocity divergence and Ferrari diffusion with Pi_ij
          sdiv = sdiv + volj*((ui - state(j, iu))*xij + (wi - state(j, iw))*zij)*f
          drho = rhoi - rhoj
          ! loop-invariant test: the compiler unswitches it, so a scene without the
          ! correction does not pay for Pi_ij
          if (use_corr) drho = drho + (ai + aux(ihrc2, j))*(aux(iphi, j) - phii)
          sdiff = sdiff + max(ci, aux(ic, j))*volj*drho*f*r
          ! momentum: Hu & Adams inter-particle pressure
          pt = (rhoj*pi + rhoi*aux(ip, j))/(rhoi + rhoj)
          fm = (vi2 + volj*volj)*pt*f
          sfx = sfx + fm*xij
          sfz = sfz + fm*zij
          if (kind(j) == kind_wall_first .and. r2 < r02) then
            q2 = r02/r2
            frep = (q2*q2 - q2)/r2
            srx = srx + frep*xij
            srz = srz + frep*zij
          end if
        end do
      end do
      rates(i, ix) = ui
      rates(i, iz) = wi
      rates(i, irho) = rhoi*sdiv + sdiff
      rates(i, iu) = -sfx/m(i) + gx
      rates(i, iw) = -sfz/m(i) + gz
      if (prm%wall_repulsion) then
        rates(i, iu) = rates(i, iu) + prm%repulsion_d*srx
        rates(i, iw) = rates(i, iw) + prm%repulsion_d*srz
      end if
    end do
    !$omp end parallel do
  end subroutine fluid_rates
end module weirsph_pair_sums
