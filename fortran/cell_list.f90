!> Cell-linked list for the neighbour search: square cells of side kappa d / 2 (or more:
!> a grid of larger cells is walked the same way, with more candidates), so every neighbour
!> of a particle lies within walk_reach = 2 cells of its own, in the 5 x 5 cells around it.
!> Cells of half the support give a candidate square of 7.5 d against 9 d for cells of the
!> support (3 x 3): a third fewer candidates, which the neighbour blocks of the fluid rates
!> all evaluate (neighbour_blocks.f90).
!>
!> The list is a counting sort (O(N)): order(cell_start(c) : cell_start(c+1)-1) are the
!> particles of cell c, in ascending index, so the result does not depend on threads.
!> Cells are numbered row by row, c = cz*ncx + cx + 1, so the five cells cx-2..cx+2 of
!> one row are contiguous in `order` and a particle's candidates are five index ranges.
!>
!> The walk of every pair sum over these cells (the candidate ranges, the support test, the
!> thin plates' visibility) is neighbour_walk.f90.
module weirsph_cell_list
  use weirsph_kinds, only: dp, ik
  implicit none
  private
  public :: cell_grid, make_grid, build_cell_list, grid_and_cell_list, candidate_ranges
  public :: walk_reach, walk_rows

  !> cells a walk reaches on each side of a particle's own: enough for cells of side kappa d / 2
  integer(ik), parameter :: walk_reach = 2
  !> cell rows a walk visits, and cells in each row: 2 walk_reach + 1
  integer(ik), parameter :: walk_rows = 2*walk_reach + 1

  !> Uniform cell grid covering the domain.
  type :: cell_grid
    real(dp) :: xmin = 0.0_dp, zmin = 0.0_dp, size = 0.0_dp
    integer(ik) :: ncx = 0, ncz = 0
  end type cell_grid

contains

  !> The grid of a call from Python: status = -1 if cell_start (ncell1 entries) is too
  !> short for it (fewer than ncx ncz + 1 entries), else 0.
  pure subroutine make_grid(ncell1, xmin, zmin, cell_size, ncx, ncz, grid, status)
    integer(ik), intent(in) :: ncell1, ncx, ncz
    real(dp), intent(in) :: xmin, zmin, cell_size
    type(cell_grid), intent(out) :: grid
    integer(ik), intent(out) :: status
    grid = cell_grid(xmin, zmin, cell_size, ncx, ncz)
    status = 0
    if (ncell1 < ncx*ncz + 1) status = -1
  end subroutine make_grid

  !> make_grid then build_cell_list, as every api.f90 routine that takes a bare grid does:
  !> status -1 (cell_start too short), the index of a particle outside the grid, or 0.
  subroutine grid_and_cell_list(ncell1, xmin, zmin, cell_size, ncx, ncz, n, x, z, cell_of, cell_start, order, &
                                grid, status)
    integer(ik), intent(in) :: ncell1, ncx, ncz, n
    real(dp), intent(in) :: xmin, zmin, cell_size, x(*), z(*)
    integer(ik), intent(out) :: cell_of(*), cell_start(*), order(*)
    type(cell_grid), intent(out) :: grid
    integer(ik), intent(out) :: status
    call make_grid(ncell1, xmin, zmin, cell_size, ncx, ncz, grid, status)
    if (status /= 0) return
    call build_cell_list(n, x, z, grid, cell_of, cell_start, order, status)
  end subroutine grid_and_cell_list

  !> Bin n particles into the grid and sort them by cell.
  !>
  !> status = 0 on success; otherwise the index of the first particle outside the grid
  !> (it left the domain: an instability or a leak through a wall).
  subroutine build_cell_list(n, x, z, grid, cell_of, cell_start, order, status)
    integer(ik), intent(in) :: n
    real(dp), intent(in) :: x(*), z(*)
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(out) :: cell_of(*), cell_start(*), order(*)
    integer(ik), intent(out) :: status
    integer(ik) :: i, c, cx, cz, ncell, first_out, ncx, ncz
    real(dp) :: inv_h, sx, sz, xmin, zmin

    ncx = grid%ncx
    ncz = grid%ncz
    xmin = grid%xmin
    zmin = grid%zmin
    ncell = ncx*ncz
    inv_h = 1.0_dp/grid%size
    ! binning is independent per particle; the first particle outside the grid is a min
    ! reduction, so status does not depend on the thread count
    first_out = n + 1
    !$omp parallel do schedule(static) default(none) shared(n, x, z, xmin, zmin, inv_h, ncx, ncz, cell_of) &
    !$omp private(i, sx, sz, cx, cz) reduction(min: first_out)
    do i = 1, n
      sx = (x(i) - xmin)*inv_h
      sz = (z(i) - zmin)*inv_h
      ! written so that NaN coordinates fail the test too
      if (.not. (sx >= 0.0_dp .and. sx < real(ncx, dp) .and. sz >= 0.0_dp .and. sz < real(ncz, dp))) then
        first_out = min(first_out, i)
        cycle
      end if
      cx = int(sx, ik)
      cz = int(sz, ik)
      cell_of(i) = cz*ncx + cx + 1
    end do
    !$omp end parallel do
    if (first_out <= n) then
      status = first_out
      return
    end if
    status = 0
    cell_start(1:ncell + 1) = 0
    do i = 1, n
      c = cell_of(i)
      cell_start(c + 1) = cell_start(c + 1) + 1
    end do
    ! cell_start(c+1) becomes one past the end of cell c
    cell_start(1) = 1
    do c = 1, ncell
      cell_start(c + 1) = cell_start(c + 1) + cell_start(c)
    end do
    ! fill backwards, decrementing each cell's end: stable, and cell_start(c+1) ends at the start of c
    do i = n, 1, -1
      c = cell_of(i)
      cell_start(c + 1) = cell_start(c + 1) - 1
      order(cell_start(c + 1)) = i
    end do
    do c = 1, ncell
      cell_start(c) = cell_start(c + 1)
    end do
    cell_start(ncell + 1) = n + 1
  end subroutine build_cell_list

  !> Index range kfirst:klast in `order` of the up-to-walk_rows cells of row cz around column cx.
  !> An empty range (klast < kfirst) is returned for a row outside the grid.
  pure subroutine row_range(cx, cz, ncx, ncz, cell_start, kfirst, klast)
    integer(ik), intent(in) :: cx, cz, ncx, ncz
    integer(ik), intent(in) :: cell_start(*)
    integer(ik), intent(out) :: kfirst, klast
    integer(ik) :: row
    if (cz < 0 .or. cz >= ncz) then
      kfirst = 1
      klast = 0
      return
    end if
    row = cz*ncx
    kfirst = cell_start(row + max(cx - walk_reach, 0_ik) + 1)
    klast = cell_start(row + min(cx + walk_reach, ncx - 1_ik) + 2) - 1
  end subroutine row_range

  !> The candidates of a particle in cell `cell`: the up-to-25 cells within walk_reach of it
  !> as walk_rows index ranges kfirst(r):klast(r) of `order`, r = 1 .. walk_rows the rows
  !> from below to above (an empty range for a row outside the grid).
  pure subroutine candidate_ranges(cell, grid, cell_start, kfirst, klast)
    integer(ik), intent(in) :: cell
    type(cell_grid), intent(in) :: grid
    integer(ik), intent(in) :: cell_start(*)
    integer(ik), intent(out) :: kfirst(walk_rows), klast(walk_rows)
    integer(ik) :: cx, cz, r
    cx = mod(cell - 1, grid%ncx)
    cz = (cell - 1)/grid%ncx
    do r = 1, walk_rows
      call row_range(cx, cz + r - 1 - walk_reach, grid%ncx, grid%ncz, cell_start, kfirst(r), klast(r))
    end do
  end subroutine candidate_ranges

end module weirsph_cell_list
