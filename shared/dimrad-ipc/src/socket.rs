//! The copying transport: the same frames as the shared-memory ports,
//! carried as datagrams over Unix domain sockets. It is there so that the
//! zero-copy design can be measured against the obvious alternative in the
//! same five-process pipeline (`[ipc] transport = "unix-socket"`,
//! `dimrad bench latency`); shared memory stays the default.
//!
//! Every port binds a name in Linux's abstract socket namespace, which
//! vanishes with its process, so a killed process leaves nothing behind:
//! a subscriber binds the first free `dimrad/{service}/s{i}` (i below
//! [`MAX_SUBSCRIBERS`]), a publisher the first free `dimrad/{service}/p{i}`
//! (i below [`MAX_PUBLISHERS`]). A publisher sends each frame to every bound
//! subscriber name, from a sending socket per name: one copy into the
//! kernel per subscriber, one copy out in each subscriber. A subscriber
//! that cannot take a frame (its kernel queue full) misses it; it shows as
//! a sequence gap, as an overflow does in shared memory. Abstract names
//! carry no file permissions, so any local process can send to one: every
//! subscriber asks for its senders' credentials (`SO_PASSCRED`) and takes
//! datagrams only from processes of its own user (or root). Datagrams of
//! other users, and datagrams that are not a frame of this build, are
//! skipped and counted, never an error.
//!
//! Buffers are allocated at start-up: the publisher's frame, and per
//! subscriber [`Payload::SUBSCRIBER_BUFFER`] queued frames plus
//! [`MAX_BORROWED_FRAMES`] frames the caller may hold.

use core::cell::{Cell, RefCell};
use core::time::Duration;
use std::collections::VecDeque;
use std::io;
use std::os::fd::AsRawFd;
use std::os::linux::net::SocketAddrExt;
use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::sync::Arc;

use crossbeam_queue::ArrayQueue;

use crate::payload::Payload;
use crate::port::{PortError, PublishError, ReceiveFrameError, MAX_PUBLISHERS, MAX_SUBSCRIBERS};

/// Frames a subscriber's caller may hold at once (a worker holds the frame
/// that waits for its IMU sample, and takes the next).
pub(crate) const MAX_BORROWED_FRAMES: usize = 2;

/// Longest abstract socket name Linux accepts (`sun_path` less its NUL).
const MAX_NAME_BYTES: usize = 107;

/// Which side of a service a port name belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Role {
    /// `…/p{i}`, i below [`MAX_PUBLISHERS`].
    Publisher,
    /// `…/s{i}`, i below [`MAX_SUBSCRIBERS`].
    Subscriber,
}

impl Role {
    /// The letter of the role's names.
    fn letter(self) -> char {
        match self {
            Self::Publisher => 'p',
            Self::Subscriber => 's',
        }
    }

    /// How many names of the role a service has.
    fn count(self) -> usize {
        match self {
            Self::Publisher => MAX_PUBLISHERS,
            Self::Subscriber => MAX_SUBSCRIBERS,
        }
    }

    /// The role's ports, plural, for messages.
    fn plural(self) -> &'static str {
        match self {
            Self::Publisher => "publishers",
            Self::Subscriber => "subscribers",
        }
    }
}

/// The abstract name of port `index` of `role` on `service`.
fn port_address(service: &str, role: Role, index: usize) -> Result<SocketAddr, PortError> {
    let name = format!("dimrad/{service}/{}{index}", role.letter());
    if name.len() > MAX_NAME_BYTES {
        return Err(PortError::Socket {
            service: service.to_owned(),
            reason: format!(
                "the socket name {name:?} is longer than the {MAX_NAME_BYTES} bytes Linux \
                 accepts: use a shorter service prefix"
            ),
        });
    }
    SocketAddr::from_abstract_name(name.as_bytes()).map_err(|error| PortError::Socket {
        service: service.to_owned(),
        reason: format!("the socket name {name:?} is not usable: {error}"),
    })
}

