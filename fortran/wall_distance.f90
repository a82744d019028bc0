!> The distance from a point to the nearest wall particle where a term needs it beyond the
!> kernel's support: the mixing length's wall damping l = kappa y (turbulence.f90) acts up to
!> y = l_max/kappa, which at a fine resolution lies several supports from the wall (at h/dx = 20
!> and l_max = 0.09 h, 4.4 dx), where no walk of the pair sums sees a dummy.
!>
!> The walls do not move, so their particles are indexed once (Python builds the index when the
!> walls are built or rebuilt, python/weirsph/core.py: wall_index): a cell list of the wall
!> particles alone, cells of at least half the reach R, so that every wall particle within R of
!> a point lies in the 5 x 5 cells around its own (cell_list.f90: candidate_ranges), and the
!> wall positions in the cells' order. The search is a minimum of squared distances, exact and
!> independent of the order of the candidates: its result is the same bits on any thread count.
module weirsph_wall_distance
  use weirsph_kinds, only: dp, ik
  use weirsph_cell_list, only: cell_grid, candidate_ranges, walk_rows
  implicit none
  private
  public :: wall_index, nearest_wall_r2

  !> The wall particles of a scene, indexed by cell: n positions xz(1:n, 1:2) in the order of
  !> their cells, cell_start(c) the first of cell c (cell_start(ncx ncz + 1) = n + 1). n = 0:
  !> no index (the terms then see a wall only within the support).
  type :: wall_index
    type(cell_grid) :: grid
    integer(ik) :: n = 0
    integer(ik), pointer, contiguous :: cell_start(:) => null()
    real(dp), pointer, contiguous :: xz(:, :) => null()
  end type wall_index

contains

  !> The squared distance from (x, z) to the nearest wall particle among those of the 5 x 5
  !> cells around the point's cell (every one within the reach, the index's two cells, and
  !> some beyond it), or huge if there is none. A point outside the index's grid is taken to
  !> the nearest cell of its edge (the index covers the particles' grid; this is only a guard).
  pure real(dp) function nearest_wall_r2(walls, x, z) result(r2)
    type(wall_index), intent(in) :: walls
    real(dp), intent(in) :: x, z
    integer(ik) :: cx, cz, r, k, kfirst(walk_rows), klast(walk_rows)
    real(dp) :: dxw, dzw
    r2 = huge(1.0_dp)
    if (walls%n <= 0) return
    cx = min(max(int(floor((x - walls%grid%xmin)/walls%grid%size), ik), 0_ik), walls%grid%ncx - 1_ik)
    cz = min(max(int(floor((z - walls%grid%zmin)/walls%grid%size), ik), 0_ik), walls%grid%ncz - 1_ik)
    call candidate_ranges(cz*walls%grid%ncx + cx + 1_ik, walls%grid, walls%cell_start, kfirst, klast)
    do r = 1, walk_rows
      do k = kfirst(r), klast(r)
        dxw = x - walls%xz(k, 1)
        dzw = z - walls%xz(k, 2)
        r2 = min(r2, dxw*dxw + dzw*dzw)
      end do
    end do
  end function nearest_wall_r2

end module weirsph_wall_distance
