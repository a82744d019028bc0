!> An eddy-viscosity turbulence closure: the turbulent stresses of the water that the
!> inviscid scheme lacks (the roller of a jump, the shear layer of a wall jet), in two walks
!> of their own behind flag_turbulence (parameters.f90), so that a scene without it runs none
!> of it.
!>
!>   1. strain_rates: for every water and buffer particle i, the consistent velocity gradient
!>
!>        G_i = [sum_j V_j (u_j - u_i) (x) grad_i W_ij] L_i,
!>        L_i = M_i^-1, M_i = sum_j V_j (x_j - x_i) (x) grad_i W_ij           (Bonet & Lok 1999)
!>
!>      exact for a linear velocity field wherever M_i can be inverted, the wall's missing
!>      neighbours and the free surface included; the strain rate S = (G + G^T)/2, its norm
!>      |S| = sqrt(2 S:S), and the eddy viscosity
!>
!>        nu_t = nu0 + l^2 |S|,  l = min(eddy_length, kappa y)  (kappa > 0 only),
!>
!>      which is the Smagorinsky model of the SPS closure (Dalrymple & Rogers 2006, Coastal
!>      Eng. 53: 141-147: l = Cs dx) or Prandtl's mixing length damped at a wall (y the
!>      distance from the nearest dummy less dx/2, the wall's face: the nearest visible one
!>      within the support, else the nearest in the wall index, wall_distance.f90, which the
!>      scene builds where l_max/kappa reaches past the support), or a constant nu0; and the
!>      SPS closure's isotropic stress q = (2/3) C_I dx^2 |S|^2
!>      (its tau/rho = 2 nu_t S - q I, the trace of 2 nu_t S being nearly zero here).
!>
!>   2. eddy_viscous_rates: for every water particle i,
!>
!>        Du_i/Dt += (1/rho_i) sum_j V_j (rho_i nu_i + rho_j nu_j) F r^2/(r^2 + 0.01 d^2) (u_i - u_j)
!>                 - L_i sum_j V_j (q_j - q_i) grad_i W_ij
!>
!>      the Morris et al. (1997) viscous sum with mu = rho nu_t, as Violeau & Issa (2007, Int.
!>      J. Numer. Meth. Fluids 53: 277-304) write the eddy viscosity (exactly conservative
!>      of momentum: each pair's share is antisymmetric), and the consistent gradient of q.
!>      The sum with mu_i + mu_j stands for div(mu grad u); the rest of div(2 mu S), grad mu .
!>      (grad u)^T, is not in it.
!>
!> Walls: neither walk sees the dummies (only for y), so no stress passes through a wall: free
!> slip for the turbulent stresses, whatever the dummies' velocity (the laminar viscosity's
!> no-slip dummies, boundary_pressure.f90, are its own). The buffers' velocities are
!> prescribed: their nu_t and q serve their water neighbours, their own rates are not changed.
!>
!> A rough wall (wall_roughness ks > 0) takes the bed shear of the log law instead, a wall
!> function (Launder & Spalding 1974) for a fully rough bed: a water particle at distance y
!> from the wall face, its velocity along the wall u_t, finds its friction velocity from
!>
!>   |u_t| / u* = (1/kappa) ln(30 y / ks)        (Nikuradse's rough law, 8.5 + 2.5 ln(y/ks))
!>
!> and takes the acceleration a_i = -u*^2 w_i u_t/|u_t| in the first layer of water: w_i =
!> 1/dx up to y_i = 3 dx/4, falling to 0 at 5 dx/4, so that a first layer anywhere between
!> dx/4 and 3 dx/4 over the face (dx/2 on the lattice) takes all of it and the second none:
!> sum_i V_i w_i is the wall's length and the water as a whole feels tau_w = rho u*^2 along
!> it, in the first layer, as a mesh's wall function gives it to the first cell, the eddy
!> viscosity carrying it on from there (spread over the layers within a support instead, the
!> share the layers above take directly is missing from the stress between the first two).
!> y_i is the nearest dummy's distance along the
!> wall's normal n = -grad C/|grad C|, C = sum_j V_j W_ij over the dummies (the wall's
!> smoothed indicator), less dx/2; at least dx/4 in the log (taken at no less than e ks/30).
!> Walls are taken at rest.
!>
!> Both walks go through the candidates in blocks of `lanes` as the fluid rates do
!> (neighbour_blocks.f90: the neighbours' fields from `packed`, a weight of 1 inside the
!> support and 0 outside, the lanes' sums added in a fixed order), a particle near a thin
!> plate through the walk's lists of visible neighbours. So that walk 2's blocks read their
!> candidates' nu_t and q contiguously, the work array turb holds a row per particle in the
!> cell list's order (row k: particle order(k)), and lanes rows past the last particle.
module weirsph_turbulence
  use weirsph_kinds, only: dp, ik
  use weirsph_parameters, only: physics, par_dx, par_eddy_nu0, par_eddy_length, par_eddy_kappa, par_eddy_ci, &
                                par_wall_roughness, par_wall_kappa, ix, iz, iu, iw, irho, ivol, &
                                it_nu, it_q, it_lxx, it_lxz, it_lzz, it_wall_x, it_wall_z, n_turb_cells, it_held_x, &
                                it_held_z, it_held_nu, n_turb
  use weirsph_particle_kinds, only: is_wall, kind_fluid, kind_inflow
  use weirsph_store, only: particle_store
  use weirsph_cell_list, only: walk_rows
  use weirsph_neighbour_walk, only: neighbour_search, walk_cursor, neighbour_list, list_len, start_walk, &
                                    next_neighbours, other_particles
  use weirsph_pair_terms, only: pair_constants, constants_of, particle_values, values_of
  use weirsph_neighbour_blocks, only: lanes, lane_pos, n_packed, pk_x, pk_z, pk_u, pk_w, pk_rho, pk_vol, pk_fluid_like, &
                                      lane_sum
  use weirsph_kernel, only: gauss_exp
  use weirsph_wall_distance, only: wall_index, nearest_wall_r2
  implicit none
  private
  public :: strain_rates, eddy_viscous_rates, held_eddy_rates, largest_eddy_viscosity, portable_log

  !> det M below which M is not inverted (on the lattice det M = 1 in the water, 1/4 at a
  !> straight wall or a flat surface, 1/16 in a corner): a particle of a spray or a jet's tip,
  !> whose few neighbours give no gradient, gets G = 0 and nu_t = nu0
  real(dp), parameter :: det_min = 0.02_dp
  !> the walk 1 sums of one particle: M_xx, M_xz, M_zz, then R = sum_j V_j (u_j - u_i) (x)
  !> grad_i W_ij as R_xx, R_xz, R_zx, R_zz
  integer, parameter :: s_mxx = 1, s_mxz = 2, s_mzz = 3, s_rxx = 4, s_rxz = 5, s_rzx = 6, s_rzz = 7, n_strain = 7
  !> the wall function's sums of one particle: grad C (x, z), and the nearest dummy's x_ij (x, z) and r^2
  integer, parameter :: w_gx = 1, w_gz = 2, w_nx = 3, w_nz = 4, w_r2 = 5, n_wall = 5
  real(dp), parameter :: ln2_hi = 6.93147180369123816490e-01_dp, ln2_lo = 1.90821492927058770002e-10_dp
  real(dp), parameter :: euler_e = 2.71828182845904523536_dp

contains

  !> Walk 1: nu_t, q and L of every particle that is not a wall into its row of turb (the
  !> walls' rows and the lanes rows past the last particle are zero).
  subroutine strain_rates(store, prm, search, ldp, packed, ldt, turb, walls)
    type(particle_store), intent(in) :: store
    type(physics), intent(in) :: prm
    type(neighbour_search), intent(in) :: search
    integer(ik), intent(in) :: ldp, ldt
    real(dp), intent(in) :: packed(ldp, n_packed)
    real(dp), intent(inout) :: turb(ldt, n_turb)
    type(wall_index), intent(in) :: walls
    integer(ik) :: i, kk, kb, r
    real(dp) :: dx, nu0, len2, kappa, ci, ks, wkappa, rvalid, det, dw2, y, lxx, lxz, lzz, gxx, gxz, gzx, gzz, s2, l2
    real(dp) :: sums(n_strain), acc(lanes, n_strain), adw(lanes), wsums(n_wall)
    logical :: rough
    type(pair_constants) :: c
    type(particle_values) :: a
    type(walk_cursor) :: walk

    c = constants_of(prm)
    dx = prm%v(par_dx)
    nu0 = prm%v(par_eddy_nu0)
    len2 = prm%v(par_eddy_length)**2
    kappa = prm%v(par_eddy_kappa)
    ci = prm%v(par_eddy_ci)
    ks = prm%v(par_wall_roughness)
    wkappa = prm%v(par_wall_kappa)
    rough = ks > 0.0_dp
    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(store, search, ldp, packed, c, turb, walls, dx, nu0, len2, kappa, ci, ks, wkappa, rough) &
    !$omp private(i, kk, kb, r, rvalid, det, dw2, y, lxx, lxz, lzz, gxx, gxz, gzx, gzz, s2, l2, sums, acc, adw, wsums, &
    !$omp         a, walk)
    do kk = 1, store%n
      i = search%order(kk)
      turb(kk, 1:n_turb_cells) = 0.0_dp
      if (is_wall(store%kind(i))) cycle
      a = values_of(i, store%cap, store%state, store%aux)
      call start_walk(search, i, a%x, a%z, walk)
      if (walk%near) then
        call strain_list(store, search, walk, a, c, sums, dw2, wsums)
      else
        acc = 0.0_dp
        adw = huge(1.0_dp)
        do r = 1, walk_rows
          do kb = walk%kfirst(r), walk%klast(r), lanes
            rvalid = real(walk%klast(r) - kb + 1, dp)
            call strain_block(kb, rvalid, a, ldp, packed, c, acc, adw)
          end do
        end do
        do r = 1, n_strain
          sums(r) = lane_sum(acc(:, r))
        end do
        dw2 = minval(adw)
        ! the wall function's sums, only where a dummy is within the support
        if (rough .and. dw2 < huge(1.0_dp)) call wall_sums(walk, a, ldp, packed, c, wsums)
      end if
      if (rough .and. dw2 < huge(1.0_dp)) then
        call bed_shear(a, wsums, dx, ks, wkappa, turb(kk, it_wall_x), turb(kk, it_wall_z))
      end if
      det = sums(s_mxx)*sums(s_mzz) - sums(s_mxz)*sums(s_mxz)
      if (det < det_min) then
        turb(kk, it_nu) = nu0
        cycle
      end if
      lxx = sums(s_mzz)/det
      lxz = -sums(s_mxz)/det
      lzz = sums(s_mxx)/det
      gxx = sums(s_rxx)*lxx + sums(s_rxz)*lxz
      gxz = sums(s_rxx)*lxz + sums(s_rxz)*lzz
      gzx = sums(s_rzx)*lxx + sums(s_rzz)*lxz
      gzz = sums(s_rzx)*lxz + sums(s_rzz)*lzz
      ! 2 S:S, S_xz = (du/dz + dw/dx)/2
      s2 = 2.0_dp*(gxx*gxx + gzz*gzz) + (gxz + gzx)**2
      l2 = len2
      if (kappa > 0.0_dp) then
        ! no wall within the support: the nearest in the wall index, where the scene needs
        ! one (the damping's reach l_max/kappa past the support), else none (huge)
        if (.not. (dw2 < huge(1.0_dp))) dw2 = nearest_wall_r2(walls, a%x, a%z)
        if (dw2 < huge(1.0_dp)) then
          y = max(sqrt(dw2) - 0.5_dp*dx, 0.0_dp)
          l2 = min(l2, (kappa*y)**2)
        end if
      end if
      turb(kk, it_nu) = nu0 + l2*sqrt(s2)
      turb(kk, it_q) = (2.0_dp/3.0_dp)*ci*dx*dx*s2
      turb(kk, it_lxx) = lxx
      turb(kk, it_lxz) = lxz
      turb(kk, it_lzz) = lzz
    end do
    !$omp end parallel do
    turb(store%n + 1:store%n + lanes, 1:n_turb_cells) = 0.0_dp
  end subroutine strain_rates

  !> One block of walk 1 for particle i (values a): rows kb .. kb + lanes - 1 of packed, the
  !> first rvalid of them its candidates; each lane's shares of M and R, weighted by 1 for a
  !> particle that is no wall within the support, and the smallest r^2 of a wall within it.
  !> Particle i itself adds nothing (x_ij = 0, u_j - u_i = 0).
  pure subroutine strain_block(kb, rvalid, a, ldp, packed, c, acc, adw)
    integer(ik), intent(in) :: kb, ldp
    real(dp), intent(in) :: rvalid, packed(ldp, n_packed)
    type(particle_values), intent(in) :: a
    type(pair_constants), intent(in) :: c
    real(dp), intent(inout) :: acc(lanes, n_strain), adw(lanes)
    integer(ik) :: k, l
    real(dp) :: xij, zij, r2, inside, vf, du, dw
    !$omp simd private(k, xij, zij, r2, inside, vf, du, dw)
    do l = 1, lanes
      k = kb + l - 1
      xij = a%x - packed(k, pk_x)
      zij = a%z - packed(k, pk_z)
      r2 = xij*xij + zij*zij
      inside = merge(1.0_dp, 0.0_dp, r2 < c%r2max)*merge(1.0_dp, 0.0_dp, lane_pos(l) <= rvalid)
      ! V_j F, weighted: the walls take no part in the gradient
      vf = (inside*packed(k, pk_fluid_like))*packed(k, pk_vol)*(c%fac*gauss_exp(min(r2*c%inv_d2, c%s2max)))
      du = packed(k, pk_u) - a%u
      dw = packed(k, pk_w) - a%w
      ! M = sum_j V_j (x_j - x_i) (x) F x_ij = -sum_j V_j F x_ij (x) x_ij
      acc(l, s_mxx) = acc(l, s_mxx) - vf*xij*xij
      acc(l, s_mxz) = acc(l, s_mxz) - vf*xij*zij
      acc(l, s_mzz) = acc(l, s_mzz) - vf*zij*zij
      acc(l, s_rxx) = acc(l, s_rxx) + vf*du*xij
      acc(l, s_rxz) = acc(l, s_rxz) + vf*du*zij
      acc(l, s_rzx) = acc(l, s_rzx) + vf*dw*xij
      acc(l, s_rzz) = acc(l, s_rzz) + vf*dw*zij
      adw(l) = min(adw(l), merge(r2, huge(1.0_dp), inside*(1.0_dp - packed(k, pk_fluid_like)) > 0.5_dp))
    end do
  end subroutine strain_block

  !> Walk 1's sums for a particle i near a thin plate, over its visible neighbours one by one.
  !> Also the wall function's sums over the visible dummies (wall_sums).
  pure subroutine strain_list(store, search, walk, a, c, sums, dw2, wsums)
    type(particle_store), intent(in) :: store
    type(neighbour_search), intent(in) :: search
    type(walk_cursor), intent(inout) :: walk
    type(particle_values), intent(in) :: a
    type(pair_constants), intent(in) :: c
    real(dp), intent(out) :: sums(n_strain), dw2, wsums(n_wall)
    type(neighbour_list) :: list
    integer(ik) :: j, m
    real(dp) :: xij, zij, vf, du, dw
    sums = 0.0_dp
    dw2 = huge(1.0_dp)
    wsums = 0.0_dp
    wsums(w_r2) = huge(1.0_dp)
    do
      call next_neighbours(search, walk, other_particles, c%r2max, store%state(:, ix), store%state(:, iz), &
                           store%kind, store%face, list)
      do m = 1, list%n
        j = list%j(m)
        if (is_wall(store%kind(j))) then
          dw2 = min(dw2, list%r2(m))
          vf = store%aux(ivol, j)*(c%fac*gauss_exp(list%r2(m)*c%inv_d2))
          wsums(w_gx) = wsums(w_gx) + vf*list%xij(m)
          wsums(w_gz) = wsums(w_gz) + vf*list%zij(m)
          if (list%r2(m) < wsums(w_r2)) then
            wsums(w_r2) = list%r2(m)
            wsums(w_nx) = list%xij(m)
            wsums(w_nz) = list%zij(m)
          end if
          cycle
        end if
        xij = list%xij(m)
        zij = list%zij(m)
        vf = store%aux(ivol, j)*(c%fac*gauss_exp(list%r2(m)*c%inv_d2))
        du = store%state(j, iu) - a%u
        dw = store%state(j, iw) - a%w
        sums(s_mxx) = sums(s_mxx) - vf*xij*xij
        sums(s_mxz) = sums(s_mxz) - vf*xij*zij
        sums(s_mzz) = sums(s_mzz) - vf*zij*zij
        sums(s_rxx) = sums(s_rxx) + vf*du*xij
        sums(s_rxz) = sums(s_rxz) + vf*du*zij
        sums(s_rzx) = sums(s_rzx) + vf*dw*xij
        sums(s_rzz) = sums(s_rzz) + vf*dw*zij
      end do
      if (list%n < list_len) exit  ! a list not full is the walk's last
    end do
  end subroutine strain_list

  !> The wall function's sums of particle i (values a) over its candidates, in blocks: grad C_i
  !> = sum_j V_j grad_i W_ij over the dummies within the support, and the x_ij of the nearest
  !> dummy (the first of the lanes' nearest, in lane order, where two are as near).
  pure subroutine wall_sums(walk, a, ldp, packed, c, wsums)
    type(walk_cursor), intent(in) :: walk
    type(particle_values), intent(in) :: a
    integer(ik), intent(in) :: ldp
    real(dp), intent(in) :: packed(ldp, n_packed)
    type(pair_constants), intent(in) :: c
    real(dp), intent(out) :: wsums(n_wall)
    real(dp) :: agx(lanes), agz(lanes), anx(lanes), anz(lanes), an2(lanes), rvalid
    integer(ik) :: kb, r, l
    agx = 0.0_dp
    agz = 0.0_dp
    anx = 0.0_dp
    anz = 0.0_dp
    an2 = huge(1.0_dp)
    do r = 1, walk_rows
      do kb = walk%kfirst(r), walk%klast(r), lanes
        rvalid = real(walk%klast(r) - kb + 1, dp)
        call wall_block(kb, rvalid, a, ldp, packed, c, agx, agz, anx, anz, an2)
      end do
    end do
    wsums(w_gx) = lane_sum(agx)
    wsums(w_gz) = lane_sum(agz)
    wsums(w_r2) = huge(1.0_dp)
    wsums(w_nx) = 0.0_dp
    wsums(w_nz) = 0.0_dp
    do l = 1, lanes
      if (an2(l) < wsums(w_r2)) then
        wsums(w_r2) = an2(l)
        wsums(w_nx) = anx(l)
        wsums(w_nz) = anz(l)
      end if
    end do
  end subroutine wall_sums

  !> One block of wall_sums: each lane's share of grad C over the dummies within the support,
  !> and its nearest dummy.
  pure subroutine wall_block(kb, rvalid, a, ldp, packed, c, agx, agz, anx, anz, an2)
    integer(ik), intent(in) :: kb, ldp
    real(dp), intent(in) :: rvalid, packed(ldp, n_packed)
    type(particle_values), intent(in) :: a
    type(pair_constants), intent(in) :: c
    real(dp), intent(inout) :: agx(lanes), agz(lanes), anx(lanes), anz(lanes), an2(lanes)
    integer(ik) :: k, l
    real(dp) :: xij, zij, r2, wall, vf
    logical :: nearer
    !$omp simd private(k, xij, zij, r2, wall, vf, nearer)
    do l = 1, lanes
      k = kb + l - 1
      xij = a%x - packed(k, pk_x)
      zij = a%z - packed(k, pk_z)
      r2 = xij*xij + zij*zij
      wall = merge(1.0_dp, 0.0_dp, r2 < c%r2max)*merge(1.0_dp, 0.0_dp, lane_pos(l) <= rvalid)*(1.0_dp - packed(k, pk_fluid_like))
      vf = wall*packed(k, pk_vol)*(c%fac*gauss_exp(min(r2*c%inv_d2, c%s2max)))
      agx(l) = agx(l) + vf*xij
      agz(l) = agz(l) + vf*zij
      nearer = wall > 0.5_dp .and. r2 < an2(l)
      an2(l) = merge(r2, an2(l), nearer)
      anx(l) = merge(xij, anx(l), nearer)
      anz(l) = merge(zij, anz(l), nearer)
    end do
  end subroutine wall_block

  !> The log-law wall function's acceleration of particle i (values a) from its wall sums:
  !> a = -u*^2 w u_t/|u_t| = -w kappa^2 |u_t| u_t / ln(30 y/ks)^2, w = the first layer's hat
  !> (see the module's head). Zero where no dummy gives a normal, or beyond the hat.
  pure subroutine bed_shear(a, wsums, dx, ks, kappa, ax, az)
    type(particle_values), intent(in) :: a
    real(dp), intent(in) :: wsums(n_wall), dx, ks, kappa
    real(dp), intent(out) :: ax, az
    real(dp) :: g, nx, nz, yf, y, w, un, utx, utz, ln, coef
    ax = 0.0_dp
    az = 0.0_dp
    g = sqrt(wsums(w_gx)**2 + wsums(w_gz)**2)
    if (.not. (g > 0.0_dp) .or. wsums(w_r2) >= huge(1.0_dp)) return
    ! grad C points into the wall (F < 0), n out of it into the water
    nx = -wsums(w_gx)/g
    nz = -wsums(w_gz)/g
    ! the height over the wall's face, and the first layer's weight: 1/dx up to 3 dx/4, to 0
    ! at 5 dx/4 (a first layer between dx/4 and 3 dx/4 takes it all, the second none)
    yf = wsums(w_nx)*nx + wsums(w_nz)*nz - 0.5_dp*dx
    w = min(1.0_dp, max(0.0_dp, 2.5_dp - 2.0_dp*yf/dx))/dx
    if (w <= 0.0_dp) return
    y = max(yf, 0.25_dp*dx)
    un = a%u*nx + a%w*nz
    utx = a%u - un*nx
    utz = a%w - un*nz
    ln = portable_log(max(30.0_dp*y/ks, euler_e))
    coef = w*kappa*kappa*sqrt(utx*utx + utz*utz)/(ln*ln)
    ax = -coef*utx
    az = -coef*utz
  end subroutine bed_shear

  !> ln x for a finite x > 0 by the same operations on every machine (the library's log may be
  !> dispatched by CPU): x = f 2^e with f in [sqrt(1/2), sqrt(2)), ln f = 2 atanh(s), s =
  !> (f - 1)/(f + 1), |s| <= 0.172, by its series to s^23 (remainder below 1e-18 relative),
  !> and e ln 2 in two parts. Within a few ulp of ln x (tests/test_turbulence.py).
  pure elemental real(dp) function portable_log(x) result(y)
    real(dp), intent(in) :: x
    real(dp) :: f, s, s2, p
    integer :: e, k
    f = fraction(x)
    e = exponent(x)
    if (f < 0.70710678118654752440_dp) then
      f = 2.0_dp*f
      e = e - 1
    end if
    s = (f - 1.0_dp)/(f + 1.0_dp)
    s2 = s*s
    p = 1.0_dp/23.0_dp
    do k = 21, 3, -2
      p = 1.0_dp/real(k, dp) + s2*p
    end do
    ! ln f = 2 s + 2 s^3 p
    y = real(e, dp)*ln2_lo + 2.0_dp*s*s2*p
    y = y + 2.0_dp*s
    y = y + real(e, dp)*ln2_hi
  end function portable_log

  !> Walk 2: the eddy viscosity's and the isotropic stress's accelerations added to the water's
  !> du/dt, dw/dt, from turb as strain_rates left it; with hold, also written to the water's
  !> and the inflow buffer's rows of turb's held columns (store order) for held_eddy_rates.
  subroutine eddy_viscous_rates(store, prm, search, ldp, packed, ldt, turb, hold)
    type(particle_store), intent(in) :: store
    type(physics), intent(in) :: prm
    type(neighbour_search), intent(in) :: search
    integer(ik), intent(in) :: ldp, ldt
    real(dp), intent(in) :: packed(ldp, n_packed)
    real(dp), intent(inout) :: turb(ldt, n_turb)
    logical, intent(in) :: hold
    integer(ik) :: i, kk, kb, r
    real(dp) :: rvalid, mui, qi, svx, svz, gqx, gqz, ax, az
    real(dp) :: avx(lanes), avz(lanes), aqx(lanes), aqz(lanes)
    logical :: isotropic, rough
    type(pair_constants) :: c
    type(particle_values) :: a
    type(walk_cursor) :: walk

    c = constants_of(prm)
    isotropic = prm%v(par_eddy_ci) > 0.0_dp
    rough = prm%v(par_wall_roughness) > 0.0_dp
    !$omp parallel do schedule(dynamic, 256) default(none) &
    !$omp shared(store, search, ldp, packed, ldt, turb, c, isotropic, rough, hold) &
    !$omp private(i, kk, kb, r, rvalid, mui, qi, svx, svz, gqx, gqz, ax, az, avx, avz, aqx, aqz, a, walk)
    do kk = 1, store%n
      i = search%order(kk)
      ! with hold, the inflow buffer's particles too: their held rows serve them once they
      ! have crossed into the water, in a step that reuses this walk's (flag_turbulence_reuse)
      if (store%kind(i) /= kind_fluid .and. .not. (hold .and. store%kind(i) == kind_inflow)) cycle
      a = values_of(i, store%cap, store%state, store%aux)
      mui = a%rho*turb(kk, it_nu)
      qi = turb(kk, it_q)
      call start_walk(search, i, a%x, a%z, walk)
      if (walk%near) then
        call eddy_list(store, search, walk, a, c, ldt, turb, mui, qi, svx, svz, gqx, gqz)
      else
        avx = 0.0_dp
        avz = 0.0_dp
        aqx = 0.0_dp
        aqz = 0.0_dp
        do r = 1, walk_rows
          do kb = walk%kfirst(r), walk%klast(r), lanes
            rvalid = real(walk%klast(r) - kb + 1, dp)
            call eddy_block(kb, rvalid, a, mui, qi, ldp, packed, ldt, turb, c, avx, avz, aqx, aqz)
          end do
        end do
        svx = lane_sum(avx)
        svz = lane_sum(avz)
        gqx = lane_sum(aqx)
        gqz = lane_sum(aqz)
      end if
      if (hold) then
        ! the closure's whole acceleration, kept to be added again by the step's later sweeps
        ! (this sweep's rates take its parts one by one, as without hold)
        ax = svx/a%rho
        az = svz/a%rho
        if (isotropic) then
          ax = ax - (turb(kk, it_lxx)*gqx + turb(kk, it_lxz)*gqz)
          az = az - (turb(kk, it_lxz)*gqx + turb(kk, it_lzz)*gqz)
        end if
        if (rough) then
          ax = ax + turb(kk, it_wall_x)
          az = az + turb(kk, it_wall_z)
        end if
        turb(i, it_held_x) = ax
        turb(i, it_held_z) = az
        turb(i, it_held_nu) = turb(kk, it_nu)
        ! a buffer's velocity is prescribed: its rates are not changed
        if (store%kind(i) /= kind_fluid) cycle
      end if
      store%rates(i, iu) = store%rates(i, iu) + svx/a%rho
      store%rates(i, iw) = store%rates(i, iw) + svz/a%rho
      if (isotropic) then
        store%rates(i, iu) = store%rates(i, iu) - (turb(kk, it_lxx)*gqx + turb(kk, it_lxz)*gqz)
        store%rates(i, iw) = store%rates(i, iw) - (turb(kk, it_lxz)*gqx + turb(kk, it_lzz)*gqz)
      end if
      if (rough) then
        store%rates(i, iu) = store%rates(i, iu) + turb(kk, it_wall_x)
        store%rates(i, iw) = store%rates(i, iw) + turb(kk, it_wall_z)
      end if
    end do
    !$omp end parallel do
  end subroutine eddy_viscous_rates

  !> One block of walk 2 for water particle i (values a, mu_i = rho_i nu_i, q_i): each lane's
  !> shares of the viscous sum and of the gradient of q, weighted as strain_block's. Particle
  !> i itself adds nothing (r^2 = 0, x_ij = 0).
  pure subroutine eddy_block(kb, rvalid, a, mui, qi, ldp, packed, ldt, turb, c, avx, avz, aqx, aqz)
    integer(ik), intent(in) :: kb, ldp, ldt
    real(dp), intent(in) :: rvalid, mui, qi, packed(ldp, n_packed), turb(ldt, n_turb)
    type(particle_values), intent(in) :: a
    type(pair_constants), intent(in) :: c
    real(dp), intent(inout) :: avx(lanes), avz(lanes), aqx(lanes), aqz(lanes)
    integer(ik) :: k, l
    real(dp) :: xij, zij, r2, vf, fv, dq
    !$omp simd private(k, xij, zij, r2, vf, fv, dq)
    do l = 1, lanes
      k = kb + l - 1
      xij = a%x - packed(k, pk_x)
      zij = a%z - packed(k, pk_z)
      r2 = xij*xij + zij*zij
      vf = (merge(1.0_dp, 0.0_dp, r2 < c%r2max)*merge(1.0_dp, 0.0_dp, lane_pos(l) <= rvalid)*packed(k, pk_fluid_like)) &
           *packed(k, pk_vol)*(c%fac*gauss_exp(min(r2*c%inv_d2, c%s2max)))
      fv = vf*(mui + packed(k, pk_rho)*turb(k, it_nu))*r2/(r2 + c%eta2)
      avx(l) = avx(l) + fv*(a%u - packed(k, pk_u))
      avz(l) = avz(l) + fv*(a%w - packed(k, pk_w))
      dq = turb(k, it_q) - qi
      aqx(l) = aqx(l) + vf*dq*xij
      aqz(l) = aqz(l) + vf*dq*zij
    end do
  end subroutine eddy_block

  !> Walk 2's sums for a water particle i near a thin plate, over its visible neighbours.
  pure subroutine eddy_list(store, search, walk, a, c, ldt, turb, mui, qi, svx, svz, gqx, gqz)
    type(particle_store), intent(in) :: store
    type(neighbour_search), intent(in) :: search
    type(walk_cursor), intent(inout) :: walk
    type(particle_values), intent(in) :: a
    type(pair_constants), intent(in) :: c
    integer(ik), intent(in) :: ldt
    real(dp), intent(in) :: turb(ldt, n_turb), mui, qi
    real(dp), intent(out) :: svx, svz, gqx, gqz
    type(neighbour_list) :: list
    integer(ik) :: j, k, m
    real(dp) :: r2, vf, fv, dq
    svx = 0.0_dp
    svz = 0.0_dp
    gqx = 0.0_dp
    gqz = 0.0_dp
    do
      call next_neighbours(search, walk, other_particles, c%r2max, store%state(:, ix), store%state(:, iz), &
                           store%kind, store%face, list)
      do m = 1, list%n
        j = list%j(m)
        if (is_wall(store%kind(j))) cycle
        k = list%k(m)
        r2 = list%r2(m)
        vf = store%aux(ivol, j)*(c%fac*gauss_exp(r2*c%inv_d2))
        fv = vf*(mui + store%state(j, irho)*turb(k, it_nu))*r2/(r2 + c%eta2)
        svx = svx + fv*(a%u - store%state(j, iu))
        svz = svz + fv*(a%w - store%state(j, iw))
        dq = turb(k, it_q) - qi
        gqx = gqx + vf*dq*list%xij(m)
        gqz = gqz + vf*dq*list%zij(m)
      end do
      if (list%n < list_len) exit  ! a list not full is the walk's last
    end do
  end subroutine eddy_list

  !> The closure's accelerations of the step's first sweep (eddy_viscous_rates with hold) added
  !> again to the water's du/dt, dw/dt: a later sweep of the step with flag_turbulence_held,
  !> which walks neither walk, or any sweep of a step that reuses the last walk's
  !> (flag_turbulence_reuse). The particles are those of the walk's sweep: Python adds and
  !> removes particles only between steps, and walks again after it has added, removed,
  !> reordered or changed the kind of any (python/weirsph/solver/stepping.py).
  subroutine held_eddy_rates(store, ldt, turb)
    type(particle_store), intent(in) :: store
    integer(ik), intent(in) :: ldt
    real(dp), intent(in) :: turb(ldt, n_turb)
    integer(ik) :: i
    !$omp parallel do schedule(static) default(none) shared(store, turb) private(i)
    do i = 1, store%n
      if (store%kind(i) /= kind_fluid) cycle
      store%rates(i, iu) = store%rates(i, iu) + turb(i, it_held_x)
      store%rates(i, iw) = store%rates(i, iw) + turb(i, it_held_z)
    end do
    !$omp end parallel do
  end subroutine held_eddy_rates

  !> The largest nu_t of the water [m^2/s], for the step limit dt <= C d^2/nu_t (time_stages.f90:
  !> eddy_diffusion_number): from the
  !> rows in cell order of this sweep's walk, or with held (flag_turbulence_held) from the held
  !> column in the store's order, which a step that reuses the last walk's (whose cell list
  !> has changed since) reads as well (the same particles, the same largest value).
  real(dp) function largest_eddy_viscosity(store, search, ldt, turb, held) result(numax)
    type(particle_store), intent(in) :: store
    type(neighbour_search), intent(in) :: search
    integer(ik), intent(in) :: ldt
    real(dp), intent(in) :: turb(ldt, n_turb)
    logical, intent(in) :: held
    integer(ik) :: i, kk
    numax = 0.0_dp
    if (held) then
      !$omp parallel do schedule(static) default(none) shared(store, turb) private(i) reduction(max: numax)
      do i = 1, store%n
        if (store%kind(i) == kind_fluid) numax = max(numax, turb(i, it_held_nu))
      end do
      !$omp end parallel do
      return
    end if
    !$omp parallel do schedule(static) default(none) shared(store, search, turb) private(kk) reduction(max: numax)
    do kk = 1, store%n
      if (store%kind(search%order(kk)) == kind_fluid) numax = max(numax, turb(kk, it_nu))
    end do
    !$omp end parallel do
  end function largest_eddy_viscosity
end module weirsph_turbulence
