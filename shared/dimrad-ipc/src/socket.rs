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

use crate::error::{PortError, PublishError, ReceiveFrameError, SocketSetupError};
use crate::payload::Payload;
use crate::pool::{free_frames, zeroed_frame, FreeFrames, PooledFrame};
use crate::transport::{fill_loan, Held, ReceivePort, SendPort, MAX_PUBLISHERS, MAX_SUBSCRIBERS};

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

/// A [`PortError::Socket`] of `service`.
fn setup_error(service: &str, source: SocketSetupError) -> PortError {
    PortError::Socket {
        service: service.to_owned(),
        source,
    }
}

/// A [`SocketSetupError::Os`] of `service`: `action` failed.
fn os_error<'a>(service: &'a str, action: &'static str) -> impl Fn(io::Error) -> PortError + 'a {
    move |source| setup_error(service, SocketSetupError::Os { action, source })
}

/// The abstract name of port `index` of `role` on `service`.
fn port_address(service: &str, role: Role, index: usize) -> Result<SocketAddr, PortError> {
    let name = format!("dimrad/{service}/{}{index}", role.letter());
    if name.len() > MAX_NAME_BYTES {
        return Err(setup_error(
            service,
            SocketSetupError::NameTooLong {
                name,
                max_bytes: MAX_NAME_BYTES,
            },
        ));
    }
    SocketAddr::from_abstract_name(name.as_bytes())
        .map_err(|source| setup_error(service, SocketSetupError::BadName { name, source }))
}

/// Binds the first free port name of `role`, non-blocking.
fn bind_first_free(service: &str, role: Role) -> Result<UnixDatagram, PortError> {
    for index in 0..role.count() {
        match UnixDatagram::bind_addr(&port_address(service, role, index)?) {
            Ok(socket) => {
                socket
                    .set_nonblocking(true)
                    .map_err(os_error(service, "make a socket non-blocking"))?;
                return Ok(socket);
            }
            Err(error) if error.kind() == io::ErrorKind::AddrInUse => continue,
            Err(error) => return Err(os_error(service, "bind a socket")(error)),
        }
    }
    Err(setup_error(
        service,
        SocketSetupError::AllConnected {
            role: role.plural(),
            count: role.count(),
        },
    ))
}

/// How many port names of `role` are bound now.
fn bound_ports(service: &str, role: Role) -> Result<usize, PortError> {
    let probe = UnixDatagram::unbound().map_err(os_error(service, "create a probe socket"))?;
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
                .map_err(os_error(service, "create a sending socket"))?;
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

    /// Sends the frame's used bytes to every bound subscriber. A name
    /// nobody binds is passed over; a subscriber that cannot take the
    /// frame (its queue full, or any other refusal) misses it and sees a
    /// sequence gap. An error only when no subscriber got the frame and
    /// one refused it for another reason than a full queue (the raw
    /// errno). Allocation-free.
    fn send(&self) -> Result<(), PublishError> {
        let bytes = &bytemuck::bytes_of(&*self.frame)[..self.frame.wire_len().min(size_of::<T>())];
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

impl<T: Payload> SendPort<T> for SocketPublisher<T> {
    fn send_with(&mut self, write: &mut dyn FnMut(&mut T)) -> Result<(), PublishError> {
        fill_loan(&mut *self.frame);
        write(&mut self.frame);
        self.send()
    }

    fn allocations_per_send(&self) -> u64 {
        0
    }
}

/// The receiving side of the copying transport.
pub(crate) struct SocketSubscriber<T: Payload> {
    socket: UnixDatagram,
    /// Frames taken off the socket by [`SocketSubscriber::drain`], oldest first.
    queued: RefCell<VecDeque<Box<T>>>,
    free: FreeFrames<T>,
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
        pass_credentials(&socket).map_err(os_error(service, "ask for senders' credentials"))?;
        let buffers = T::SUBSCRIBER_BUFFER + MAX_BORROWED_FRAMES;
        Ok(Self {
            socket,
            queued: RefCell::new(VecDeque::with_capacity(T::SUBSCRIBER_BUFFER)),
            free: free_frames(buffers),
            buffers,
            rejected: Cell::new(0),
        })
    }

    /// Reads one datagram into `frame`: true when it holds a whole frame.
    /// Datagrams of the wrong length or layout version, and datagrams of
    /// another user (any local process can send to an abstract name), are
    /// counted and skipped, so that they never stop the caller.
    fn read_into(&self, frame: &mut T) -> Result<bool, ReceiveFrameError> {
        loop {
            match self.recv_datagram(bytemuck::bytes_of_mut(frame)) {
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
    fn take(&self) -> Result<Option<PooledFrame<T>>, ReceiveFrameError> {
        self.drain()?;
        let mut queued = self.queued.borrow_mut();
        let held = self.buffers.saturating_sub(self.free.len() + queued.len());
        if held >= MAX_BORROWED_FRAMES {
            return Err(ReceiveFrameError::Receive(
                iceoryx2::port::ReceiveError::ExceedsMaxBorrows,
            ));
        }
        Ok(queued
            .pop_front()
            .map(|frame| PooledFrame::new(frame, &self.free)))
    }

    /// Moves every frame waiting on the socket into the queue, dropping
    /// the oldest queued one when the queue is full (as shared memory's
    /// safe overflow does), so that the socket stops being readable and a
    /// WaitSet does not wake again for the same frames. Allocation-free.
    fn drain(&self) -> Result<(), ReceiveFrameError> {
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
}

impl<T: Payload> ReceivePort<T> for SocketSubscriber<T> {
    /// The oldest frame ([`SocketSubscriber::take`]).
    fn receive(&self) -> Result<Option<Held<T>>, ReceiveFrameError> {
        Ok(self.take()?.map(Held::Pooled))
    }

    /// Whether a frame is queued or waits on the socket.
    fn has_frames(&self) -> Result<bool, ReceiveFrameError> {
        if !self.queued.borrow().is_empty() {
            return Ok(true);
        }
        self.poll(Duration::ZERO)
    }

    /// Waits up to `timeout` for a frame; false on timeout or a signal.
    fn wait(&self, timeout: Duration) -> Result<bool, ReceiveFrameError> {
        if !self.queued.borrow().is_empty() {
            return Ok(true);
        }
        self.poll(timeout)
    }

    /// Moves the frames off the socket into the queue ([`SocketSubscriber::drain`]).
    fn clear_wakeups(&self) -> Result<(), ReceiveFrameError> {
        self.drain()
    }

    /// The socket's descriptor: readable while a frame waits in the kernel.
    fn wake_fd(&self) -> i32 {
        self.socket.as_raw_fd()
    }

    /// Datagrams skipped: not a whole frame of this build, or sent by
    /// another user.
    fn datagrams_rejected(&self) -> u64 {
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