/// Binds the first free port name of `role`, non-blocking.
fn bind_first_free(service: &str, role: Role) -> Result<UnixDatagram, PortError> {
    let socket_error = |reason: String| PortError::Socket {
        service: service.to_owned(),
        reason,
    };
    for index in 0..role.count() {
        match UnixDatagram::bind_addr(&port_address(service, role, index)?) {
            Ok(socket) => {
                socket.set_nonblocking(true).map_err(|error| {
                    socket_error(format!("cannot make it non-blocking: {error}"))
                })?;
                return Ok(socket);
            }
            Err(error) if error.kind() == io::ErrorKind::AddrInUse => continue,
            Err(error) => return Err(socket_error(format!("cannot bind a socket: {error}"))),
        }
    }
    Err(socket_error(format!(
        "all {} {} are connected",
        role.count(),
        role.plural()
    )))
}

/// How many port names of `role` are bound now.
fn bound_ports(service: &str, role: Role) -> Result<usize, PortError> {
    let probe = UnixDatagram::unbound().map_err(|error| PortError::Socket {
        service: service.to_owned(),
        reason: format!("cannot create a probe socket: {error}"),
    })?;
    let mut bound = 0;
    for index in 0..role.count() {
        // Connecting a datagram socket sends nothing; it fails when no
        // socket has the name.
        if probe
            .connect_addr(&port_address(service, role, index)?)
            .is_ok()
        {
            bound += 1;
        }
    }
    Ok(bound)
}

/// Publishers and subscribers bound on `service` now.
pub(crate) fn connected_ports(service: &str) -> Result<(usize, usize), PortError> {
    Ok((
        bound_ports(service, Role::Publisher)?,
        bound_ports(service, Role::Subscriber)?,
    ))
}

/// A zeroed frame on the heap (payloads are up to 130 KiB: never on the stack).
fn zeroed_frame<T: Payload>() -> Box<T> {
    let layout = std::alloc::Layout::new::<T>();
    // SAFETY: payloads are never zero-sized (they hold a header).
    let memory = unsafe { std::alloc::alloc_zeroed(layout) };
    if memory.is_null() {
        std::alloc::handle_alloc_error(layout);
    }
    // SAFETY: the memory was allocated with `T`'s layout by the global
    // allocator, and `T: Payload` promises that every bit pattern, zeros
    // included, is a valid value.
    unsafe { Box::from_raw(memory.cast::<T>()) }
}

/// The bytes of `frame`.
fn frame_bytes<T: Payload>(frame: &T) -> &[u8] {
    // SAFETY: `T: Payload` is a repr(C) type of integers, floats and arrays
    // of them; frames live in zero-initialised boxes and are written field
    // by field, so every byte is initialised.
    unsafe { core::slice::from_raw_parts((frame as *const T).cast::<u8>(), size_of::<T>()) }
}

/// The bytes of `frame`, writable.
fn frame_bytes_mut<T: Payload>(frame: &mut T) -> &mut [u8] {
    // SAFETY: as `frame_bytes`; any bytes written form a valid `T`.
    unsafe { core::slice::from_raw_parts_mut((frame as *mut T).cast::<u8>(), size_of::<T>()) }
}

/// Frames of `T` each sending socket asks the kernel to buffer: more than
/// a receiver's queue holds (`net.unix.max_dgram_qlen`, 10 by default).
const SEND_BUFFER_FRAMES: usize = 16;

/// Sets the send buffer of `socket` to `bytes` (the kernel caps the
/// request at `net.core.wmem_max` and doubles it) and returns what it
/// grants.
fn set_send_buffer(socket: &UnixDatagram, bytes: usize) -> usize {
    let requested = libc::c_int::try_from(bytes).unwrap_or(libc::c_int::MAX);
    let mut granted: libc::c_int = 0;
    let mut length = size_of::<libc::c_int>() as libc::socklen_t;
    // SAFETY: a valid socket, options of type c_int, and pointers to a
    // c_int and its length.
    unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_SNDBUF,
            (&requested as *const libc::c_int).cast(),
            size_of::<libc::c_int>() as libc::socklen_t,
        );
        libc::getsockopt(
            socket.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_SNDBUF,
            (&mut granted as *mut libc::c_int).cast(),
            &mut length,
        );
    }
    usize::try_from(granted).unwrap_or(0)
}

