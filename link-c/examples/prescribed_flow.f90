! A fluid participant in Fortran on the Plunge link (the C example prescribed_flow.c, the
! same arguments): a prescribed uniform flow (0, 0, W) on the grid the DEM scene expects.
! Build: gfortran link-c/fortran/plunge_link.f90 link-c/examples/prescribed_flow.f90 \
!          -L target/release -lplunge_link -o prescribed_flow_f
! Run:   ./prescribed_flow_f listen|connect ENDPOINT RUN_ID NX NY NZ H OX OY OZ RHO NU [W]
program prescribed_flow
  use, intrinsic :: iso_c_binding
  use plunge_link
  implicit none
  character(len=256) :: arg(13)
  character(kind=c_char), allocatable, target :: endpoint(:), run_id(:)
  character(kind=c_char), allocatable, target :: b_slip(:), b_in(:), b_out(:)
  type(plunge_options) :: opt
  type(plunge_grid) :: grid
  type(plunge_run_info) :: run
  type(plunge_ledger) :: ledger
  type(c_ptr) :: link, frame_in, frame_out, boundaries(6), eps
  real(c_double), allocatable :: ux(:), uy(:), uz(:)
  real(c_double) :: h, rho, nu, w, t
  integer(c_int) :: s
  integer(c_int64_t) :: k
  integer(c_size_t) :: n, faces(3)
  integer :: i, nargs

  nargs = command_argument_count()
  if (nargs < 12) then
     write (0, *) "usage: prescribed_flow_f listen|connect ENDPOINT RUN_ID NX NY NZ H OX OY OZ RHO NU [W]"
     stop 2
  end if
  do i = 1, min(nargs, 13)
     call get_command_argument(i, arg(i))
  end do
  endpoint = c_str(arg(2))
  run_id = c_str(arg(3))
  do i = 1, 3
     read (arg(3 + i), *) grid%cells(i)
     read (arg(7 + i), *) grid%origin(i)
  end do
  read (arg(7), *) h
  grid%spacing = h
  read (arg(11), *) rho
  read (arg(12), *) nu
  w = 0
  if (nargs >= 13) read (arg(13), *) w

  opt%role = PLUNGE_ROLE_FLUID
  opt%run_id = c_loc(run_id)
  if (trim(arg(1)) == "listen") then
     opt%listen = c_loc(endpoint)
  else
     opt%connect = c_loc(endpoint)
  end if
  s = plunge_link_open(opt, link)
  if (s /= PLUNGE_STATUS_OK) call fail("open", 1)

  b_slip = c_str("slip")
  b_in = c_str("inflow")
  b_out = c_str("outflow")
  boundaries = [c_loc(b_slip), c_loc(b_slip), c_loc(b_slip), c_loc(b_slip), c_loc(b_in), c_loc(b_out)]
  s = plunge_link_handshake_fluid(link, grid, boundaries, rho, nu, 0_c_int64_t, run)
  if (s /= PLUNGE_STATUS_OK) then
     call plunge_link_close(link)
     call fail("handshake", 3)  ! docs/protocol.md: a refused handshake exits 3
  end if
  write (*, '(a, i0, a, es10.3, a)') "Fortran fluid: ", run%steps, " steps of ", run%interval, " s"

  faces = [int(grid%cells(1) + 1, c_size_t) * grid%cells(2) * grid%cells(3), &
       int(grid%cells(1), c_size_t) * (grid%cells(2) + 1) * grid%cells(3), &
       int(grid%cells(1), c_size_t) * grid%cells(2) * (grid%cells(3) + 1)]
  allocate (ux(faces(1)), uy(faces(2)), uz(faces(3)))
  ux = 0
  uy = 0
  uz = w
  do k = run%first_step, run%steps - 1
     ! The time of the frame's state: parallel t_k (sent before the interval), serial t_k+1.
     t = run%interval * real(merge(k, k + 1, run%parallel /= 0), c_double)
     frame_out = plunge_frame_new(k, t, run%interval)
     s = plunge_frame_set(frame_out, c_str("velocity_x"), ux, faces(1))
     s = ior(s, plunge_frame_set(frame_out, c_str("velocity_y"), uy, faces(2)))
     s = ior(s, plunge_frame_set(frame_out, c_str("velocity_z"), uz, faces(3)))
     if (s /= PLUNGE_STATUS_OK) call fail("set", 1)
     if (run%parallel /= 0) then
        if (plunge_link_send(link, frame_out) /= PLUNGE_STATUS_OK) call fail("send", 1)
     end if
     if (plunge_link_recv(link, frame_in) /= PLUNGE_STATUS_OK) call fail("receive", 1)
     eps = plunge_frame_get(frame_in, c_str("void_fraction"), n)
     if (.not. c_associated(eps) .or. n /= int(grid%cells(1), c_size_t) * grid%cells(2) * grid%cells(3)) &
          call fail("void_fraction", 1)
     s = plunge_frame_ledger(frame_in, ledger)
     if (run%parallel == 0) then
        if (plunge_link_send(link, frame_out) /= PLUNGE_STATUS_OK) call fail("send", 1)
     end if
     call plunge_frame_free(frame_in)
     call plunge_frame_free(frame_out)
  end do
  write (*, '(a, es13.6, a)') "particle volume ", ledger%particle_volume, " m3"
  if (plunge_link_finish(link, run%steps) /= PLUNGE_STATUS_OK) call fail("finish", 1)

contains

  subroutine fail(what, code)
    character(len=*), intent(in) :: what
    integer, intent(in) :: code
    write (0, '(a, a, a, a)') "prescribed_flow_f: ", what, ": ", last_error()
    error stop code
  end subroutine fail
end program prescribed_flow
