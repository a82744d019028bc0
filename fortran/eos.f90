!> Tait equation of state (Monaghan 1994), METHOD §1, with gamma = 7.
!>
!>   p = (rho0 c0^2 / 7) ((rho/rho0)^7 - 1),   c = c0 (rho/rho0)^3
module weirsph_eos
  use weirsph_kinds, only: dp
  implicit none
  private
  public :: tait_gamma, tait_pressure, tait_density, tait_sound_speed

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
end module weirsph_eos