/// One subscriber name the publisher sends to, with a socket of its own:
/// the kernel charges every queued datagram to the sending socket, so one
/// socket per destination keeps a stalled subscriber from using up the
/// budget of the others.
struct Destination {
    address: SocketAddr,
    socket: UnixDatagram,
}

/// The sending side of the copying transport.
pub(crate) struct SocketPublisher<T: Payload> {
    /// Bound to the publisher's name (for [`connected_ports`]); sends nothing.
    _name: UnixDatagram,
    destinations: Vec<Destination>,
    frame: Box<T>,
}

impl<T: Payload> core::fmt::Debug for SocketPublisher<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SocketPublisher")
            .field("destinations", &self.destinations.len())
            .field("header", self.frame.header())
            .finish()
    }
}

impl<T: Payload> SocketPublisher<T> {
    /// Binds a publisher name on `service` and makes one sending socket
    /// per subscriber name. A send buffer too small for two whole frames
    /// (`net.core.wmem_max` below the frame size) is one warning.
    pub(crate) fn create(service: &str) -> Result<Self, PortError> {
        let name = bind_first_free(service, Role::Publisher)?;
        let mut destinations = Vec::with_capacity(Role::Subscriber.count());
        let mut smallest_buffer = usize::MAX;
        for index in 0..Role::Subscriber.count() {
            let socket = UnixDatagram::unbound()
                .and_then(|socket| socket.set_nonblocking(true).map(|()| socket))
                .map_err(|error| PortError::Socket {
                    service: service.to_owned(),
                    reason: format!("cannot create a sending socket: {error}"),
                })?;
            smallest_buffer = smallest_buffer.min(set_send_buffer(
                &socket,
                SEND_BUFFER_FRAMES * size_of::<T>(),
            ));
            destinations.push(Destination {
                address: port_address(service, Role::Subscriber, index)?,
                socket,
            });
        }
        if smallest_buffer < 2 * size_of::<T>() {
            tracing::warn!(
                "{service}: the kernel grants a send buffer of {smallest_buffer} bytes per \
                 subscriber, less than two {}-byte frames; raise net.core.wmem_max",
                size_of::<T>()
            );
        }
        Ok(Self {
            _name: name,
            destinations,
            frame: zeroed_frame(),
        })
    }

    /// The frame the next [`SocketPublisher::send`] sends.
    pub(crate) fn frame_mut(&mut self) -> &mut T {
        &mut self.frame
    }

    /// Sends the frame's used bytes to every bound subscriber. A name
    /// nobody binds is passed over; a subscriber that cannot take the
    /// frame (its queue full, or any other refusal) misses it and sees a
    /// sequence gap. An error only when no subscriber got the frame and
    /// one refused it for another reason than a full queue (the raw
    /// errno). Allocation-free.
    pub(crate) fn send(&self) -> Result<(), PublishError> {
        let bytes = &frame_bytes(&*self.frame)[..self.frame.wire_len().min(size_of::<T>())];
        let mut delivered = false;
        let mut refusal = None;
        for destination in &self.destinations {
            match destination.socket.send_to_addr(bytes, &destination.address) {
                Ok(_) => delivered = true,
                Err(error) => match error.kind() {
                    io::ErrorKind::ConnectionRefused
                    | io::ErrorKind::NotFound
                    | io::ErrorKind::WouldBlock => {}
                    _ => refusal = refusal.or(error.raw_os_error()),
                },
            }
        }
        match refusal {
            Some(errno) if !delivered => Err(PublishError::Socket(errno)),
            _ => Ok(()),
        }
    }
}

