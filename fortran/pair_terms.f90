!> The physical terms of the fluid rates, one pure function per term and per pair (i, j),
!> in the form the neighbour walk of sweep.f90 (fluid_rates) sums them. They hold no state
!> and read no array: the walk gathers the pair's values and adds up what they return, so
!> each term can be read here next to METHOD, and inlines into the walk (-flto).
!>
!> Notation: x_ij = x_i - x_j, r = |x_ij|, grad_i W_ij = F x_ij (kernel.f90), so with
!> n_ij = -x_ij/r, n_ij . grad_i W_ij = -F r; V = m/rho; the aux fields of parameters.f90.
!>
!> A new term is a new function here, called behind its flag bit (parameters.f90): in the
!> walk of sweep.f90's fluid_rates if most scenes run it, else in a walk of its own
!> (viscous_rates), since every switch inside the shared walk slows it for all scenes.
module weirsph_pair_terms
  use weirsph_kinds, only: dp
  implicit none
  private
  public :: continuity_pair, pressure_pair, wall_repulsion_pair, viscous_pair

contains

  !> Continuity with Ferrari diffusion and the hydrostatic correction, METHOD §3:
  !>
  !>   Drho_i/Dt = rho_i sum_j V_j (u_i - u_j) . grad_i W_ij
  !>             - sum_j c_ij V_j (rho_i - rho_j + Pi_ij) n_ij . grad_i W_ij
  !>   c_ij      = max(c_i, c_j)
  !>   Pi_ij     = (1/2)(rho_i/c_i^2 + rho_j/c_j^2) (-g . x_ij)
  !>             = (hrc2_i + hrc2_j) (phi_j - phi_i)          (as evaluated; -g . x_ij = phi_j - phi_i)
  !>
  !> The pair's share of each sum: div = V_j (u_i - u_j) . x_ij F (times rho_i after the
  !> sum) and diff = c_ij V_j (rho_i - rho_j [+ Pi_ij]) F r. corrected = .false. is
  !> Ferrari's original (no Pi_ij). For g = (0, -g), -g . x_ij = g (z_i - z_j), the paper's form.
  pure elemental subroutine continuity_pair(ui, wi, uj, wj, xij, zij, f, r, volj, rhoi, rhoj, ci, cj, &
                                            hrc2i, hrc2j, phii, phij, corrected, div, diff)
    real(dp), intent(in) :: ui, wi, uj, wj, xij, zij, f, r, volj, rhoi, rhoj, ci, cj, hrc2i, hrc2j, phii, phij
    logical, intent(in) :: corrected
    real(dp), intent(out) :: div, diff
    real(dp) :: drho
    div = volj*((ui - uj)*xij + (wi - wj)*zij)*f
    drho = rhoi - rhoj
    if (corrected) drho = drho + (hrc2i + hrc2j)*(phij - phii)
    diff = max(ci, cj)*volj*drho*f*r
  end subroutine continuity_pair

  !> Pressure gradient of Hu & Adams (2006), METHOD §3:
  !>
  !>   Du_i/Dt = -(1/m_i) sum_j (V_i^2 + V_j^2) pt_ij grad_i W_ij + g + f_rep
  !>   pt_ij   = (rho_j p_i + rho_i p_j)/(rho_i + rho_j)
  !>
  !> Returns the pair's factor (V_i^2 + V_j^2) pt_ij F of x_ij (vi2 = V_i^2); the walk sums
  !> it times x_ij and divides by -m_i.
  pure elemental real(dp) function pressure_pair(vi2, volj, pi, pj, rhoi, rhoj, f) result(fm)
    real(dp), intent(in) :: vi2, volj, pi, pj, rhoi, rhoj, f
    real(dp) :: pt
    pt = (rhoj*pi + rhoi*pj)/(rhoi + rhoj)
    fm = (vi2 + volj*volj)*pt*f
  end function pressure_pair

  !> First-layer wall repulsion, METHOD §4: a first-layer dummy j pushes fluid i closer
  !> than r0 = dx with
  !>
  !>   f_rep = D ((r0/r)^4 - (r0/r)^2) x_ij / r^2      (Monaghan 1994 form, soft exponents),
  !>
  !> zero at r0 and so at rest on the uniform lattice. Returns ((r0/r)^4 - (r0/r)^2)/r^2, the
  !> factor of x_ij (r2 = r^2, r02 = r0^2); the walk sums it for r < r0 and multiplies by D.
  pure elemental real(dp) function wall_repulsion_pair(r2, r02) result(frep)
    real(dp), intent(in) :: r2, r02
    real(dp) :: q2
    q2 = r02/r2
    frep = (q2*q2 - q2)/r2
  end function wall_repulsion_pair

  !> Laminar viscosity of Morris, Fox & Zhu (1997, J. Comput. Phys. 136, 214-226, eq. 8),
  !> with mu = rho nu:
  !>
  !>   Du_i/Dt += sum_j m_j (mu_i + mu_j) (x_ij . grad_i W_ij) / (rho_i rho_j (r^2 + 0.01 d^2)) u_ij
  !>            = (nu/rho_i) sum_j V_j (rho_i + rho_j) F r^2 / (r^2 + 0.01 d^2) u_ij
  !>
  !> (x_ij . grad_i W_ij = F r^2, m_j/rho_j = V_j, dx^2 for a dummy as in the pressure
  !> gradient). Returns V_j (rho_i + rho_j) F r^2/(r^2 + eta2)
  !> (eta2 = 0.01 d^2 keeps it finite as r -> 0), the factor of u_ij; the walk sums it times
  !> u_ij and multiplies by nu/rho_i. A dummy j carries the no-slip velocity of the wall
  !> (boundary_pressure.f90), so the wall drags the fluid as a wall at rest does.
  pure elemental real(dp) function viscous_pair(volj, rhoi, rhoj, f, r2, eta2) result(fv)
    real(dp), intent(in) :: volj, rhoi, rhoj, f, r2, eta2
    fv = volj*(rhoi + rhoj)*f*r2/(r2 + eta2)
  end function viscous_pair
end module weirsph_pair_terms
