!> One force sweep: every right-hand side for every particle from the current state.
!>
!>   1. cell list (neighbour search, cell_list.f90)
!>   2. aux fields of the fluid and the buffers from the Tait EOS (METHOD §1): fluid_eos
!>   3. pressure of the dummy walls (METHOD §4) and of the inflow buffer (METHOD §5), by
!>      extrapolation from the fluid of step 2: boundary_pressure.f90
!>   4. fluid rates (METHOD §3-4): fluid_rates, one neighbour walk over the pair terms of
!>      pair_terms.f90 that every scene runs (continuity, pressure gradient, repulsion), in
!>      blocks of candidates for the vector units (neighbour_blocks.f90)
!>   5. optional terms that most scenes leave off, each its own walk behind its flag:
!>      viscous_rates (the laminar viscosity)
!>
!> prepare_call is the check and set-up that every api.f90 routine taking the store does
!> before it calls in here.
module weirsph_sweep
  use weirsph_kinds, only: dp, ik
  use weirsph_parameters, only: physics, flag_on, flag_hydrostatic_correction, flag_wall_repulsion, flag_laminar_viscosity, &
                                n_par, &
                                par_dx, par_rho0, par_c0, par_gx, par_gz, par_repulsion_d, par_nu, max_thin_plates, &
                                ix, iz, iu, iw, irho, ip, ic, ivol, ihrc2, iphi, naux
  use weirsph_particle_kinds, only: is_wall, kind_fluid, kind_wall_first, kind_inflow, kind_outflow
  use weirsph_kernel, only: kappa, support_radius2, kernel_norm, gauss_exp
  use weirsph_eos, only: tait_pressure, set_aux
  use weirsph_cell_list, only: cell_grid, make_grid, build_cell_list, candidate_ranges, walk_rows, walk_reach
  use weirsph_thin_plates, only: plate_set, plate_near, pair_visible
  use weirsph_boundary_pressure, only: boundary_pressure
  use weirsph_pair_terms, only: continuity_pair, pressure_pair, wall_repulsion_pair, viscous_pair
  use weirsph_neighbour_blocks, only: lanes, lane_pos, n_packed, pk_x, pk_z, pk_wall_first, pack_neighbours, &
                                      pair_block, lane_sum
  implicit none
  private
  public :: prepare_call, force_sweep, fluid_eos