/// A received frame in one of a subscriber's buffers; the buffer returns
/// to the subscriber when this is dropped.
pub(crate) struct PooledFrame<T: Payload> {
    frame: Option<Box<T>>,
    free: Arc<ArrayQueue<Box<T>>>,
}

impl<T: Payload> core::ops::Deref for PooledFrame<T> {
    type Target = T;

    fn deref(&self) -> &T {
        // Only `drop` takes the frame out.
        self.frame.as_deref().unwrap_or_else(|| unreachable!())
    }
}

impl<T: Payload> Drop for PooledFrame<T> {
    fn drop(&mut self) {
        if let Some(frame) = self.frame.take() {
            // The queue holds every buffer the subscriber made: never full.
            let _ = self.free.push(frame);
        }
    }
}

impl<T: Payload> core::fmt::Debug for PooledFrame<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PooledFrame")
            .field("header", self.header())
            .finish()
    }
}

/// The receiving side of the copying transport.
pub(crate) struct SocketSubscriber<T: Payload> {
    socket: UnixDatagram,
    /// Frames taken off the socket by [`SocketSubscriber::drain`], oldest first.
    queued: RefCell<VecDeque<Box<T>>>,
    free: Arc<ArrayQueue<Box<T>>>,
    /// Every buffer this subscriber made: queued, free or held by the caller.
    buffers: usize,
    rejected: Cell<u64>,
}

impl<T: Payload> core::fmt::Debug for SocketSubscriber<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("SocketSubscriber")
            .field("queued", &self.queued.borrow().len())
            .field("free", &self.free.len())
            .field("rejected", &self.rejected.get())
            .finish()
    }
}

impl<T: Payload> SocketSubscriber<T> {
    /// Binds a subscriber name on `service` and allocates its buffers.
    pub(crate) fn create(service: &str) -> Result<Self, PortError> {
        let socket = bind_first_free(service, Role::Subscriber)?;
        pass_credentials(&socket).map_err(|error| PortError::Socket {
            service: service.to_owned(),
            reason: format!("cannot ask for senders' credentials: {error}"),
        })?;
        let buffers = T::SUBSCRIBER_BUFFER + MAX_BORROWED_FRAMES;
        let free = Arc::new(ArrayQueue::new(buffers));
        for _ in 0..buffers {
            let _ = free.push(zeroed_frame::<T>());
        }
        Ok(Self {
            socket,
            queued: RefCell::new(VecDeque::with_capacity(T::SUBSCRIBER_BUFFER)),
            free,
            buffers,
            rejected: Cell::new(0),
        })
    }

    /// The socket's descriptor: readable while a frame waits in the kernel.
    pub(crate) fn raw_fd(&self) -> i32 {
        self.socket.as_raw_fd()
    }

    /// Reads one datagram into `frame`: true when it holds a whole frame.
    /// Datagrams of the wrong length or layout version, and datagrams of
    /// another user (any local process can send to an abstract name), are
    /// counted and skipped, so that they never stop the caller.
    fn read_into(&self, frame: &mut T) -> Result<bool, ReceiveFrameError> {
        loop {
            match self.recv_datagram(frame_bytes_mut(frame)) {
                // A datagram shorter than the frame's counts leaves them at
                // an older frame's values, which then claim more bytes.
                Ok(Datagram {
                    length,
                    sender_trusted: true,
                }) if length == frame.wire_len().min(size_of::<T>())
                    && frame.header().layout_version == T::LAYOUT_VERSION =>
                {
                    return Ok(true)
                }
                Ok(_) => self.rejected.set(self.rejected.get() + 1),
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => return Ok(false),
                Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                Err(error) => return Err(ReceiveFrameError::Socket(errno_of(&error))),
            }
        }
    }

