!> Truncated ("modified") Gaussian kernel of Colagrossi & Landrini (2003), METHOD §2.
!>
!>   W(r)     = phi [exp(-s^2) - exp(-kappa^2)],  s = r/d,  0 <= s <= kappa
!>   phi      = 1 / (pi d^2 (1 - (1 + kappa^2) exp(-kappa^2)))
!>   grad_i W = F(r) x_ij  with  F = -2 phi exp(-s^2) / d^2
!>
!> Writing the gradient as F x_ij means a pair needs one exp and no square root, and that
!> exp is exp(-s^2) on 0 <= s^2 < kappa^2 only: gauss_exp evaluates it by a reduction to
!> |r| <= ln 2/2 and a polynomial, as accurate as the library exp and several times cheaper
!> per pair.
module weirsph_kernel
  use weirsph_kinds, only: dp
  use, intrinsic :: iso_fortran_env, only: int64
  implicit none
  private
  public :: kappa, kernel_norm, kernel_tail, kernel_w, kernel_grad_factor, support_radius2, gauss_exp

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

  !> gauss_exp's argument reduction exp(x) = 2^k exp(r), x = -s^2, k the integer nearest
  !> x/ln 2, r = x - k ln 2 (Cody & Waite: ln 2 in two parts, ln2_hi with 32 significant
  !> bits so that k ln2_hi is exact for |k| < 2^20)
  real(dp), parameter :: log2e = 1.4426950408889634_dp
  real(dp), parameter :: ln2_hi = 6.93147180369123816490e-01_dp, ln2_lo = 1.90821492927058770002e-10_dp
  !> 1.5 * 2^52: adding it to a value in (-2^51, 2^51) rounds the value to an integer held in
  !> the low bits of the sum (ties to even); its bit pattern
  real(dp), parameter :: round_shift = 6755399441055744.0_dp
  integer(int64), parameter :: round_shift_bits = transfer(round_shift, 0_int64)
  !> q(r) = (exp(r) - 1 - r)/r^2 on |r| <= ln 2 / 2, degree 9, near-minimax (Chebyshev fit,
  !> scripts/exp_coefficients.py): exp(r) = 1 + r + r^2 q(r) within 1.3e-17
  real(dp), parameter :: q0 = 0.5000000000000001_dp, q1 = 0.16666666666666669_dp, q2 = 0.041666666666624164_dp, &
                         q3 = 0.008333333333330065_dp, q4 = 0.0013888888917196719_dp, &
                         q5 = 0.00019841269863040545_dp, q6 = 2.4801521322368692e-05_dp, &
                         q7 = 2.7557268480310024e-06_dp, q8 = 2.7620075879983367e-07_dp, &
                         q9 = 2.5100375832561234e-08_dp

contains

  !> exp(-s2) for 0 <= s2 <= kappa^2, the Gaussian of every pair (METHOD §2).
  !>
  !> -s2 = k ln 2 + r with k the integer nearest -s2/ln 2 (-13 <= k <= 0) and |r| <= ln 2/2:
  !> k ln2_hi is exact and -s2 - k ln2_hi is too (Sterbenz: the two are within a factor 2),
  !> so r carries one rounding. exp(r) = 1 + (r + r^2 q(r)), the small part added last;
  !> 2^k is built in the exponent bits, and multiplying by it is exact. Within about 1 ulp
  !> of exp(-s2) (tests/test_kernel.py measures it in extended precision). No table, no
  !> branch, no library call: every lane of a vector loop evaluates it in registers (a
  !> table's entries are loaded lane by lane where the target has no fast gather, AVX2
  !> among them), and the result is the same on every thread and machine.
  !>
  !> k is found by adding 1.5 * 2^52, which rounds to an integer held in the low bits of the
  !> sum, rather than by a conversion to an integer: x86 has no vector conversion from double
  !> to a 64-bit integer before AVX-512, so this keeps the neighbour loop's vector code
  !> (neighbour_blocks.f90) at full width on AVX2.
  pure elemental real(dp) function gauss_exp(s2) result(e)
    real(dp), intent(in) :: s2
    real(dp) :: y, k, r, r2, r4, q
    y = s2*(-log2e) + round_shift
    k = y - round_shift
    r = (-s2 - k*ln2_hi) - k*ln2_lo
    ! q by Estrin's scheme: the same operations as Horner's, on a dependency chain a third
    ! as long, so that the lanes' exponentials overlap the rest of a block
    r2 = r*r
    r4 = r2*r2
    q = ((q0 + q1*r) + (q2 + q3*r)*r2) + ((q4 + q5*r) + (q6 + q7*r)*r2)*r4 + (q8 + q9*r)*(r4*r4)
    e = 1.0_dp + (r + r2*q)
    ! 2^k: k + 1023 in the exponent field (k is in y's low bits, two's complement)
    e = e*transfer(ishft(transfer(y, 0_int64) - round_shift_bits + 1023_int64, 52), 0.0_dp)
  end function gauss_exp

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
      w = kernel_norm(d)*(gauss_exp(r2/(d*d)) - kernel_tail)
    end if
  end function kernel_w

  !> Gradient factor F with grad_i W_ij = F x_ij, at squared distance r2.
  pure elemental real(dp) function kernel_grad_factor(r2, d) result(f)
    real(dp), intent(in) :: r2, d
    if (r2 >= support_radius2(d)) then
      f = 0.0_dp
    else
      f = -2.0_dp*kernel_norm(d)*gauss_exp(r2/(d*d))/(d*d)
    end if
  end function kernel_grad_factor
end module weirsph_kernel
