!> Particle kinds: the integer tag Python stores per particle (python/weirsph/particles.py
!> mirrors these values; tests check that both agree).
module weirsph_particle_kinds
  use weirsph_kinds, only: ik
  implicit none
  private
  public :: kind_fluid, kind_wall, kind_wall_first, kind_inflow, kind_outflow
  public :: is_wall, is_fluid_source

  integer(ik), parameter :: kind_fluid = 0_ik       !< ordinary fluid particle (RK4 on x, u, rho)
  integer(ik), parameter :: kind_wall = 1_ik        !< dummy particle inside a wall
  integer(ik), parameter :: kind_wall_first = 2_ik  !< dummy on the fluid-solid interface: also repels (METHOD §4)
  integer(ik), parameter :: kind_inflow = 3_ik      !< inflow buffer particle: prescribed velocity (METHOD §5)
  integer(ik), parameter :: kind_outflow = 4_ik     !< outflow buffer particle: frozen fields (METHOD §5)

contains

  !> True for dummy wall particles of either layer.
  pure elemental logical function is_wall(k)
    integer(ik), intent(in) :: k
    is_wall = (k == kind_wall .or. k == kind_wall_first)
  end function is_wall

  !> True for particles whose pressure is a source for boundary extrapolation.
  pure elemental logical function is_fluid_source(k)
    integer(ik), intent(in) :: k
    is_fluid_source = (k == kind_fluid .or. k == kind_outflow)
  end function is_fluid_source
end module weirsph_particle_kinds
