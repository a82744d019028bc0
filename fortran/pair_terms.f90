!> The physical terms of the fluid rates, one pure function per term and per pair (i, j),
!> in the form the neighbour sums of sweep.f90 add them up. They hold no state and read no
!> array: a sum gathers the pair's values into the records below and adds up what the terms
!> return, so each term can be read here next to METHOD, and inlines into the sum (-flto).
!>
!> Notation: x_ij = x_i - x_j, r = |x_ij|, grad_i W_ij = F x_ij (kernel.f90), so with
!> n_ij = -x_ij/r, n_ij . grad_i W_ij = -F r; V = m/rho; the aux fields of parameters.f90.
!>
!> What a term takes, in three records:
!>   particle_values  what one particle lends a pair (i, or its neighbour j): its position,
!>                    velocity, density and aux fields
!>   pair_geometry    the pair's x_ij, z_ij, r^2, r and the kernel's F
!>   pair_constants   the constants of a sweep's sums, from the parameter record once
!>
!> A new term is a new function here that takes these records, summed in a neighbour walk
!> (neighbour_walk.f90) behind its flag bit (parameters.f90): in the walk of sweep.f90's
!> fluid_rates if most scenes run it, else in a walk of its own (viscous_rates), since every
!> switch inside the shared walk slows it for all scenes.
module weirsph_pair_terms
  use weirsph_kinds, only: dp
  use weirsph_parameters, only: physics, flag_on, flag_hydrostatic_correction, flag_wall_repulsion, &
                                par_dx, par_gx, par_gz, par_repulsion_d, par_nu, &
                                ix, iz, iu, iw, irho, ip, ic, ivol, ihrc2, iphi, naux
  use weirsph_kernel, only: support_radius2, kernel_norm, gauss_exp
  implicit none
  private
  public :: particle_values, pair_geometry, pair_constants, values_of, geometry_of, constants_of
  public :: continuity_pair, pressure_pair, wall_repulsion_pair, viscous_pair

  !> What one particle lends to a pair term: position [m], velocity [m/s], density
  !> [kg/m^3], and the aux fields p [Pa], c [m/s], V [m^2], rho/(2 c^2), phi = g . x [m^2/s^2]
  type :: particle_values
    real(dp) :: x = 0.0_dp, z = 0.0_dp, u = 0.0_dp, w = 0.0_dp, rho = 1.0_dp
    real(dp) :: p = 0.0_dp, c = 0.0_dp, vol = 0.0_dp, hrc2 = 0.0_dp, phi = 0.0_dp
  end type particle_values

  !> One pair (i, j): x_ij, z_ij [m], r^2 [m^2], r [m] and F of grad_i W_ij = F x_ij [1/m^4]
  type :: pair_geometry
    real(dp) :: xij = 0.0_dp, zij = 0.0_dp, r2 = 0.0_dp, r = 0.0_dp, f = 0.0_dp
  end type pair_geometry

  !> The constants of one sweep's pair sums (METHOD §2-4), from the parameter record:
  !> fac, inv_d2 of F = fac exp(-r^2 inv_d2); the support r2max = (kappa d)^2 and
  !> s2max = r2max inv_d2; r02 = d^2, the repulsion's reach; eta2 = 0.01 d^2 of the
  !> viscosity; g; the repulsion strength D and nu; the two switches of the shared walk
  type :: pair_constants
    real(dp) :: fac = 0.0_dp, inv_d2 = 0.0_dp, r2max = 0.0_dp, s2max = 0.0_dp, r02 = 0.0_dp, eta2 = 0.0_dp
    real(dp) :: gx = 0.0_dp, gz = 0.0_dp, repulsion_d = 0.0_dp, nu = 0.0_dp
    logical :: corrected = .false., repulsion = .false.
  end type pair_constants

