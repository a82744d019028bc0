!> Thin plates (METHOD §4: "the thin weir plate has fluid on both sides, so a fluid particle
!> must only see the dummy layers of its own side"). A plate thinner than the wall_layers
!> dummy layers a face needs is given one full set of dummy columns per face (left face:
!> columns at xL + (k - 1/2) dx, right face: xR - (k - 1/2) dx, k = 1 .. wall_layers, built in
!> compile.py). Columns inside the plate are "real", those beyond it, on the far side,
!> "ghosts". Each face dummy takes its pressure from its own side's fluid only.
!>
!> Visibility of a pair (i, j), i a fluid or buffer particle, through plate p with mid-plane
!> x = xm between z = zb and zt (the blocking segment):
!>   * j not a face dummy of p: visible unless the segment i-j crosses the blocking segment
!>     (no fluid-fluid interaction and no wall extrapolation through the plate);
!>   * j a face dummy of p on side s: visible only if i is on side s of xm, and a ghost only
!>     if the segment i-j crosses the blocking segment (a ghost stands for the solid seen
!>     through the face, so above the crest the real fluid beyond takes its place and
!>     nothing is counted twice).
!>
!> face(j) = 0 for every other particle; for a face dummy of plate p,
!> face = 4 (p - 1) + c with c = 1 left real, 2 left ghost, 3 right real, 4 right ghost.
module weirsph_thin_plates
  use weirsph_kinds, only: dp, ik
  use weirsph_parameters, only: max_thin_plates
  implicit none
  private
  public :: plate_set, plate_near, pair_visible

  !> The thin plates of one call: their number and, per plate, mid-plane x, bottom z, top z
  !> and the reach of its visibility test [m]. The geometry is its own argument, not part of
  !> the parameter record: gates change it during a run, the record stays as compiled.
  type :: plate_set
    integer(ik) :: n_plates = 0
    real(dp) :: plate(4, max_thin_plates) = 0.0_dp
  end type plate_set

contains

  !> Whether (x, z) lies within the support of any thin plate's face dummies or blocking
  !> segment; only such particles need the visibility test (plates%plate(4, p) = reach [m]).
  pure logical function plate_near(plates, x, z)
    type(plate_set), intent(in) :: plates
    real(dp), intent(in) :: x, z
    integer(ik) :: p
    plate_near = .false.
    do p = 1, plates%n_plates
      if (abs(x - plates%plate(1, p)) < plates%plate(4, p) .and. z > plates%plate(2, p) - plates%plate(4, p) &
          .and. z < plates%plate(3, p) + plates%plate(4, p)) then
        plate_near = .true.
        return
      end if
    end do
  end function plate_near

  !> Whether the segment from (xi, zi) to (xj, zj) crosses plate p's blocking segment.
  pure logical function crosses(plates, p, xi, zi, xj, zj)
    type(plate_set), intent(in) :: plates
    integer(ik), intent(in) :: p
    real(dp), intent(in) :: xi, zi, xj, zj
    real(dp) :: xm, zc
    xm = plates%plate(1, p)
    crosses = .false.
    if ((xi - xm)*(xj - xm) >= 0.0_dp) return
    zc = zi + (zj - zi)*(xm - xi)/(xj - xi)
    crosses = zc >= plates%plate(2, p) .and. zc <= plates%plate(3, p)
  end function crosses

  !> Whether particle i at (xi, zi) (fluid or buffer) interacts with particle j at (xj, zj)
  !> whose face code is facej.
  pure logical function pair_visible(plates, xi, zi, xj, zj, facej)
    type(plate_set), intent(in) :: plates
    real(dp), intent(in) :: xi, zi, xj, zj
    integer(ik), intent(in) :: facej
    integer(ik) :: p, pj, c
    pj = 0
    c = 0
    if (facej > 0) then
      pj = (facej - 1)/4 + 1
      c = facej - 4*(pj - 1)
    end if
    pair_visible = .false.
    do p = 1, plates%n_plates
      if (p == pj) then
        if (c <= 2 .and. xi >= plates%plate(1, p)) return          ! left face, i not on the left
        if (c >= 3 .and. xi <= plates%plate(1, p)) return          ! right face, i not on the right
        if (mod(c, 2) == 0 .and. .not. crosses(plates, p, xi, zi, xj, zj)) return
      else
        if (crosses(plates, p, xi, zi, xj, zj)) return
      end if
    end do
    pair_visible = .true.
  end function pair_visible
end module weirsph_thin_plates
