! A passive observer in Fortran on the Plunge link (docs/external-codes.md, docs/protocol.md
! "Watching a run"): it listens on ENDPOINT for run RUN_ID (start it first, then `plunge run
! SCENE --observer ENDPOINT`; with a run key, PLUNGE_RUN_KEY in its environment), counts the
! handshakes, frames and STOP/ERROR of each side until both sides have ended, and prints
!   observed dem: H handshakes, F frames; fluid: H handshakes, F frames; ends: 2; last step S
! Build: gfortran link-c/fortran/plunge_link.f90 link-c/examples/observer.f90 \
!          -L target/release -lplunge_link -o observer_f
! Run:   ./observer_f ENDPOINT RUN_ID [SECONDS]
program observer
  use, intrinsic :: iso_c_binding
  use plunge_link
  implicit none
  character(len=256) :: arg(3)
  character(kind=c_char), allocatable, target :: endpoint(:), run_id(:)
  type(plunge_observer_options) :: opt
  type(plunge_observed) :: seen
  type(c_ptr) :: obs
  integer(c_int) :: s
  integer(c_int64_t) :: counts(2, 0:2), last_step
  real(c_double) :: limit, waited
  integer :: i, nargs, side

  nargs = command_argument_count()
  if (nargs < 2) then
     write (0, *) "usage: observer_f ENDPOINT RUN_ID [SECONDS]"
     stop 2
  end if
  do i = 1, min(nargs, 3)
     call get_command_argument(i, arg(i))
  end do
  limit = 120
  if (nargs >= 3) read (arg(3), *) limit
  endpoint = c_str(arg(1))
  run_id = c_str(arg(2))
  opt%run_id = c_loc(run_id)
  opt%listen = c_loc(endpoint)
  s = plunge_observer_open(opt, obs)
  if (s /= PLUNGE_STATUS_OK) then
     write (0, *) "error: ", last_error()
     stop 1
  end if
  ! The line a launcher waits for before it starts the run.
  write (*, '(a)') "observer listening"
  flush (6)
  counts = 0
  last_step = 0
  waited = 0
  do while (plunge_observer_ends(obs) < 2 .and. waited < limit)
     s = plunge_observer_next(obs, 1.0_c_double, seen)
     if (s == PLUNGE_STATUS_TIMEOUT) then
        waited = waited + 1
        cycle
     else if (s /= PLUNGE_STATUS_OK) then
        write (0, *) "error: ", last_error()
        stop 1
     end if
     side = seen%sender
     if (side < 1 .or. side > 2 .or. seen%topic < 0 .or. seen%topic > 2) then
        write (0, *) "error: a message of unknown sender or topic"
        stop 1
     end if
     counts(side, seen%topic) = counts(side, seen%topic) + 1
     if (seen%topic == PLUNGE_TOPIC_FRAME) last_step = max(last_step, seen%step)
  end do
  write (*, '(a,i0,a,i0,a,i0,a,i0,a,i0,a,i0)') "observed dem: ", counts(1, 0), " handshakes, ", &
       counts(1, 1), " frames; fluid: ", counts(2, 0), " handshakes, ", counts(2, 1), &
       " frames; ends: ", plunge_observer_ends(obs), "; last step ", last_step
  s = plunge_observer_close(obs)
  if (plunge_observer_ends(c_null_ptr) /= 0 .or. s /= PLUNGE_STATUS_OK) stop 1
end program observer
