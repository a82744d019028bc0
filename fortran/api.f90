!> The only file f2py wraps: plain subroutines on explicit-shape arrays that Python owns.
!>
!> Every real is real(c_double) and every integer integer(c_int32_t), so f2py maps them to
!> numpy float64 and int32. Arrays are intent(inout) or intent(in): nothing is allocated per
!> call. Arrays of shape (cap, k) are Fortran-ordered blocks; only the first n rows are used.
!> Grid arguments (xmin, zmin, cell_size, ncx, ncz) describe the cell list (cell_list.f90).

!> Kernel values W and gradient factors F (grad_i W = F x_ij) at squared distances r2.
subroutine kernel_values(n, r2, d, w, f)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_kernel, only: kernel_w, kernel_grad_factor
  implicit none
  integer(c_int32_t), intent(in) :: n
  real(c_double), intent(in) :: r2(n), d
  real(c_double), intent(inout) :: w(n), f(n)
  w = kernel_w(r2, d)
  f = kernel_grad_factor(r2, d)
end subroutine kernel_values

!> exp(-s2) as every pair sum evaluates it (kernel.f90: gauss_exp), for 0 <= s2 <= 9.
subroutine gaussian_exp(n, s2, e)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_kernel, only: gauss_exp
  implicit none
  integer(c_int32_t), intent(in) :: n
  real(c_double), intent(in) :: s2(n)
  real(c_double), intent(inout) :: e(n)
  e = gauss_exp(s2)
end subroutine gaussian_exp

!> Tait pressure p and sound speed c from density rho.
subroutine eos_pressure(n, rho, rho0, c0, p, c)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_eos, only: tait_pressure, tait_sound_speed
  implicit none
  integer(c_int32_t), intent(in) :: n
  real(c_double), intent(in) :: rho(n), rho0, c0
  real(c_double), intent(inout) :: p(n), c(n)
  p = tait_pressure(rho, rho0, c0)
  c = tait_sound_speed(rho, rho0, c0)
end subroutine eos_pressure

!> Density rho from Tait pressure p.
subroutine eos_density(n, p, rho0, c0, rho)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_eos, only: tait_density
  implicit none
  integer(c_int32_t), intent(in) :: n
  real(c_double), intent(in) :: p(n), rho0, c0
  real(c_double), intent(inout) :: rho(n)
  rho = tait_density(p, rho0, c0)
end subroutine eos_density

!> Set the OpenMP thread count (requested > 0) and report the count in use.
subroutine omp_threads(requested, actual)
  use, intrinsic :: iso_c_binding, only: c_int32_t
  !$ use omp_lib, only: omp_set_num_threads, omp_get_max_threads
  implicit none
  integer(c_int32_t), intent(in) :: requested
  integer(c_int32_t), intent(out) :: actual
  actual = 1
  !$ if (requested > 0) call omp_set_num_threads(requested)
  !$ actual = omp_get_max_threads()
end subroutine omp_threads

!> Every ordered pair (i, j), i /= j, with squared distance below support**2 (1 - 1e-12),
!> the kernel's own support test (kernel.f90), found through the cell list.
!> npairs may exceed max_pairs: then only the first max_pairs are stored (call again).
subroutine neighbour_pairs(n, x, z, support, xmin, zmin, cell_size, ncx, ncz, ncell1, cell_of, cell_start, order, &
                           max_pairs, pair_i, pair_j, npairs, status)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_cell_list, only: build_cell_list, neighbours_of
  use weirsph_kernel, only: kappa, support_radius2
  implicit none
  integer(c_int32_t), intent(in) :: n, ncx, ncz, ncell1, max_pairs
  real(c_double), intent(in) :: x(n), z(n), support, xmin, zmin, cell_size
  integer(c_int32_t), intent(inout) :: cell_of(n), cell_start(ncell1), order(n)
  integer(c_int32_t), intent(inout) :: pair_i(max_pairs), pair_j(max_pairs)
  integer(c_int32_t), intent(out) :: npairs, status
  integer(c_int32_t) :: i, nfound, stored
  real(c_double) :: r2max
  npairs = 0
  if (ncell1 < ncx*ncz + 1) then
    status = -1
    return
  end if
  call build_cell_list(n, x, z, xmin, zmin, cell_size, ncx, ncz, cell_of, cell_start, order, status)
  if (status /= 0) return
  r2max = support_radius2(support/kappa)
  do i = 1, n
    stored = min(npairs, max_pairs)
    call neighbours_of(i, x, z, ncx, ncz, cell_of, cell_start, order, r2max, pair_j(stored + 1:max_pairs), nfound)
    pair_i(stored + 1:min(stored + nfound, max_pairs)) = i
    npairs = npairs + nfound
  end do
end subroutine neighbour_pairs

