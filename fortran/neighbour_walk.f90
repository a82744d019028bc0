!> The neighbour walk: the one driver every pair sum of the core goes through. For a particle
!> i it hands out i's neighbours within the support that i may see, in the order of the cell
!> list (cell_list.f90), so that every sum adds its pairs in the same order on any thread
!> count and any target:
!>
!>   1. the cell walk: the up to 5 x 5 cells around i's, as walk_rows index ranges of the
!>      cell list's `order`, rows from below to above (candidate_ranges);
!>   2. the partners: every other particle (a fluid particle's sums), or only the particles
!>      that carry fluid values (a boundary particle's extrapolation, boundary_pressure.f90);
!>   3. the support test r^2 < r2max;
!>   4. the thin plates' visibility (thin_plates.f90), tested only for a particle within
!>      reach of a plate (start_walk finds out once per particle).
!>
!> A sum takes its neighbours in one of two forms:
!>   - lists of visible neighbours (next_neighbours), up to list_len at a time, each with its
!>     x_ij, z_ij and r^2: every scalar sum (the fluid rates near a plate, the viscosity, the
!>     boundary extrapolation, the neighbour listing);
!>
!>       call start_walk(search, i, xi, zi, walk)
!>       do
!>         call next_neighbours(search, walk, partners, r2max, x, z, kind, face, list)
!>         do m = 1, list%n
!>           ... the pair (i, list%j(m)): its terms, added to i's sums
!>         end do
!>         if (list%n < list_len) exit  ! a list not full is the walk's last
!>       end do
!>
!>   - the candidate ranges themselves (walk%kfirst, walk%klast), for the fluid rates' blocks
!>     of `lanes` candidates (neighbour_blocks.f90), which weigh the support test instead of
!>     branching on it; only for a particle that no plate can hide a neighbour from
!>     (.not. walk%near), the blocks having no visibility test.
!>
!> A new sum is its pair terms (pair_terms.f90) inside that loop; the walk is not written again.
module weirsph_neighbour_walk
  use weirsph_kinds, only: dp, ik
  use weirsph_particle_kinds, only: is_fluid_source
  use weirsph_cell_list, only: cell_grid, candidate_ranges, walk_rows
  use weirsph_thin_plates, only: plate_set, plate_near, pair_visible
  implicit none
  private
  public :: neighbour_search, walk_cursor, neighbour_list, start_walk, next_neighbours, neighbours_of
  public :: list_len, other_particles, fluid_sources, start_walk_from

  !> neighbours one list holds: about the support's share of a 5 x 5-cell walk (27 on the
  !> lattice), so that one list serves most particles
  integer(ik), parameter :: list_len = 64
  !> the partners of a walk: every particle but i (a fluid particle's sums), or the fluid
  !> sources only (fluid and outflow particles: a boundary particle's extrapolation, whose
  !> visibility is tested from the source's side, i being the face dummy)
  integer(ik), parameter :: other_particles = 1, fluid_sources = 2

  !> What every walk of a sweep shares: the cell grid, the thin plates and the cell list of
  !> the sweep (cell_list.f90: cell_of, cell_start, order), associated with the arrays of the
  !> call (sweep.f90: prepare_call) for its duration.
  type :: neighbour_search
    type(cell_grid) :: grid
    type(plate_set) :: plates
    integer(ik), pointer, contiguous :: cell_of(:) => null(), cell_start(:) => null(), order(:) => null()
  end type neighbour_search

  !> Where the walk of particle i stands: its candidate ranges, the row r and the index k of
  !> the next candidate, and whether a thin plate may hide a neighbour (near).
  type :: walk_cursor
    integer(ik) :: i = 0, r = walk_rows + 1, k = 1
    integer(ik) :: kfirst(walk_rows) = 1, klast(walk_rows) = 0
    real(dp) :: xi = 0.0_dp, zi = 0.0_dp
    logical :: near = .false.
    !> the face code the fluid sources see the walk's point with (-1: face(i))
    integer(ik) :: facei = -1
  end type walk_cursor

  !> Up to list_len visible neighbours of a walk, in the walk's order: j, its row k of the
  !> cell list's order (order(k) = j; for the sweep's work arrays in cell order), x_ij = x_i -
  !> x_j, z_ij and r^2 = x_ij^2 + z_ij^2.
  type :: neighbour_list
    integer(ik) :: n = 0
    integer(ik) :: j(list_len), k(list_len)
    real(dp) :: xij(list_len), zij(list_len), r2(list_len)
  end type neighbour_list

contains

  !> Begin the walk of particle i at (xi, zi): its candidate ranges, and whether it lies within
  !> reach of a thin plate (only then are its pairs tested for visibility).
  pure subroutine start_walk(search, i, xi, zi, walk)
    type(neighbour_search), intent(in) :: search
    ! by value: a caller's particle record is then not taken to be seen through them
    integer(ik), value :: i
    real(dp), value :: xi, zi
    type(walk_cursor), intent(out) :: walk
    call begin_walk(search, i, xi, zi, search%cell_of(i), -1_ik, walk)
  end subroutine start_walk

  !> Begin a walk for particle i around another point (xp, zp), from the cell that holds it, its
  !> fluid sources seeing the point as a dummy of face code facep: a wall dummy's ghost point
  !> (boundary_pressure.f90). inside = .false. (and no walk) where the point lies off the grid.
  pure subroutine start_walk_from(search, i, xp, zp, facep, walk, inside)
    type(neighbour_search), intent(in) :: search
    integer(ik), value :: i, facep
    real(dp), value :: xp, zp
    type(walk_cursor), intent(out) :: walk
    logical, intent(out) :: inside
    real(dp) :: sx, sz
    sx = (xp - search%grid%xmin)/search%grid%size
    sz = (zp - search%grid%zmin)/search%grid%size
    inside = sx >= 0.0_dp .and. sx < real(search%grid%ncx, dp) .and. sz >= 0.0_dp .and. sz < real(search%grid%ncz, dp)
    if (.not. inside) return
    call begin_walk(search, i, xp, zp, int(sz, ik)*search%grid%ncx + int(sx, ik) + 1, facep, walk)
  end subroutine start_walk_from

  !> What both starts share: the walk of particle i about (xp, zp) over the candidates of cell
  !> `cell`, its sources seeing the point with face code facep (-1: face(i)), and whether it
  !> lies within reach of a thin plate (only then are its pairs tested for visibility).
  pure subroutine begin_walk(search, i, xp, zp, cell, facep, walk)
    type(neighbour_search), intent(in) :: search
    integer(ik), intent(in) :: i, cell, facep
    real(dp), intent(in) :: xp, zp
    type(walk_cursor), intent(out) :: walk
    walk%i = i
    walk%facei = facep
    walk%xi = xp
    walk%zi = zp
    walk%near = search%plates%n_plates > 0
    if (walk%near) walk%near = plate_near(search%plates, xp, zp)
    call candidate_ranges(cell, search%grid, search%cell_start, walk%kfirst, walk%klast)
    walk%r = 1
    walk%k = walk%kfirst(1)
  end subroutine begin_walk

  !> The next visible neighbours of the walk (at most list_len; fewer, down to none, once
  !> the walk is over): the candidates j that are partners of i, closer than sqrt(r2max) and, near a
  !> plate, visible. x, z: every particle's position; kind is read for fluid_sources, face
  !> near a plate.
  pure subroutine next_neighbours(search, walk, partners, r2max, x, z, kind, face, list)
    type(neighbour_search), intent(in) :: search
    type(walk_cursor), intent(inout) :: walk
    integer(ik), intent(in) :: partners
    real(dp), intent(in) :: r2max, x(*), z(*)
    integer(ik), intent(in) :: kind(*), face(*)
    type(neighbour_list), intent(inout) :: list
    ! one loop per kind of partner, each without the other's tests
    if (partners == fluid_sources) then
      call next_sources(search, walk, r2max, x, z, kind, face, list)
    else
      call next_others(search, walk, r2max, x, z, face, list)
    end if
  end subroutine next_neighbours

  !> next_neighbours for the partners other_particles: every j /= i.
  pure subroutine next_others(search, walk, r2max, x, z, face, list)
    type(neighbour_search), intent(in) :: search
    type(walk_cursor), intent(inout) :: walk
    real(dp), intent(in) :: r2max, x(*), z(*)
    integer(ik), intent(in) :: face(*)
    type(neighbour_list), intent(inout) :: list
    integer(ik) :: i, j, k, n, r, last
    real(dp) :: xi, zi, xij, zij, r2
    logical :: near
    ! the walk's fields in locals: the list's stores cannot then be taken to change them
    i = walk%i
    xi = walk%xi
    zi = walk%zi
    near = walk%near
    n = 0
    r = walk%r
    k = walk%k
    do while (r <= walk_rows)
      last = walk%klast(r)
      do while (k <= last)
        if (n == list_len) go to 100
        j = search%order(k)
        k = k + 1
        if (j == i) cycle
        xij = xi - x(j)
        zij = zi - z(j)
        r2 = xij*xij + zij*zij
        if (r2 >= r2max) cycle
        if (near) then
          if (.not. pair_visible(search%plates, xi, zi, x(j), z(j), face(j))) cycle
        end if
        n = n + 1
        list%j(n) = j
        list%k(n) = k - 1
        list%xij(n) = xij
        list%zij(n) = zij
        list%r2(n) = r2
      end do
      r = r + 1
      if (r <= walk_rows) k = walk%kfirst(r)
    end do
100 walk%r = r
    walk%k = k
    list%n = n
  end subroutine next_others

  !> next_neighbours for the partners fluid_sources: the fluid sources j of a boundary
  !> particle i, each seeing i from its own side of a plate (a face dummy shows one side only).
  pure subroutine next_sources(search, walk, r2max, x, z, kind, face, list)
    type(neighbour_search), intent(in) :: search
    type(walk_cursor), intent(inout) :: walk
    real(dp), intent(in) :: r2max, x(*), z(*)
    integer(ik), intent(in) :: kind(*), face(*)
    type(neighbour_list), intent(inout) :: list
    integer(ik) :: j, k, n, r, last, facei
    real(dp) :: xi, zi, xij, zij, r2
    logical :: near
    xi = walk%xi
    zi = walk%zi
    near = walk%near
    facei = 0
    if (near) then
      facei = walk%facei
      if (facei < 0) facei = face(walk%i)
    end if
    n = 0
    r = walk%r
    k = walk%k
    do while (r <= walk_rows)
      last = walk%klast(r)
      do while (k <= last)
        if (n == list_len) go to 100
        j = search%order(k)
        k = k + 1
        if (.not. is_fluid_source(kind(j))) cycle
        xij = xi - x(j)
        zij = zi - z(j)
        r2 = xij*xij + zij*zij
        if (r2 >= r2max) cycle
        if (near) then
          if (.not. pair_visible(search%plates, x(j), z(j), xi, zi, facei)) cycle
        end if
        n = n + 1
        list%j(n) = j
        list%k(n) = k - 1
        list%xij(n) = xij
        list%zij(n) = zij
        list%r2(n) = r2
      end do
      r = r + 1
      if (r <= walk_rows) k = walk%kfirst(r)
    end do
100 walk%r = r
    walk%k = k
    list%n = n
  end subroutine next_sources

  !> The particles j /= i around particle i with squared distance below r2max (the walk,
  !> with no plates): nfound of them, the first size(found) stored in found (in the order of
  !> the cell list). A zero-size found only counts them.
  pure subroutine neighbours_of(search, i, x, z, r2max, found, nfound)
    type(neighbour_search), intent(in) :: search
    integer(ik), intent(in) :: i
    real(dp), intent(in) :: x(*), z(*), r2max
    integer(ik), intent(inout) :: found(:)
    integer(ik), intent(out) :: nfound
    type(walk_cursor) :: walk
    type(neighbour_list) :: list
    integer(ik) :: m, none(0)
    nfound = 0
    call start_walk(search, i, x(i), z(i), walk)
    do
      call next_neighbours(search, walk, other_particles, r2max, x, z, none, none, list)
      do m = 1, list%n
        if (nfound + m <= size(found)) found(nfound + m) = list%j(m)
      end do
      nfound = nfound + list%n
      if (list%n < list_len) exit  ! a list not full is the walk's last
    end do
  end subroutine neighbours_of
end module weirsph_neighbour_walk
