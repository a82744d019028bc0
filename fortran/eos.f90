!> Tait equation of state (Monaghan 1994), METHOD §1, with gamma = 7.
!>
!>   p = (rho0 c0^2 / 7) ((rho/rho0)^7 - 1),   c = c0 (rho/rho0)^3
!>
!> set_aux fills a particle's five aux fields (parameters.f90) from its pressure, density,
!> volume and position: every kind of particle (fluid, walls, buffers) gets them here.
module weirsph_eos
  use weirsph_kinds, only: dp
  use, intrinsic :: iso_fortran_env, only: int64
  use weirsph_parameters, only: physics, par_rho0, par_c0, par_gx, par_gz, ip, ic, ivol, ihrc2, iphi, naux
  implicit none
  private
  public :: tait_gamma, tait_pressure, tait_density, tait_sound_speed, set_aux, seventh_root

  real(dp), parameter :: tait_gamma = 7.0_dp
  integer :: table_r  ! the implied-do index of root_table's constructor, never assigned at run time
  !> 2^(r/7), r = 0 .. 6, evaluated by the compiler (correctly rounded)
  real(dp), parameter :: root_table(0:6) = [(2.0_dp**(real(table_r, dp)/7.0_dp), table_r = 0, 6)]
  integer(int64), parameter :: mantissa_bits = 4503599627370495_int64   !< 2^52 - 1
  integer(int64), parameter :: exponent_one = 4607182418800017408_int64 !< the bits of 1.0

contains

  !> Pressure from density.
  pure elemental real(dp) function tait_pressure(rho, rho0, c0) result(p)
    real(dp), intent(in) :: rho, rho0, c0
    real(dp) :: q, q2
    q = rho/rho0
    q2 = q*q
    p = rho0*c0*c0/tait_gamma*(q2*q2*q2*q - 1.0_dp)
  end function tait_pressure

  !> Density from pressure (inverse of tait_pressure): rho0 (1 + 7 p / (rho0 c0^2))^(1/7).
  pure elemental real(dp) function tait_density(p, rho0, c0) result(rho)
    real(dp), intent(in) :: p, rho0, c0
    rho = rho0*seventh_root(1.0_dp + tait_gamma*p/(rho0*c0*c0))
  end function tait_density

  !> a^(1/7), from IEEE + - * / alone, so that it rounds alike on every CPU (the library's
  !> pow picks an implementation by CPU and differs in the last bit). a = 2^(7q) g with
  !> g = 2^r f, f in [1, 2) and 0 <= r < 7, read from a's bits; g^(1/7) by five Newton steps
  !> from 2^(r/7) (1 + (f - 1)/7) (the start is at most 0.04 off, and each step squares the
  !> relative error, times 3), then times 2^q exactly. Within 1 ulp of a^(1/7)
  !> (tests/test_eos.py); 0 at 0, NaN below, a itself at +inf and NaN. a is taken normal:
  !> tait_density's 1 + 7 p/(rho0 c0^2) is 0 or at least 2^-53.
  pure elemental real(dp) function seventh_root(a) result(y)
    real(dp), intent(in) :: a
    integer(int64) :: bits, e, q, r
    real(dp) :: g, y6
    integer :: k
    if (.not. (a > 0.0_dp) .or. a > huge(a)) then
      y = a
      if (a < 0.0_dp) y = (a - a)/(a - a)   ! NaN, as the real root of a negative number is not taken
      return
    end if
    bits = transfer(a, 0_int64)
    e = ishft(bits, -52) - 1023
    r = modulo(e, 7_int64)
    q = (e - r)/7
    g = transfer(ior(iand(bits, mantissa_bits), ishft(r + 1023_int64, 52)), 1.0_dp)   ! 2^r f, exact
    y = root_table(r)*(1.0_dp + (transfer(ior(iand(bits, mantissa_bits), exponent_one), 1.0_dp) - 1.0_dp)/7.0_dp)
    do k = 1, 5
      y6 = y*y*y
      y6 = y6*y6
      y = y - (y*y6 - g)/(7.0_dp*y6)
    end do
    y = y*transfer(ishft(q + 1023_int64, 52), 1.0_dp)
  end function seventh_root

  !> Local sound speed c = sqrt(dp/drho) = c0 (rho/rho0)^((gamma-1)/2).
  pure elemental real(dp) function tait_sound_speed(rho, rho0, c0) result(c)
    real(dp), intent(in) :: rho, rho0, c0
    real(dp) :: q
    q = rho/rho0
    c = c0*q*q*q
  end function tait_sound_speed

  !> The aux fields of one particle: p, c = c(rho) (Tait), V = vol, rho/(2 c^2) and
  !> phi = g . x, at density rho, pressure p, volume vol and position (x, z).
  pure subroutine set_aux(a, prm, p, rho, vol, x, z)
    real(dp), intent(inout) :: a(naux)
    type(physics), intent(in) :: prm
    real(dp), intent(in) :: p, rho, vol, x, z
    real(dp) :: c
    c = tait_sound_speed(rho, prm%v(par_rho0), prm%v(par_c0))
    a(ip) = p
    a(ic) = c
    a(ivol) = vol
    a(ihrc2) = 0.5_dp*rho/(c*c)
    a(iphi) = prm%v(par_gx)*x + prm%v(par_gz)*z
  end subroutine set_aux
end module weirsph_eos
