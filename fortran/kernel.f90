!> Truncated ("modified") Gaussian kernel of Colagrossi & Landrini (2003), METHOD §2.
!>
!>   W(r)     = phi [exp(-s^2) - exp(-kappa^2)],  s = r/d,  0 <= s <= kappa
!>   phi      = 1 / (pi d^2 (1 - (1 + kappa^2) exp(-kappa^2)))
!>   grad_i W = F(r) x_ij  with  F = -2 phi exp(-s^2) / d^2
!>
!> Writing the gradient as F x_ij means a pair needs one exp and no square root.
module weirsph_kernel
  use weirsph_kinds, only: dp
  implicit none
  private
  public :: kappa, kernel_norm, kernel_tail, kernel_w, kernel_grad_factor, support_radius2

  real(dp), parameter :: kappa = 3.0_dp                    !< support radius in units of d
  real(dp), parameter :: pi = 3.14159265358979323846_dp
  real(dp), parameter :: kernel_tail = exp(-kappa*kappa)   !< exp(-kappa^2), subtracted so W(kappa d) = 0
  !> Pairs at r >= kappa d (1 - 1e-12) are outside the support. W is continuous at kappa d
  !> but its gradient is not (F(kappa d) = -2 phi exp(-kappa^2)/d^2), and a lattice has pairs
  !> at exactly 3 d: excluding them by a margin far above round-off, rather than by the
  !> round-off of each r^2, keeps a particle's lattice neighbourhood symmetric (otherwise the
  !> bed row of the H/dx = 20 tank feels spurious 0.09 m/s^2 at rest). This also gives the
  !> paper's 28 neighbours of an interior lattice particle.
  real(dp), parameter :: support_margin = 1.0_dp - 1.0e-12_dp

contains

  !> Squared support radius (kappa d)^2, less the margin above.
  pure elemental real(dp) function support_radius2(d) result(r2max)
    real(dp), intent(in) :: d
    r2max = (kappa*d)**2*support_margin
  end function support_radius2

  !> Normalisation phi of the 2-D kernel for smoothing length d (METHOD §2).
  pure elemental real(dp) function kernel_norm(d) result(phi)
    real(dp), intent(in) :: d
    phi = 1.0_dp / (pi*d*d*(1.0_dp - (1.0_dp + kappa*kappa)*kernel_tail))
  end function kernel_norm

  !> Kernel value W at squared distance r2.
  pure elemental real(dp) function kernel_w(r2, d) result(w)
    real(dp), intent(in) :: r2, d
    if (r2 >= support_radius2(d)) then
      w = 0.0_dp
    else
      w = kernel_norm(d)*(exp(-r2/(d*d)) - kernel_tail)
    end if
  end function kernel_w

  !> Gradient factor F with grad_i W_ij = F x_ij, at squared distance r2.
  pure elemental real(dp) function kernel_grad_factor(r2, d) result(f)
    real(dp), intent(in) :: r2, d
    if (r2 >= support_radius2(d)) then
      f = 0.0_dp
    else
      f = -2.0_dp*kernel_norm(d)*exp(-r2/(d*d))/(d*d)
    end if
  end function kernel_grad_factor
end module weirsph_kernel
