!> Kind parameters shared by every weirsph module.
!>
!> Reals are C doubles so that f2py maps them to float64 (numpy 'd') in the wrapped API.
module weirsph_kinds
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  implicit none
  private
  public :: dp, ik

  integer, parameter :: dp = c_double    !< real kind of every physical quantity
  integer, parameter :: ik = c_int32_t   !< integer kind of particle indices and kinds
end module weirsph_kinds