contains

  !> Check the arguments of a call from Python and gather them: status = -1 if cell_start
  !> (ncell1 entries) is too short for the grid, n > cap, the record does not have n_par
  !> entries (nrec), the plate geometry not max_thin_plates columns (ncols), the plate
  !> count is outside 0 .. max_thin_plates, the work array packed not at least n + lanes
  !> rows (ldp) of n_packed columns (npack) or the cells smaller than half the support
  !> (the walk reaches walk_reach cells, cell_list.f90); else status = 0.
  subroutine prepare_call(cap, n, nrec, record, flags, n_plates, ncols, plate_geometry, &
                          ncell1, xmin, zmin, cell_size, ncx, ncz, ldp, npack, prm, plates, grid, status)
    integer(ik), intent(in) :: cap, n, nrec, flags, n_plates, ncols, ncell1, ncx, ncz, ldp, npack
    real(dp), intent(in) :: record(nrec), plate_geometry(4, ncols), xmin, zmin, cell_size
    type(physics), intent(out) :: prm
    type(plate_set), intent(out) :: plates
    type(cell_grid), intent(out) :: grid
    integer(ik), intent(out) :: status
    call make_grid(ncell1, xmin, zmin, cell_size, ncx, ncz, grid, status)
    if (n > cap .or. nrec /= n_par .or. ncols /= max_thin_plates .or. n_plates < 0 .or. n_plates > max_thin_plates &
        .or. ldp < n + lanes .or. npack /= n_packed) status = -1
    if (nrec == n_par) then
      if (walk_reach*cell_size < kappa*record(par_dx)) status = -1
    end if
    if (status /= 0) return
    prm = physics(record, flags)
    plates = plate_set(n_plates, plate_geometry)
  end subroutine prepare_call

  !> Aux fields of every particle that is not a wall, from its density (Tait EOS).
  subroutine fluid_eos(cap, n, state, m, kind, aux, prm)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(in) :: state(cap, *), m(*)
    integer(ik), intent(in) :: kind(*)
    real(dp), intent(inout) :: aux(naux, *)
    type(physics), intent(in) :: prm
    integer(ik) :: i
    real(dp) :: rho
    !$omp parallel do schedule(static) default(none) shared(n, state, m, kind, aux, prm) private(i, rho)
    do i = 1, n
      if (is_wall(kind(i))) cycle
      rho = state(i, irho)
      call set_aux(aux(:, i), prm, tait_pressure(rho, prm%v(par_rho0), prm%v(par_c0)), rho, m(i)/rho, &
                   state(i, ix), state(i, iz))
    end do
    !$omp end parallel do
  end subroutine fluid_eos

  !> Evaluate all rates. status = 0, or the index of a particle outside the grid. packed
  !> (ldp >= n + lanes rows) is the work array of the fluid rates' neighbour blocks.
  subroutine force_sweep(cap, n, state, m, kind, face, aux, rates, prm, plates, grid, cell_of, cell_start, order, &
                         ldp, packed, status)
    integer(ik), intent(in) :: cap, n, ldp
    real(dp), intent(inout) :: state(cap, *)
    real(dp), intent(in) :: m(*)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: aux(naux, *), rates(cap, *), packed(ldp, n_packed)
    type(physics), intent(in) :: prm
    type(plate_set), intent(in) :: plates
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(out) :: cell_of(*), cell_start(*), order(*)
    integer(ik), intent(out) :: status

    call build_cell_list(n, state(:, ix), state(:, iz), grid, cell_of, cell_start, order, status)
    if (status /= 0) return
    call fluid_eos(cap, n, state, m, kind, aux, prm)
    call boundary_pressure(cap, n, state, m, kind, face, aux, prm, plates, grid, cell_of, cell_start, order)
    call pack_neighbours(cap, n, ldp, state, kind, aux, order, packed)
    call fluid_rates(cap, n, state, m, kind, face, aux, rates, prm, plates, grid, cell_of, cell_start, order, ldp, packed)
    if (flag_on(prm, flag_laminar_viscosity)) &
      call viscous_rates(cap, n, state, kind, face, aux, rates, prm, plates, grid, cell_of, cell_start, order)
  end subroutine force_sweep

  !> Right-hand sides of the fluid particles (the terms: pair_terms.f90), one particle i at
  !> a time, in cell order (its neighbours' rows of packed are then near those of the last
  !> particle), writing only to particle i: results do not depend on the thread count, nor on
  !> how the particles are dealt out (dynamically, in chunks of 256, since walls and buffers
  !> cost next to nothing here). The walk is in blocks (neighbour_blocks.f90), except for a
  !> particle near a thin plate, whose pairs are tested one by one for a plate between them
  !> (plate_sums). Buffers move with their own (prescribed or frozen) velocity; walls stay put.
  !>
  !> A term's lines here are its use: its switch (flag_on) and record entries read before
  !> the loop, its pair function summed behind the switch, its sum added to the rates after
  !> the walk (and its locals in the OpenMP lists). The repulsion is a short loop of its own
  !> over a block that holds a first-layer dummy; a term most scenes leave off walks apart
  !> (viscous_rates), so that the walk every scene runs carries no switch for it.
  subroutine fluid_rates(cap, n, state, m, kind, face, aux, rates, prm, plates, grid, cell_of, cell_start, order, &
                         ldp, packed)
    integer(ik), intent(in) :: cap, n, ldp
    real(dp), intent(in) :: state(cap, *), m(*), aux(naux, *), packed(ldp, n_packed)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: rates(cap, *)
    type(physics), intent(in) :: prm
    type(plate_set), intent(in) :: plates
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)

    integer(ik) :: i, k, kk, kb, l, r, kfirst(walk_rows), klast(walk_rows)
    real(dp) :: xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, voli, phii
    real(dp) :: xij, zij, r2, frep, wt, rvalid, sdiv, sdiff, sfx, sfz, srx, srz
    real(dp) :: adiv(lanes), adiff(lanes), afx(lanes), afz(lanes), arx(lanes), arz(lanes)
    real(dp) :: dx, fac, inv_d2, r2max, s2max, r02, gx, gz, repulsion_d
    logical :: corrected, repulsion, near

    dx = prm%v(par_dx)
    fac = -2.0_dp*kernel_norm(dx)/(dx*dx)
    inv_d2 = 1.0_dp/(dx*dx)
    r2max = support_radius2(dx)
    s2max = r2max*inv_d2
    r02 = dx*dx
    gx = prm%v(par_gx)
    gz = prm%v(par_gz)
    repulsion_d = prm%v(par_repulsion_d)
    corrected = flag_on(prm, flag_hydrostatic_correction)
    repulsion = flag_on(prm, flag_wall_repulsion)

    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(cap, n, ldp, state, m, kind, face, aux, rates, prm, plates, grid, cell_of, cell_start, order, packed) &
    !$omp shared(fac, inv_d2, r2max, s2max, r02, gx, gz, repulsion_d) &
    !$omp firstprivate(corrected, repulsion) &
    !$omp private(i, k, kk, kb, l, r, kfirst, klast, xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, voli, phii) &
    !$omp private(xij, zij, r2, frep, wt, rvalid, near, adiv, adiff, afx, afz, arx, arz) &
    !$omp private(sdiv, sdiff, sfx, sfz, srx, srz)
    do kk = 1, n
      i = order(kk)
      if (kind(i) /= kind_fluid) then
        if (kind(i) == kind_inflow .or. kind(i) == kind_outflow) then
          rates(i, ix) = state(i, iu)
          rates(i, iz) = state(i, iw)
        else
          rates(i, ix) = 0.0_dp
          rates(i, iz) = 0.0_dp
        end if
        rates(i, iu) = 0.0_dp
        rates(i, iw) = 0.0_dp
        rates(i, irho) = 0.0_dp
        cycle
      end if
      xi = state(i, ix)
      zi = state(i, iz)
      ui = state(i, iu)
      wi = state(i, iw)
      rhoi = state(i, irho)
      pi = aux(ip, i)
      ci = aux(ic, i)
      voli = aux(ivol, i)
      vi2 = voli*voli
      ai = aux(ihrc2, i)
      phii = aux(iphi, i)
      ! only a particle near a thin plate can have a neighbour hidden behind it
      near = plates%n_plates > 0
      if (near) near = plate_near(plates, xi, zi)
      if (near) then
        call plate_sums(i, xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, phii, cap, state, kind, face, aux, plates, grid, &
                        cell_of, cell_start, order, fac, inv_d2, r2max, r02, corrected, repulsion, &
                        sdiv, sdiff, sfx, sfz, srx, srz)
      else
        adiv = 0.0_dp
        adiff = 0.0_dp
        afx = 0.0_dp
        afz = 0.0_dp
        arx = 0.0_dp
        arz = 0.0_dp
        call candidate_ranges(cell_of(i), grid, cell_start, kfirst, klast)
        do r = 1, walk_rows
          do kb = kfirst(r), klast(r), lanes
            rvalid = real(klast(r) - kb + 1, dp)
            ! the block twice, each with the switch a constant (no switch inside its vector loop)
            if (corrected) then
              call pair_block(kb, rvalid, xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, phii, ldp, packed, fac, inv_d2, &
                              r2max, s2max, .true., adiv, adiff, afx, afz)
            else
              call pair_block(kb, rvalid, xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, phii, ldp, packed, fac, inv_d2, &
                              r2max, s2max, .false., adiv, adiff, afx, afz)
            end if
            ! the repulsion of a first-layer dummy closer than dx (METHOD §4), where the block
            ! holds one: most blocks hold none
            if (repulsion .and. any(packed(kb:kb + lanes - 1, pk_wall_first) > 0.5_dp)) then
              !$omp simd private(k, xij, zij, r2, frep, wt)
              do l = 1, lanes
                k = kb + l - 1
                xij = xi - packed(k, pk_x)
                zij = zi - packed(k, pk_z)
                r2 = xij*xij + zij*zij
                wt = merge(packed(k, pk_wall_first), 0.0_dp, r2 < r02 .and. lane_pos(l) <= rvalid)
                ! r2 kept from 0 only for the lanes that weigh 0 (particle i itself among them)
                frep = wall_repulsion_pair(max(r2, 1.0e-3_dp*r02), r02)
                arx(l) = arx(l) + wt*(frep*xij)
                arz(l) = arz(l) + wt*(frep*zij)
              end do
            end if
          end do
        end do
        sdiv = lane_sum(adiv)
        sdiff = lane_sum(adiff)
        sfx = lane_sum(afx)
        sfz = lane_sum(afz)
        srx = lane_sum(arx)
        srz = lane_sum(arz)
      end if
      rates(i, ix) = ui
      rates(i, iz) = wi
      rates(i, irho) = rhoi*sdiv + sdiff
      rates(i, iu) = -sfx/m(i) + gx
      rates(i, iw) = -sfz/m(i) + gz
      if (repulsion) then
        rates(i, iu) = rates(i, iu) + repulsion_d*srx
        rates(i, iw) = rates(i, iw) + repulsion_d*srz
      end if
    end do
    !$omp end parallel do
  end subroutine fluid_rates

  !> The sums of fluid_rates for one fluid particle i near a thin plate (its fields xi .. phii
  !> and the constants as fluid_rates has them): pair by pair in the walk's order, each pair
  !> in the support tested for a plate between the two (pair_visible).
  pure subroutine plate_sums(i, xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, phii, cap, state, kind, face, aux, plates, &
                             grid, cell_of, cell_start, order, fac, inv_d2, r2max, r02, corrected, repulsion, &
                             sdiv, sdiff, sfx, sfz, srx, srz)
    integer(ik), intent(in) :: i, cap
    real(dp), intent(in) :: xi, zi, ui, wi, rhoi, pi, ci, vi2, ai, phii
    real(dp), intent(in) :: state(cap, *), aux(naux, *)
    integer(ik), intent(in) :: kind(*), face(*)
    type(plate_set), intent(in) :: plates
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)
    real(dp), intent(in) :: fac, inv_d2, r2max, r02
    logical, intent(in) :: corrected, repulsion
    real(dp), intent(out) :: sdiv, sdiff, sfx, sfz, srx, srz
    integer(ik) :: j, k, r, kfirst(walk_rows), klast(walk_rows)
    real(dp) :: xij, zij, r2, rij, f, volj, rhoj, div, diff, fm, frep
    sdiv = 0.0_dp
    sdiff = 0.0_dp
    sfx = 0.0_dp
    sfz = 0.0_dp
    srx = 0.0_dp
    srz = 0.0_dp
    call candidate_ranges(cell_of(i), grid, cell_start, kfirst, klast)
    do r = 1, walk_rows
      do k = kfirst(r), klast(r)
        j = order(k)
        xij = xi - state(j, ix)
        zij = zi - state(j, iz)
        r2 = xij*xij + zij*zij
        if (r2 >= r2max .or. j == i) cycle
        if (.not. pair_visible(plates, xi, zi, state(j, ix), state(j, iz), face(j))) cycle
        f = fac*gauss_exp(r2*inv_d2)
        rij = sqrt(r2)
        volj = aux(ivol, j)
        rhoj = state(j, irho)
        call continuity_pair(ui, wi, state(j, iu), state(j, iw), xij, zij, f, rij, volj, rhoi, rhoj, ci, aux(ic, j), &
                             ai, aux(ihrc2, j), phii, aux(iphi, j), corrected, div, diff)
        sdiv = sdiv + div
        sdiff = sdiff + diff
        fm = pressure_pair(vi2, volj, pi, aux(ip, j), rhoi, rhoj, f)
        sfx = sfx + fm*xij
        sfz = sfz + fm*zij
        if (repulsion .and. kind(j) == kind_wall_first .and. r2 < r02) then
          frep = wall_repulsion_pair(r2, r02)
          srx = srx + frep*xij
          srz = srz + frep*zij
        end if
      end do
    end do
  end subroutine plate_sums

  !> The laminar viscosity (pair_terms.f90: viscous_pair) added to the fluid's du/dt, dw/dt:
  !> the same neighbour walk as fluid_rates, in a loop of its own. A term that most scenes
  !> leave off walks apart so that the walk every scene runs carries no switch for it: one
  !> more switch inside fluid_rates made the sweep 2 to 4 % slower with the term off
  !> (benchmarks/README.md). The dummies carry the no-slip velocity (boundary_pressure.f90).
  subroutine viscous_rates(cap, n, state, kind, face, aux, rates, prm, plates, grid, cell_of, cell_start, order)
    integer(ik), intent(in) :: cap, n
    real(dp), intent(in) :: state(cap, *), aux(naux, *)
    integer(ik), intent(in) :: kind(*), face(*)
    real(dp), intent(inout) :: rates(cap, *)
    type(physics), intent(in) :: prm
    type(plate_set), intent(in) :: plates
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_of(*), cell_start(*), order(*)
    integer(ik) :: i, j, k, r, kfirst(walk_rows), klast(walk_rows)
    real(dp) :: xi, zi, ui, wi, rhoi, xij, zij, r2, f, fv, svx, svz
    real(dp) :: dx, fac, inv_d2, r2max, nu, eta2
    logical :: near

    dx = prm%v(par_dx)
    fac = -2.0_dp*kernel_norm(dx)/(dx*dx)
    inv_d2 = 1.0_dp/(dx*dx)
    r2max = support_radius2(dx)
    nu = prm%v(par_nu)
    eta2 = 0.01_dp*dx*dx
    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(n, state, kind, face, aux, rates, plates, grid, cell_of, cell_start, order, fac, inv_d2, r2max, nu, eta2) &
    !$omp private(i, j, k, r, kfirst, klast, xi, zi, ui, wi, rhoi, xij, zij, r2, f, fv, svx, svz, near)
    do i = 1, n
      if (kind(i) /= kind_fluid) cycle
      xi = state(i, ix)
      zi = state(i, iz)
      ui = state(i, iu)
      wi = state(i, iw)
      rhoi = state(i, irho)
      near = plates%n_plates > 0
      if (near) near = plate_near(plates, xi, zi)
      svx = 0.0_dp
      svz = 0.0_dp
      call candidate_ranges(cell_of(i), grid, cell_start, kfirst, klast)
      do r = 1, walk_rows
        do k = kfirst(r), klast(r)
          j = order(k)
          xij = xi - state(j, ix)
          zij = zi - state(j, iz)
          r2 = xij*xij + zij*zij
          if (r2 >= r2max .or. j == i) cycle
          if (near) then
            if (.not. pair_visible(plates, xi, zi, state(j, ix), state(j, iz), face(j))) cycle
          end if
          f = fac*gauss_exp(r2*inv_d2)
          fv = viscous_pair(aux(ivol, j), rhoi, state(j, irho), f, r2, eta2)
          svx = svx + fv*(ui - state(j, iu))
          svz = svz + fv*(wi - state(j, iw))
        end do
      end do
      rates(i, iu) = rates(i, iu) + nu*svx/rhoi
      rates(i, iw) = rates(i, iw) + nu*svz/rhoi
    end do
    !$omp end parallel do
  end subroutine viscous_rates
end module weirsph_sweep
