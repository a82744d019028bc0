!> Hydrostatic pressure extrapolation from the fluid onto a boundary particle b
!> (dummy walls, METHOD §4; inflow buffer, METHOD §5):
!>
!>   p_b = sum_f (p_f + rho_f g . (x_b - x_f)) w_bf / sum_f w_bf
!>
!> with w_bf = W_bf for walls (Adami, Hu & Adams 2012) and w_bf = W_bf V_f for the inflow
!> buffer (Federico et al. 2012). For g = (0, -g) the hydrostatic term is rho_f g (z_f - z_b).
!> Sources f are the fluid particles and the buffers that carry fluid values.
module weirsph_extrapolation
  use weirsph_kinds, only: dp, ik
  use weirsph_sph_types, only: sph_params, cell_grid, ix, iz, irho, ip, ivol, naux
  use weirsph_particle_kinds, only: is_fluid_source
  use weirsph_kernel, only: support_radius2, kernel_norm, kernel_tail, gauss_exp
  use weirsph_cell_list, only: row_range
  use weirsph_thin_plates, only: plate_near, pair_visible
  implicit none
  private
  public :: hydrostatic_extrapolation

contains

  !> Extrapolated pressure p of particle b; found = .false. (p = 0) if no source is in reach.
  pure subroutine hydrostatic_extrapolation(b, cap, state, kind, face, aux, prm, grid, cell_of, cell_start, order, &
                                            by_volume, p, found)
    integer(ik), intent(in) :: b, cap
    real(dp), intent(in) :: state(cap, *), aux(naux, *)
    integer(ik), intent(in) :: kind(*), face(*), cell_of(*), cell_start(*), order(*)
    type(sph_params), intent(in) :: prm
    type(cell_grid), intent(in) :: grid
    logical, intent(in) :: by_volume
    real(dp), intent(out) :: p
    logical, intent(out) :: found
    integer(ik) :: j, k, kfirst, klast, cx, cz, dcz
    real(dp) :: xb, zb, xbj, zbj, r2, w, sw, swp, phi, inv_d2, r2max
    logical :: near

    phi = kernel_norm(prm%dx)
    inv_d2 = 1.0_dp/(prm%dx*prm%dx)
    r2max = support_radius2(prm%dx)
    xb = state(b, ix)
    zb = state(b, iz)
    ! only a boundary particle near a thin plate can have a source hidden behind it
    near = prm%n_plates > 0
    if (near) near = plate_near(prm, xb, zb)
    cx = mod(cell_of(b) - 1, grid%ncx)
    cz = (cell_of(b) - 1)/grid%ncx
    sw = 0.0_dp
    swp = 0.0_dp
    do dcz = -1, 1
      call row_range(cx, cz + dcz, grid%ncx, grid%ncz, cell_start, kfirst, klast)
      do k = kfirst, klast
        j = order(k)
        if (.not. is_fluid_source(kind(j))) cycle
        xbj = xb - state(j, ix)
        zbj = zb - state(j, iz)
        r2 = xbj*xbj + zbj*zbj
        if (r2 >= r2max) cycle
        if (near) then
          if (.not. pair_visible(prm, state(j, ix), state(j, iz), xb, zb, face(b))) cycle
        end if
        w = phi*(gauss_exp(r2*inv_d2) - kernel_tail)
        if (by_volume) w = w*aux(ivol, j)
        sw = sw + w
        swp = swp + (aux(ip, j) + state(j, irho)*(prm%gx*xbj + prm%gz*zbj))*w
      end do
    end do
    found = sw > 0.0_dp
    p = 0.0_dp
    if (found) p = swp/sw
  end subroutine hydrostatic_extrapolation
end module weirsph_extrapolation
