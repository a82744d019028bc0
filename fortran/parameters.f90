!> What passes between Python and the core, named once: the parameter record's indices, the
!> flag word's bits, the store's column layout and the thin-plate limit. api.f90 exports all
!> of it (core_sizes, core_names), python/weirsph/core.py builds its calls from that export by
!> name, python/weirsph/particles.py builds the store's blocks from it (their widths and
!> column names), and tests/test_wrappers.py checks that Python's view agrees. A new aux
!> field is its index and name here and its use; api.f90 takes the blocks' widths from the
!> arrays (nstate, naux checked in sweep.f90: prepare_call).
!>
!> The record is a real(c_double) array of n_par entries, the flag word an integer whose bit
!> b (btest(flags, b)) switches a term on. A new scalar parameter is one par_ index here
!> and its line in record_layout; a new term's switch is one flag_ bit and its line in
!> flag_layout. Python then finds it by name; nothing else passes it along.
!>
!> Field layout of the arrays Python owns:
!>   state(:, 1:nstate) = x, z, u, w, rho   rates(:, 1:nstate) = dx/dt, dz/dt, du/dt, dw/dt, drho/dt
!>     (shape (cap, nstate), a column per field: the stage updates stream whole columns)
!>   aux(1:naux, :)     = p, c, V = m/rho, rho/(2 c^2), phi = g . x
!>     (shape (naux, cap), a particle's values side by side: the pair loops gather them all
!>     for every neighbour j, from one or two cache lines instead of five). The last two
!>     make the hydrostatic correction Pi_ij = (rho_i/(2c_i^2) + rho_j/(2c_j^2)) (phi_j - phi_i)
!>     (METHOD §3; -g . x_ij = phi_j - phi_i) an add, a subtract and a multiply per pair.
module weirsph_parameters
  use weirsph_kinds, only: dp, ik
  implicit none
  private
  public :: physics, flag_on, record_layout, flag_layout, state_layout, aux_layout

  !> the parameter record: index of each entry (METHOD §1-4)
  integer, parameter, public :: par_dx = 1           !< initial spacing = smoothing length d [m]
  integer, parameter, public :: par_rho0 = 2         !< reference density [kg/m^3]
  integer, parameter, public :: par_c0 = 3           !< reference sound speed [m/s]
  integer, parameter, public :: par_gx = 4           !< gravity, x [m/s^2]
  integer, parameter, public :: par_gz = 5           !< gravity, z [m/s^2]
  integer, parameter, public :: par_repulsion_d = 6  !< wall repulsion strength D [m^2/s^2]
  integer, parameter, public :: par_nu = 7           !< kinematic viscosity nu [m^2/s] (laminar_viscosity)
  integer, parameter, public :: par_eddy_nu0 = 8     !< constant part of the eddy viscosity nu_t [m^2/s] (turbulence)
  integer, parameter, public :: par_eddy_length = 9  !< length l of nu_t = l^2 |S|: Cs dx, or the mixing length's largest [m]
  integer, parameter, public :: par_eddy_kappa = 10  !< kappa of the mixing length's wall damping l <= kappa y (0: none) [-]
  integer, parameter, public :: par_eddy_ci = 11     !< C_I of the SPS isotropic stress (2/3) C_I dx^2 |S|^2 (0: none) [-]
  integer, parameter, public :: par_wall_roughness = 12  !< equivalent sand roughness ks of the log-law wall function (0: none) [m]
  integer, parameter, public :: par_wall_kappa = 13   !< von Karman's kappa of the wall function's log law [-]
  integer, parameter, public :: par_eddy_interval = 14  !< steps a held closure's acceleration serves (turbulence_held) [-]
  integer, parameter, public :: n_par = 14

  !> the flag word: bit of each switch
  integer, parameter, public :: flag_hydrostatic_correction = 0  !< Pi_ij in the diffusion (METHOD §3); off: Ferrari's original
  integer, parameter, public :: flag_wall_repulsion = 1          !< first-layer repulsion (METHOD §4)
  integer, parameter, public :: flag_inflow_pressure = 2         !< inflow buffer particles present (METHOD §5)
  integer, parameter, public :: flag_laminar_viscosity = 3       !< Morris et al. (1997) viscosity, no-slip walls
  integer, parameter, public :: flag_wall_suction = 4            !< dummy pressures below zero kept (METHOD §4)
  integer, parameter, public :: flag_tensile_control = 5         !< tensile-instability control (Sun et al. 2018)
  integer, parameter, public :: flag_turbulence = 6             !< eddy-viscosity closure, free-slip walls (turbulence.f90)
  integer, parameter, public :: flag_turbulence_held = 7        !< the closure walked once a step, held over its stages
  !> a step that walks no closure: every sweep adds the held acceleration of the last step that
  !> walked (with flag_turbulence_held; Python sets it for the steps between walks)
  integer, parameter, public :: flag_turbulence_reuse = 8
  !> the walls' dummies extrapolate their pressure linearly from a mirror point across the wall
  !> (the modified dynamic boundary condition, English et al. 2021; boundary_pressure.f90)
  integer, parameter, public :: flag_wall_mdbc = 9
  !> the walls' extrapolated pressure carries the centripetal acceleration of water turning
  !> along a curved wall besides gravity (boundary_pressure.f90)
  integer, parameter, public :: flag_wall_curvature = 10
  integer, parameter, public :: n_flags = 11
  integer, parameter, public :: no_flag = -1  !< owner of a record entry that every sweep reads

  !> store columns (state, rates) and aux fields
  integer, parameter, public :: ix = 1, iz = 2, iu = 3, iw = 4, irho = 5, nstate = 5
  integer, parameter, public :: ip = 1, ic = 2, ivol = 3, ihrc2 = 4, iphi = 5, naux = 5
  !> the columns of the turbulence closure's work array turb(ldt, n_turb) (turbulence.f90), a
  !> row per particle in the cell list's order (row k: particle order(k)), as `packed`, and
  !> rewritten by every sweep that runs the closure: nu_t [m^2/s], the SPS isotropic stress
  !> q = (2/3) C_I dx^2 |S|^2 [m^2/s^2], and the renormalisation matrix L = M^-1 of the
  !> particle's consistent gradient (symmetric: L_xx, L_xz, L_zz), and the acceleration of the
  !> log-law wall function's bed shear (x, z) [m/s^2] (zero without a wall roughness); then,
  !> a row per particle in the store's order (row i: particle i), the closure's whole
  !> acceleration (x, z) [m/s^2] of the step's first sweep, which the later sweeps of the step
  !> (and of the steps that reuse it, flag_turbulence_reuse) add again where
  !> flag_turbulence_held is on, and its nu_t [m^2/s] for their step limit
  integer, parameter, public :: it_nu = 1, it_q = 2, it_lxx = 3, it_lxz = 4, it_lzz = 5, it_wall_x = 6, it_wall_z = 7
  integer, parameter, public :: n_turb_cells = 7  !< the columns in the cell list's order
  integer, parameter, public :: it_held_x = 8, it_held_z = 9, it_held_nu = 10, n_turb = 10
  !> thin plates one call takes at most (thin_plates.f90)
  integer, parameter, public :: max_thin_plates = 16
  !> length of one exported name
  integer, parameter, public :: name_len = 32

  !> The record and the flag word as one value, as the internal modules take them.
  type :: physics
    real(dp) :: v(n_par) = 0.0_dp
    integer(ik) :: flags = 0_ik
  end type physics