    /// Reads one datagram into `buffer`, with its sender's credentials
    /// (which the kernel attaches, `SO_PASSCRED`). Allocation-free.
    fn recv_datagram(&self, buffer: &mut [u8]) -> io::Result<Datagram> {
        let mut control = CredentialsBuffer([0; CREDENTIALS_BUFFER_BYTES]);
        let mut iov = libc::iovec {
            iov_base: buffer.as_mut_ptr().cast(),
            iov_len: buffer.len(),
        };
        // SAFETY: all-zero is a valid msghdr (null pointers, zero lengths).
        let mut message: libc::msghdr = unsafe { core::mem::zeroed() };
        message.msg_iov = &mut iov;
        message.msg_iovlen = 1;
        message.msg_control = control.0.as_mut_ptr().cast();
        message.msg_controllen = CREDENTIALS_BUFFER_BYTES as _;
        // SAFETY: a valid socket; the message points at a writable buffer
        // and a control buffer of the lengths given, alive for the call.
        let length = unsafe {
            libc::recvmsg(
                self.socket.as_raw_fd(),
                &mut message,
                libc::MSG_TRUNC | libc::MSG_DONTWAIT,
            )
        };
        let length = usize::try_from(length).map_err(|_| io::Error::last_os_error())?;
        Ok(Datagram {
            length,
            sender_trusted: sender_uid(&message).is_some_and(trusted_sender),
        })
    }

    /// The oldest frame, after moving the socket's frames into the queue
    /// (so that, as on shared memory, at most
    /// [`Payload::SUBSCRIBER_BUFFER`] frames wait and older ones are
    /// dropped). `None` when there is none;
    /// [`ReceiveFrameError::Receive`] with `ExceedsMaxBorrows` when the
    /// caller already holds [`MAX_BORROWED_FRAMES`] (iceoryx2's default
    /// limit on shared memory too).
    pub(crate) fn take(&self) -> Result<Option<PooledFrame<T>>, ReceiveFrameError> {
        self.drain()?;
        let mut queued = self.queued.borrow_mut();
        let held = self.buffers.saturating_sub(self.free.len() + queued.len());
        if held >= MAX_BORROWED_FRAMES {
            return Err(ReceiveFrameError::Receive(
                iceoryx2::port::ReceiveError::ExceedsMaxBorrows,
            ));
        }
        Ok(queued.pop_front().map(|frame| self.pooled(frame)))
    }

    fn pooled(&self, frame: Box<T>) -> PooledFrame<T> {
        PooledFrame {
            frame: Some(frame),
            free: Arc::clone(&self.free),
        }
    }

    /// Moves every frame waiting on the socket into the queue, dropping
    /// the oldest queued one when the queue is full (as shared memory's
    /// safe overflow does), so that the socket stops being readable and a
    /// WaitSet does not wake again for the same frames. Allocation-free.
    pub(crate) fn drain(&self) -> Result<(), ReceiveFrameError> {
        let mut queued = self.queued.borrow_mut();
        loop {
            let buffer = match self.free.pop() {
                Some(buffer) => buffer,
                // Every spare buffer is queued: the oldest frame makes
                // room, but only for a datagram that is there.
                None if !queued.is_empty() && self.poll(Duration::ZERO)? => {
                    match queued.pop_front() {
                        Some(oldest) => oldest,
                        None => return Ok(()),
                    }
                }
                // Nothing waits, or the caller holds every buffer (then
                // the rest stays in the kernel).
                None => return Ok(()),
            };
            let mut frame = buffer;
            let read = self.read_into(&mut frame);
            if !matches!(read, Ok(true)) {
                let _ = self.free.push(frame);
                return read.map(|_| ());
            }
            if queued.len() == T::SUBSCRIBER_BUFFER {
                if let Some(oldest) = queued.pop_front() {
                    let _ = self.free.push(oldest);
                }
            }
            queued.push_back(frame);
        }
    }

    /// Whether a frame is queued or waits on the socket. Allocation-free.
    pub(crate) fn has_frames(&self) -> Result<bool, ReceiveFrameError> {
        if !self.queued.borrow().is_empty() {
            return Ok(true);
        }
        self.poll(Duration::ZERO)
    }

