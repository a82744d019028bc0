!> Tait equation of state (Monaghan 1994), METHOD §1, with gamma = 7.
!>
!>   p = (rho0 c0^2 / 7) ((rho/rho0)^7 - 1),   c = c0 (rho/rho0)^3
!>
!> set_aux fills a particle's five aux fields (parameters.f90) from its pressure, density,
!> volume and position: every kind of particle (fluid, walls, buffers) gets them here.
module weirsph_eos
  use weirsph_kinds, only: dp
  use weirsph_parameters, only: physics, par_rho0, par_c0, par_gx, par_gz, ip, ic, ivol, ihrc2, iphi, naux
  implicit none
  private
  public :: tait_gamma, tait_pressure, tait_density, tait_sound_speed, set_aux

  real(dp), parameter :: tait_gamma = 7.0_dp

contains

  !> Pressure from density.
  pure elemental real(dp) function tait_pressure(rho, rho0, c0) result(p)
    real(dp), intent(in) :: rho, rho0, c0
    real(dp) :: q, q2
    q = rho/rho0
    q2 = q*q
    p = rho0*c0*c0/tait_gamma*(q2*q2*q2*q - 1.0_dp)
  end function tait_pressure

  !> Density from pressure (inverse of tait_pressure).
  pure elemental real(dp) function tait_density(p, rho0, c0) result(rho)
    real(dp), intent(in) :: p, rho0, c0
    rho = rho0*(1.0_dp + tait_gamma*p/(rho0*c0*c0))**(1.0_dp/tait_gamma)
  end function tait_density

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