contains

  !> The constants of a sweep's pair sums from the parameter record and the flag word.
  pure type(pair_constants) function constants_of(prm) result(c)
    type(physics), intent(in) :: prm
    real(dp) :: dx
    dx = prm%v(par_dx)
    c%fac = -2.0_dp*kernel_norm(dx)/(dx*dx)
    c%inv_d2 = 1.0_dp/(dx*dx)
    c%r2max = support_radius2(dx)
    c%s2max = c%r2max*c%inv_d2
    c%r02 = dx*dx
    c%eta2 = 0.01_dp*dx*dx
    c%gx = prm%v(par_gx)
    c%gz = prm%v(par_gz)
    c%repulsion_d = prm%v(par_repulsion_d)
    c%nu = prm%v(par_nu)
    c%corrected = flag_on(prm, flag_hydrostatic_correction)
    c%repulsion = flag_on(prm, flag_wall_repulsion)
  end function constants_of

  !> The values particle j lends a pair, from the store's state and aux blocks.
  pure type(particle_values) function values_of(j, cap, state, aux) result(v)
    integer, intent(in) :: j, cap
    real(dp), intent(in) :: state(cap, *), aux(naux, *)
    v = particle_values(state(j, ix), state(j, iz), state(j, iu), state(j, iw), state(j, irho), &
                        aux(ip, j), aux(ic, j), aux(ivol, j), aux(ihrc2, j), aux(iphi, j))
  end function values_of

  !> The geometry of the pair (i, j) at x_ij, z_ij with r2 = x_ij^2 + z_ij^2 (as the walk
  !> found it), F from the kernel of the constants c.
  pure elemental type(pair_geometry) function geometry_of(xij, zij, r2, c) result(g)
    real(dp), intent(in) :: xij, zij, r2
    type(pair_constants), intent(in) :: c
    g = pair_geometry(xij, zij, r2, sqrt(r2), c%fac*gauss_exp(r2*c%inv_d2))
  end function geometry_of

  !> Continuity with Ferrari diffusion and the hydrostatic correction, METHOD §3:
  !>
  !>   Drho_i/Dt = rho_i sum_j V_j (u_i - u_j) . grad_i W_ij
  !>             - sum_j c_ij V_j (rho_i - rho_j + Pi_ij) n_ij . grad_i W_ij
  !>   c_ij      = max(c_i, c_j)
  !>   Pi_ij     = (1/2)(rho_i/c_i^2 + rho_j/c_j^2) (-g . x_ij)
  !>             = (hrc2_i + hrc2_j) (phi_j - phi_i)          (as evaluated; -g . x_ij = phi_j - phi_i)
  !>
  !> The pair's share of each sum: div = V_j (u_i - u_j) . x_ij F (times rho_i after the
  !> sum) and diff = c_ij V_j (rho_i - rho_j [+ Pi_ij]) F r. corrected = .false. is
  !> Ferrari's original (no Pi_ij). For g = (0, -g), -g . x_ij = g (z_i - z_j), the paper's form.
  pure elemental subroutine continuity_pair(a, b, g, corrected, div, diff)
    type(particle_values), intent(in) :: a, b   ! particle i, its neighbour j
    type(pair_geometry), intent(in) :: g
    logical, intent(in) :: corrected
    real(dp), intent(out) :: div, diff
    real(dp) :: drho
    div = b%vol*((a%u - b%u)*g%xij + (a%w - b%w)*g%zij)*g%f
    ! a select, not a branch: both are evaluated, so a vector loop needs no control flow
    drho = merge(a%rho - b%rho + (a%hrc2 + b%hrc2)*(b%phi - a%phi), a%rho - b%rho, corrected)
    diff = max(a%c, b%c)*b%vol*drho*g%f*g%r
  end subroutine continuity_pair

  !> Pressure gradient of Hu & Adams (2006), METHOD §3:
  !>
  !>   Du_i/Dt = -(1/m_i) sum_j (V_i^2 + V_j^2) pt_ij grad_i W_ij + g + f_rep
  !>   pt_ij   = (rho_j p_i + rho_i p_j)/(rho_i + rho_j)
  !>
  !> Returns the pair's factor (V_i^2 + V_j^2) pt_ij F of x_ij; the walk sums it times x_ij
  !> and divides by -m_i.
  pure elemental real(dp) function pressure_pair(a, b, g) result(fm)
    type(particle_values), intent(in) :: a, b   ! particle i, its neighbour j
    type(pair_geometry), intent(in) :: g
    real(dp) :: pt
    pt = (b%rho*a%p + a%rho*b%p)/(a%rho + b%rho)
    fm = (a%vol*a%vol + b%vol*b%vol)*pt*g%f
  end function pressure_pair

  !> First-layer wall repulsion, METHOD §4: a first-layer dummy j pushes fluid i closer
  !> than r0 = dx with
  !>
  !>   f_rep = D ((r0/r)^4 - (r0/r)^2) x_ij / r^2      (Monaghan 1994 form, soft exponents),
  !>
  !> zero at r0 and so at rest on the uniform lattice. Returns ((r0/r)^4 - (r0/r)^2)/r^2, the
  !> factor of x_ij (r2 = r^2, r02 = r0^2); the walk sums it for r < r0 and multiplies by D.
  pure elemental real(dp) function wall_repulsion_pair(r2, r02) result(frep)
    real(dp), intent(in) :: r2, r02
    real(dp) :: q2
    q2 = r02/r2
    frep = (q2*q2 - q2)/r2
  end function wall_repulsion_pair

  !> Laminar viscosity of Morris, Fox & Zhu (1997, J. Comput. Phys. 136, 214-226, eq. 8),
  !> with mu = rho nu:
  !>
  !>   Du_i/Dt += sum_j m_j (mu_i + mu_j) (x_ij . grad_i W_ij) / (rho_i rho_j (r^2 + 0.01 d^2)) u_ij
  !>            = (nu/rho_i) sum_j V_j (rho_i + rho_j) F r^2 / (r^2 + 0.01 d^2) u_ij
  !>
  !> (x_ij . grad_i W_ij = F r^2, m_j/rho_j = V_j, dx^2 for a dummy as in the pressure
  !> gradient). Returns V_j (rho_i + rho_j) F r^2/(r^2 + eta2)
  !> (eta2 = 0.01 d^2 keeps it finite as r -> 0), the factor of u_ij; the walk sums it times
  !> u_ij and multiplies by nu/rho_i. A dummy j carries the no-slip velocity of the wall
  !> (boundary_pressure.f90), so the wall drags the fluid as a wall at rest does.
  pure elemental real(dp) function viscous_pair(a, b, g, eta2) result(fv)
    type(particle_values), intent(in) :: a, b   ! particle i, its neighbour j
    type(pair_geometry), intent(in) :: g
    real(dp), intent(in) :: eta2
    fv = b%vol*(a%rho + b%rho)*g%f*g%r2/(g%r2 + eta2)
  end function viscous_pair
end module weirsph_pair_terms
