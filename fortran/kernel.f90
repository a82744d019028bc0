!> Truncated ("modified") Gaussian kernel of Colagrossi & Landrini (2003), METHOD §2.
!>
!>   W(r)     = phi [exp(-s^2) - exp(-kappa^2)],  s = r/d,  0 <= s <= kappa
!>   phi      = 1 / (pi d^2 (1 - (1 + kappa^2) exp(-kappa^2)))
!>   grad_i W = F(r) x_ij  with  F = -2 phi exp(-s^2) / d^2
!>
!> Writing the gradient as F x_ij means a pair needs one exp and no square root, and that
!> exp is exp(-s^2) on 0 <= s^2 < kappa^2 only: gauss_exp evaluates it from a table and a
!> short polynomial, as accurate as the library exp and several times cheaper per pair.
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

  !> gauss_exp's table: exp(-j/64) for j = 0 .. 64 kappa^2 (577 values, 4.6 kB), evaluated
  !> by the compiler (correctly rounded).
  integer, parameter :: table_steps = 64
  integer, parameter :: table_last = nint(table_steps*kappa*kappa)
  integer :: table_j  ! the implied-do index of exp_table's constructor, never assigned at run time
  real(dp), parameter :: exp_table(0:table_last) = &
    [(exp(-real(table_j, dp)/real(table_steps, dp)), table_j = 0, table_last)]
  !> Taylor coefficients (-1)^k / k! of exp(-t), k = 0 .. 6
  !> 2^52: adding it to a value in [0, 2^51) rounds the value to an integer; its bit pattern
  real(dp), parameter :: round_shift = 4503599627370496.0_dp
  integer(int64), parameter :: round_shift_bits = transfer(round_shift, 0_int64)
  real(dp), parameter :: c2 = 1.0_dp/2.0_dp, c3 = 1.0_dp/6.0_dp, c4 = 1.0_dp/24.0_dp, &
                         c5 = 1.0_dp/120.0_dp, c6 = 1.0_dp/720.0_dp

contains

  !> exp(-s2) for 0 <= s2 <= kappa^2, the Gaussian of every pair (METHOD §2).
  !>
  !> s2 = j/64 + t with j the integer nearest 64 s2: 64 s2 is exact (a power of two) and so
  !> is t = s2 - j/64 (Sterbenz), |t| <= 1/128. Then exp(-s2) = exp(-j/64) exp(-t), the first
  !> factor from the table, the second from its Taylor polynomial to t^6, whose remainder
  !> (1/128)^7/7! = 3.5e-19 is far below the double-precision rounding 1.1e-16. Adding the
  !> small exp(-t) - 1 part last leaves the table's and the sum's roundings: within about
  !> 1 ulp of exp(-s2) (tests/test_kernel.py measures it in extended precision). No
  !> branch, no library call, the same result on every thread and machine.
  !>
  !> The polynomial goes by Estrin's scheme, not Horner's: the same operations on a chain of
  !> dependent ones half as long, so that a block's lanes (neighbour_blocks.f90) wait less
  !> on it: the sweep 7 to 10 % faster on AMD's AVX2 (benchmarks/README.md, "The blocks on
  !> AVX2"). The table stays: its entries are loaded lane by lane on AVX2, which has no fast
  !> gather, but a table-free exp (a reduction by ln 2 and a degree-11 polynomial, 30 more
  !> operations a pair) measured 3 to 6 % slower there still.
  !>
  !> j is found by adding 2^52, which rounds 64 s2 to an integer held in the low bits of the
  !> sum (ties to even), rather than by a conversion to an integer: x86 has no vector
  !> conversion from double to a 64-bit integer before AVX-512, and a 32-bit index halves
  !> the vector width, so this keeps the neighbour loop's vector code (sweep.f90) at full width.
  pure elemental real(dp) function gauss_exp(s2) result(e)
    real(dp), intent(in) :: s2
    integer(int64) :: j
    real(dp) :: y, t, t2
    y = real(table_steps, dp)*s2 + round_shift
    j = transfer(y, 0_int64) - round_shift_bits
    t = s2 - (y - round_shift)/real(table_steps, dp)
    ! exp(-t) - 1 is below 0.008 in size, so its rounding hardly reaches the sum
    t2 = t*t
    e = exp_table(j)*(-t*((1.0_dp - t*c2) + t2*((c3 - t*c4) + t2*(c5 - t*c6))))
    e = exp_table(j) + e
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