    /// Waits up to `timeout` for a frame; false on timeout or a signal.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        if !self.queued.borrow().is_empty() {
            return Ok(true);
        }
        self.poll(timeout)
    }

    fn poll(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        let mut fds = [libc::pollfd {
            fd: self.socket.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        }];
        let timeout = libc::timespec {
            tv_sec: libc::time_t::try_from(timeout.as_secs()).unwrap_or(libc::time_t::MAX),
            tv_nsec: timeout.subsec_nanos() as libc::c_long,
        };
        // SAFETY: one valid pollfd, a valid timespec and no signal mask.
        let ready = unsafe { libc::ppoll(fds.as_mut_ptr(), 1, &timeout, core::ptr::null()) };
        if ready >= 0 {
            return Ok(ready > 0);
        }
        let error = io::Error::last_os_error();
        match error.kind() {
            io::ErrorKind::Interrupted => Ok(false),
            _ => Err(ReceiveFrameError::Socket(errno_of(&error))),
        }
    }

    /// Datagrams skipped: not a whole frame of this build, or sent by
    /// another user.
    pub(crate) fn datagrams_rejected(&self) -> u64 {
        self.rejected.get()
    }
}

/// One datagram as [`SocketSubscriber::recv_datagram`] read it.
#[derive(Debug, Clone, Copy)]
struct Datagram {
    /// Its whole length, also when it was longer than the buffer (and so
    /// cut short).
    length: usize,
    /// It came from a process of this user, or of root.
    sender_trusted: bool,
}

/// Room for one `SCM_CREDENTIALS` control message (`CMSG_SPACE` of a
/// `ucred`, 32 bytes on 64-bit Linux), with margin.
const CREDENTIALS_BUFFER_BYTES: usize = 64;

/// A control-message buffer aligned as `cmsghdr` requires.
#[repr(C, align(8))]
struct CredentialsBuffer([u8; CREDENTIALS_BUFFER_BYTES]);

/// The sender's user id from the message's `SCM_CREDENTIALS`, if it has one.
fn sender_uid(message: &libc::msghdr) -> Option<libc::uid_t> {
    // SAFETY: `message` was filled by recvmsg; the CMSG macros walk its
    // control buffer within `msg_controllen`.
    unsafe {
        let mut header = libc::CMSG_FIRSTHDR(message);
        while !header.is_null() {
            if (*header).cmsg_level == libc::SOL_SOCKET
                && (*header).cmsg_type == libc::SCM_CREDENTIALS
                && (*header).cmsg_len as usize
                    >= libc::CMSG_LEN(size_of::<libc::ucred>() as u32) as usize
            {
                let credentials: libc::ucred =
                    core::ptr::read_unaligned(libc::CMSG_DATA(header).cast());
                return Some(credentials.uid);
            }
            header = libc::CMSG_NXTHDR(message, header);
        }
    }
    None
}

/// Whether a datagram of user `uid` is taken: this process's own user, or
/// root (who can write the shared memory of the other transport as well).
fn trusted_sender(uid: libc::uid_t) -> bool {
    // SAFETY: getuid cannot fail.
    uid == 0 || uid == unsafe { libc::getuid() }
}

/// Asks the kernel to attach every sender's credentials to the datagrams
/// `socket` receives.
fn pass_credentials(socket: &UnixDatagram) -> io::Result<()> {
    let on: libc::c_int = 1;
    // SAFETY: a valid socket and an int option of its size.
    let result = unsafe {
        libc::setsockopt(
            socket.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_PASSCRED,
            (&on as *const libc::c_int).cast(),
            size_of::<libc::c_int>() as libc::socklen_t,
        )
    };
    if result == 0 {
        Ok(())
    } else {
        Err(io::Error::last_os_error())
    }
}

/// The errno of an OS error (`EIO` for one without).
fn errno_of(error: &io::Error) -> i32 {
    error.raw_os_error().unwrap_or(libc::EIO)
}