!> The cell list alone (cell_list.f90), as every force sweep builds it: the neighbour
!> search's share of a step, for benchmarks/profile_step.py. status as force_sweep.
subroutine cell_list(n, x, z, xmin, zmin, cell_size, ncx, ncz, ncell1, cell_of, cell_start, order, status)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_cell_list, only: build_cell_list
  implicit none
  integer(c_int32_t), intent(in) :: n, ncx, ncz, ncell1
  real(c_double), intent(in) :: x(n), z(n), xmin, zmin, cell_size
  integer(c_int32_t), intent(inout) :: cell_of(n), cell_start(ncell1), order(n)
  integer(c_int32_t), intent(out) :: status
  if (ncell1 < ncx*ncz + 1) then
    status = -1
    return
  end if
  call build_cell_list(n, x, z, xmin, zmin, cell_size, ncx, ncz, cell_of, cell_start, order, status)
end subroutine cell_list

!> counts(i) = the number of particles j /= i with squared distance below support**2
!> (1 - 1e-12), as neighbour_pairs finds them, without storing the pairs (4 bytes a
!> particle instead of 8 a pair).
subroutine neighbour_counts(n, x, z, support, xmin, zmin, cell_size, ncx, ncz, ncell1, cell_of, cell_start, order, &
                            counts, status)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_cell_list, only: build_cell_list, neighbours_of
  use weirsph_kernel, only: kappa, support_radius2
  implicit none
  integer(c_int32_t), intent(in) :: n, ncx, ncz, ncell1
  real(c_double), intent(in) :: x(n), z(n), support, xmin, zmin, cell_size
  integer(c_int32_t), intent(inout) :: cell_of(n), cell_start(ncell1), order(n), counts(n)
  integer(c_int32_t), intent(out) :: status
  integer(c_int32_t) :: i, none(0)
  real(c_double) :: r2max
  if (ncell1 < ncx*ncz + 1) then
    status = -1
    return
  end if
  call build_cell_list(n, x, z, xmin, zmin, cell_size, ncx, ncz, cell_of, cell_start, order, status)
  if (status /= 0) return
  r2max = support_radius2(support/kappa)
  !$omp parallel do schedule(dynamic, 256) default(none) shared(n, x, z, ncx, ncz, cell_of, cell_start, order, counts, r2max) &
  !$omp private(i, none)
  do i = 1, n
    call neighbours_of(i, x, z, ncx, ncz, cell_of, cell_start, order, r2max, none, counts(i))
  end do
  !$omp end parallel do
end subroutine neighbour_counts

!> One force sweep (sweep.f90): EOS, wall pressure, and all rates. face and plates describe
!> the thin plates (thin_plates.f90; n_plates = 0: none, face all 0). status: 0 ok,
!> -1 cell_start too small, > 0 index of a particle outside the grid.
subroutine force_sweep(cap, n, state, m, kind, face, aux, rates, &
                       dx, rho0, c0, gx, gz, repulsion_d, correction, wall_repulsion, inflow, n_plates, plates, &
                       xmin, zmin, cell_size, ncx, ncz, ncell1, cell_of, cell_start, order, status)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_sph_types, only: sph_params, cell_grid, max_thin_plates
  use weirsph_sweep, only: sweep => force_sweep
  implicit none
  integer(c_int32_t), intent(in) :: cap, n, ncx, ncz, ncell1, wall_repulsion, inflow, n_plates
  real(c_double), intent(inout) :: state(cap, 5), aux(5, cap), rates(cap, 5)
  real(c_double), intent(in) :: m(cap)
  integer(c_int32_t), intent(in) :: kind(cap), face(cap)
  real(c_double), intent(in) :: plates(4, 16)  ! 16 = max_thin_plates (sph_types.f90)
  real(c_double), intent(in) :: dx, rho0, c0, gx, gz, repulsion_d, correction, xmin, zmin, cell_size
  integer(c_int32_t), intent(inout) :: cell_of(cap), cell_start(ncell1), order(cap)
  integer(c_int32_t), intent(out) :: status
  type(sph_params) :: prm
  type(cell_grid) :: grid
  if (ncell1 < ncx*ncz + 1 .or. n > cap .or. n_plates < 0 .or. n_plates > max_thin_plates) then
    status = -1
    return
  end if
  prm = sph_params(dx, rho0, c0, gx, gz, repulsion_d, correction, wall_repulsion /= 0, inflow /= 0, n_plates, plates)
  grid = cell_grid(xmin, zmin, cell_size, ncx, ncz)
  call sweep(cap, n, state, m, kind, face, aux, rates, prm, grid, cell_of, cell_start, order, status)
end subroutine force_sweep