contains

  !> Whether switch bit is on.
  pure elemental logical function flag_on(prm, bit)
    type(physics), intent(in) :: prm
    integer, intent(in) :: bit
    flag_on = btest(prm%flags, bit)
  end function flag_on

  !> Name of each record entry, by index, and the flag bit of the term that reads it
  !> (no_flag: every sweep does); Python may leave an entry out when its term is off.
  pure subroutine record_layout(names, owner)
    character(len=name_len), intent(out) :: names(n_par)
    integer, intent(out) :: owner(n_par)
    names = ""
    owner = no_flag
    names(par_dx) = "dx"
    names(par_rho0) = "rho0"
    names(par_c0) = "c0"
    names(par_gx) = "gx"
    names(par_gz) = "gz"
    names(par_repulsion_d) = "repulsion_d"
    owner(par_repulsion_d) = flag_wall_repulsion
    names(par_nu) = "nu"
    owner(par_nu) = flag_laminar_viscosity
    names(par_eddy_nu0) = "eddy_nu0"
    owner(par_eddy_nu0) = flag_turbulence
    names(par_eddy_length) = "eddy_length"
    owner(par_eddy_length) = flag_turbulence
    names(par_eddy_kappa) = "eddy_kappa"
    owner(par_eddy_kappa) = flag_turbulence
    names(par_eddy_ci) = "eddy_ci"
    owner(par_eddy_ci) = flag_turbulence
    names(par_wall_roughness) = "wall_roughness"
    owner(par_wall_roughness) = flag_turbulence
    names(par_wall_kappa) = "wall_kappa"
    owner(par_wall_kappa) = flag_turbulence
    names(par_eddy_interval) = "eddy_interval"
    owner(par_eddy_interval) = flag_turbulence_held
  end subroutine record_layout

  !> Name of each flag bit, by bit + 1.
  pure subroutine flag_layout(names)
    character(len=name_len), intent(out) :: names(n_flags)
    names = ""
    names(flag_hydrostatic_correction + 1) = "hydrostatic_correction"
    names(flag_wall_repulsion + 1) = "wall_repulsion"
    names(flag_inflow_pressure + 1) = "inflow_pressure"
    names(flag_laminar_viscosity + 1) = "laminar_viscosity"
    names(flag_wall_suction + 1) = "wall_suction"
    names(flag_tensile_control + 1) = "tensile_instability_control"
    names(flag_turbulence + 1) = "turbulence"
    names(flag_turbulence_held + 1) = "turbulence_held"
    names(flag_turbulence_reuse + 1) = "turbulence_reuse"
    names(flag_wall_mdbc + 1) = "mdbc"
    names(flag_wall_curvature + 1) = "wall_curvature"
  end subroutine flag_layout

  !> Name of each state (and rates) column.
  pure subroutine state_layout(names)
    character(len=name_len), intent(out) :: names(nstate)
    names(ix) = "x"
    names(iz) = "z"
    names(iu) = "u"
    names(iw) = "w"
    names(irho) = "rho"
  end subroutine state_layout

  !> Name of each aux field.
  pure subroutine aux_layout(names)
    character(len=name_len), intent(out) :: names(naux)
    names(ip) = "p"
    names(ic) = "c"
    names(ivol) = "vol"
    names(ihrc2) = "half_rho_c2"
    names(iphi) = "phi"
  end subroutine aux_layout
end module weirsph_parameters
