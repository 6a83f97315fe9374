! The Plunge coupling link for Fortran (iso_c_binding): the types and interfaces of
! link-c/include/plunge_link.h, written by hand in the same order; CI compiles and runs
! link-c/examples/prescribed_flow.f90 against our DEM node with it (scripts/check-fortran.sh),
! so a drift from the header shows as a failed run. docs/external-codes.md.
module plunge_link
  use, intrinsic :: iso_c_binding
  implicit none

  integer(c_int), parameter :: PLUNGE_ROLE_DEM = 1, PLUNGE_ROLE_FLUID = 2
  integer(c_int), parameter :: PLUNGE_STATUS_OK = 0, PLUNGE_STATUS_ARGUMENT = 1, &
       PLUNGE_STATUS_TRANSPORT = 2, PLUNGE_STATUS_REFUSED = 3, PLUNGE_STATUS_PEER_STOPPED = 4, &
       PLUNGE_STATUS_PEER_ERROR = 5, PLUNGE_STATUS_PEER_GONE = 6, PLUNGE_STATUS_TIMEOUT = 7, &
       PLUNGE_STATUS_BAD_FRAME = 8

  type, bind(c) :: plunge_options
     integer(c_int) :: role
     type(c_ptr) :: run_id = c_null_ptr, listen = c_null_ptr, connect = c_null_ptr, key_hex = c_null_ptr
     real(c_double) :: peer_timeout_s = 0, step_timeout_s = 0
     integer(c_int64_t) :: lease_ms = 0
     type(c_ptr) :: router = c_null_ptr
  end type plunge_options

  type, bind(c) :: plunge_grid
     integer(c_int32_t) :: cells(3)
     real(c_double) :: origin(3), spacing(3)
  end type plunge_grid

  type, bind(c) :: plunge_run_info
     real(c_double) :: interval
     integer(c_int64_t) :: steps, first_step
     integer(c_int32_t) :: parallel, substeps
  end type plunge_run_info

  integer(c_int), parameter :: PLUNGE_TOPIC_HANDSHAKE = 0, PLUNGE_TOPIC_FRAME = 1, &
       PLUNGE_TOPIC_CONTROL = 2

  !> How to open a passive observer (plunge_observer_open); NULL strings take the default.
  type, bind(c) :: plunge_observer_options
     type(c_ptr) :: run_id = c_null_ptr, listen = c_null_ptr, connect = c_null_ptr, &
          key_hex = c_null_ptr, record_path = c_null_ptr
  end type plunge_observer_options

  !> One observed message; control and reason point into the observer (valid until its
  !> next call).
  type, bind(c) :: plunge_observed
     integer(c_int) :: sender, topic
     integer(c_int64_t) :: step
     real(c_double) :: time
     integer(c_int64_t) :: bytes
     type(c_ptr) :: control, reason
  end type plunge_observed

  type, bind(c) :: plunge_ledger
     real(c_double) :: drag_on_particles(3), source_to_fluid(3)
     real(c_double) :: particle_volume, solid_volume_from_eps
  end type plunge_ledger

  interface
     function plunge_last_error() bind(c, name="plunge_last_error") result(p)
       import :: c_ptr
       type(c_ptr) :: p
     end function plunge_last_error

     function plunge_link_open(options, link) bind(c, name="plunge_link_open") result(s)
       import :: c_ptr, c_int, plunge_options
       type(plunge_options), intent(in) :: options
       type(c_ptr), intent(out) :: link
       integer(c_int) :: s
     end function plunge_link_open

     function plunge_link_handshake_fluid(link, grid, boundaries, density, nu, first_step, run) &
          bind(c, name="plunge_link_handshake_fluid") result(s)
       import :: c_ptr, c_int, c_double, c_int64_t, plunge_grid, plunge_run_info
       type(c_ptr), value :: link
       type(plunge_grid), intent(in) :: grid
       type(c_ptr), intent(in) :: boundaries(6)
       real(c_double), value :: density, nu
       integer(c_int64_t), value :: first_step
       type(plunge_run_info), intent(out) :: run
       integer(c_int) :: s
     end function plunge_link_handshake_fluid

     function plunge_frame_new(step, time, dt) bind(c, name="plunge_frame_new") result(f)
       import :: c_ptr, c_double, c_int64_t
       integer(c_int64_t), value :: step
       real(c_double), value :: time, dt
       type(c_ptr) :: f
     end function plunge_frame_new

     subroutine plunge_frame_free(f) bind(c, name="plunge_frame_free")
       import :: c_ptr
       type(c_ptr), value :: f
     end subroutine plunge_frame_free

     function plunge_frame_set(f, name, data, n) bind(c, name="plunge_frame_set") result(s)
       import :: c_ptr, c_int, c_char, c_double, c_size_t
       type(c_ptr), value :: f
       character(kind=c_char), intent(in) :: name(*)
       real(c_double), intent(in) :: data(*)
       integer(c_size_t), value :: n
       integer(c_int) :: s
     end function plunge_frame_set

     function plunge_frame_get(f, name, n) bind(c, name="plunge_frame_get") result(p)
       import :: c_ptr, c_char, c_size_t
       type(c_ptr), value :: f
       character(kind=c_char), intent(in) :: name(*)
       integer(c_size_t), intent(out) :: n
       type(c_ptr) :: p
     end function plunge_frame_get

     function plunge_frame_ledger(f, out) bind(c, name="plunge_frame_ledger") result(s)
       import :: c_ptr, c_int, plunge_ledger
       type(c_ptr), value :: f
       type(plunge_ledger), intent(out) :: out
       integer(c_int) :: s
     end function plunge_frame_ledger

     function plunge_link_send(link, f) bind(c, name="plunge_link_send") result(s)
       import :: c_ptr, c_int
       type(c_ptr), value :: link, f
       integer(c_int) :: s
     end function plunge_link_send

     function plunge_link_recv(link, f) bind(c, name="plunge_link_recv") result(s)
       import :: c_ptr, c_int
       type(c_ptr), value :: link
       type(c_ptr), intent(out) :: f
       integer(c_int) :: s
     end function plunge_link_recv

     function plunge_link_finish(link, steps) bind(c, name="plunge_link_finish") result(s)
       import :: c_ptr, c_int, c_int64_t
       type(c_ptr), value :: link
       integer(c_int64_t), value :: steps
       integer(c_int) :: s
     end function plunge_link_finish

     function plunge_link_abort(link, reason) bind(c, name="plunge_link_abort") result(s)
       import :: c_ptr, c_int, c_char
       type(c_ptr), value :: link
       character(kind=c_char), intent(in) :: reason(*)
       integer(c_int) :: s
     end function plunge_link_abort

     subroutine plunge_link_close(link) bind(c, name="plunge_link_close")
       import :: c_ptr
       type(c_ptr), value :: link
     end subroutine plunge_link_close

     function plunge_observer_open(options, observer) bind(c, name="plunge_observer_open") result(s)
       import :: c_ptr, c_int, plunge_observer_options
       type(plunge_observer_options), intent(in) :: options
       type(c_ptr), intent(out) :: observer
       integer(c_int) :: s
     end function plunge_observer_open

     function plunge_observer_next(observer, timeout_s, out) bind(c, name="plunge_observer_next") result(s)
       import :: c_ptr, c_int, c_double, plunge_observed
       type(c_ptr), value :: observer
       real(c_double), value :: timeout_s
       type(plunge_observed), intent(out) :: out
       integer(c_int) :: s
     end function plunge_observer_next

     function plunge_observer_ends(observer) bind(c, name="plunge_observer_ends") result(n)
       import :: c_ptr, c_int32_t
       type(c_ptr), value :: observer
       integer(c_int32_t) :: n
     end function plunge_observer_ends

     function plunge_observer_close(observer) bind(c, name="plunge_observer_close") result(s)
       import :: c_ptr, c_int
       type(c_ptr), value :: observer
       integer(c_int) :: s
     end function plunge_observer_close
  end interface

contains

  !> A Fortran string as a NUL-terminated C character array.
  function c_str(s) result(c)
    character(len=*), intent(in) :: s
    character(kind=c_char), allocatable :: c(:)
    integer :: i
    allocate (c(len_trim(s) + 1))
    do i = 1, len_trim(s)
       c(i) = s(i:i)
    end do
    c(len_trim(s) + 1) = c_null_char
  end function c_str

  !> The message of the last failed call.
  function last_error() result(msg)
    character(len=:), allocatable :: msg
    character(kind=c_char), pointer :: chars(:)
    integer :: n
    call c_f_pointer(plunge_last_error(), chars, [4096])
    n = 0
    do while (n < 4096)
       if (chars(n + 1) == c_null_char) exit
       n = n + 1
    end do
    allocate (character(len=n) :: msg)
    msg = transfer(chars(1:n), msg)
  end function last_error
end module plunge_link