!> One RK4 step (time_stages.f90). Returns dt taken, status (0 ok, 1 a particle left the
!> grid, 2 a non-finite rate, -1 bad workspace) and the offending particle (1-based).
subroutine rk4_step(cap, n, state, m, kind, face, aux, rates, y0, acc, &
                    dx, rho0, c0, gx, gz, repulsion_d, correction, wall_repulsion, inflow, n_plates, plates, &
                    xmin, zmin, cell_size, ncx, ncz, ncell1, cell_of, cell_start, order, &
                    courant, dt_max, dt, status, bad)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_sph_types, only: sph_params, cell_grid, max_thin_plates
  use weirsph_time_stages, only: step => rk4_step
  implicit none
  integer(c_int32_t), intent(in) :: cap, n, ncx, ncz, ncell1, wall_repulsion, inflow, n_plates
  real(c_double), intent(inout) :: state(cap, 5), aux(5, cap), rates(cap, 5), y0(cap, 5), acc(cap, 5)
  real(c_double), intent(in) :: m(cap)
  integer(c_int32_t), intent(in) :: kind(cap), face(cap)
  real(c_double), intent(in) :: plates(4, 16)  ! 16 = max_thin_plates (sph_types.f90)
  real(c_double), intent(in) :: dx, rho0, c0, gx, gz, repulsion_d, correction, xmin, zmin, cell_size
  integer(c_int32_t), intent(inout) :: cell_of(cap), cell_start(ncell1), order(cap)
  real(c_double), intent(in) :: courant, dt_max
  real(c_double), intent(out) :: dt
  integer(c_int32_t), intent(out) :: status, bad
  type(sph_params) :: prm
  type(cell_grid) :: grid
  dt = 0.0_c_double
  bad = 0
  if (ncell1 < ncx*ncz + 1 .or. n > cap .or. n_plates < 0 .or. n_plates > max_thin_plates) then
    status = -1
    return
  end if
  prm = sph_params(dx, rho0, c0, gx, gz, repulsion_d, correction, wall_repulsion /= 0, inflow /= 0, n_plates, plates)
  grid = cell_grid(xmin, zmin, cell_size, ncx, ncz)
  call step(cap, n, state, m, kind, face, aux, rates, y0, acc, prm, grid, cell_of, cell_start, order, &
            courant, dt_max, dt, status, bad)
end subroutine rk4_step

!> One step of the second-order symplectic scheme (time_stages.f90), two force sweeps.
!> Returns dt taken, status (0 ok, 1 a particle left the grid, 2 a non-finite rate, -1 bad
!> workspace) and the offending particle (1-based), as rk4_step; y0 is its work array.
subroutine symplectic_step(cap, n, state, m, kind, face, aux, rates, y0, &
                           dx, rho0, c0, gx, gz, repulsion_d, correction, wall_repulsion, inflow, n_plates, plates, &
                           xmin, zmin, cell_size, ncx, ncz, ncell1, cell_of, cell_start, order, &
                           courant, dt_max, dt, status, bad)
  use, intrinsic :: iso_c_binding, only: c_double, c_int32_t
  use weirsph_sph_types, only: sph_params, cell_grid, max_thin_plates
  use weirsph_time_stages, only: step => symplectic_step
  implicit none
  integer(c_int32_t), intent(in) :: cap, n, ncx, ncz, ncell1, wall_repulsion, inflow, n_plates
  real(c_double), intent(inout) :: state(cap, 5), aux(5, cap), rates(cap, 5), y0(cap, 5)
  real(c_double), intent(in) :: m(cap)
  integer(c_int32_t), intent(in) :: kind(cap), face(cap)
  real(c_double), intent(in) :: plates(4, 16)  ! 16 = max_thin_plates (sph_types.f90)
  real(c_double), intent(in) :: dx, rho0, c0, gx, gz, repulsion_d, correction, xmin, zmin, cell_size
  integer(c_int32_t), intent(inout) :: cell_of(cap), cell_start(ncell1), order(cap)
  real(c_double), intent(in) :: courant, dt_max
  real(c_double), intent(out) :: dt
  integer(c_int32_t), intent(out) :: status, bad
  type(sph_params) :: prm
  type(cell_grid) :: grid
  dt = 0.0_c_double
  bad = 0
  if (ncell1 < ncx*ncz + 1 .or. n > cap .or. n_plates < 0 .or. n_plates > max_thin_plates) then
    status = -1
    return
  end if
  prm = sph_params(dx, rho0, c0, gx, gz, repulsion_d, correction, wall_repulsion /= 0, inflow /= 0, n_plates, plates)
  grid = cell_grid(xmin, zmin, cell_size, ncx, ncz)
  call step(cap, n, state, m, kind, face, aux, rates, y0, prm, grid, cell_of, cell_start, order, &
            courant, dt_max, dt, status, bad)
end subroutine symplectic_step

!> Particle kind codes, for Python to check its own copy against.
subroutine particle_kind_codes(codes)
  use, intrinsic :: iso_c_binding, only: c_int32_t
  use weirsph_particle_kinds
  implicit none
  integer(c_int32_t), intent(inout) :: codes(5)
  codes = [kind_fluid, kind_wall, kind_wall_first, kind_inflow, kind_outflow]
end subroutine particle_kind_codes
