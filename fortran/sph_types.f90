!> Plain parameter records passed between the internal modules (never module state).
!>
!> Field layout of the arrays Python owns:
!>   state(:, 1:5) = x, z, u, w, rho      rates(:, 1:5) = dx/dt, dz/dt, du/dt, dw/dt, drho/dt
!>     (shape (cap, 5), a column per field: the stage updates stream whole columns)
!>   aux(1:5, :)   = p, c, V = m/rho, rho/(2 c^2), phi = g . x
!>     (shape (5, cap), a particle's values side by side: the pair loops gather them all
!>     for every neighbour j, from one or two cache lines instead of five). The last two
!>     make the hydrostatic correction Pi_ij = (rho_i/(2c_i^2) + rho_j/(2c_j^2)) (phi_j - phi_i)
!>     (METHOD §3; -g . x_ij = phi_j - phi_i) an add, a subtract and a multiply per pair.
module weirsph_sph_types
  use weirsph_kinds, only: dp, ik
  implicit none
  private
  public :: sph_params, cell_grid
  public :: ix, iz, iu, iw, irho, ip, ic, ivol, ihrc2, iphi, nstate, naux, max_thin_plates

  integer, parameter :: ix = 1, iz = 2, iu = 3, iw = 4, irho = 5, nstate = 5
  integer, parameter :: ip = 1, ic = 2, ivol = 3, ihrc2 = 4, iphi = 5, naux = 5
  integer, parameter :: max_thin_plates = 16

  !> Physical and numerical constants of one run (METHOD §1-4).
  type :: sph_params
    real(dp) :: dx = 0.0_dp            !< initial spacing = smoothing length d [m]
    real(dp) :: rho0 = 1000.0_dp       !< reference density [kg/m^3]
    real(dp) :: c0 = 0.0_dp            !< reference sound speed [m/s]
    real(dp) :: gx = 0.0_dp, gz = 0.0_dp   !< gravity [m/s^2]
    real(dp) :: repulsion_d = 0.0_dp   !< wall repulsion strength D [m^2/s^2]
    real(dp) :: correction = 1.0_dp    !< /= 0: hydrostatic correction Pi_ij on, 0: Ferrari's original
    logical :: wall_repulsion = .true. !< first-layer repulsion on/off
    logical :: inflow = .false.        !< inflow buffer particles present (METHOD §5)
    integer(ik) :: n_plates = 0        !< thin plates (thin_plates.f90)
    !> per thin plate: mid-plane x, bottom z, top z, reach of its visibility test [m]
    real(dp) :: plate(4, max_thin_plates) = 0.0_dp
  end type sph_params

  !> Uniform cell grid covering the domain.
  type :: cell_grid
    real(dp) :: xmin = 0.0_dp, zmin = 0.0_dp, size = 0.0_dp
    integer(ik) :: ncx = 0, ncz = 0
  end type cell_grid
end module weirsph_sph_types
