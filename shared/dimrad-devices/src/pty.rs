//! A pseudo-terminal pair that stands in for a USB serial device.

use std::fs::File;
use std::io::{self, Read, Write};
use std::os::fd::{AsFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::time::Duration;

use nix::fcntl::{fcntl, FcntlArg, OFlag};
use nix::poll::{poll, PollFd, PollFlags, PollTimeout};
use nix::pty::openpty;
use nix::sys::termios::{cfmakeraw, tcgetattr, tcsetattr, SetArg};

/// The device side of a pseudo-terminal whose slave is reachable at a
/// fixed path (a symlink to `/dev/pts/N`), as a USB serial adapter is at
/// `/dev/ttyACM0`. [`PtyDevice::unplug`] closes the pair (the reader's reads
/// fail, as when a cable is pulled) and removes the path;
/// [`PtyDevice::replug`] makes a new pair at the same path.
#[derive(Debug)]
pub struct PtyDevice {
    link: PathBuf,
    pair: Option<Pair>,
}

#[derive(Debug)]
struct Pair {
    master: File,
    // Held open so that the master never sees a hang-up while no reader has
    // the device open (a real adapter has no such state either).
    _slave: OwnedFd,
}

impl PtyDevice {
    /// Opens a pair in raw mode and links `link` to its slave.
    pub fn open(link: &Path) -> io::Result<Self> {
        let mut device = Self {
            link: link.to_owned(),
            pair: None,
        };
        device.replug()?;
        Ok(device)
    }

    /// The path a reader opens.
    pub fn path(&self) -> &Path {
        &self.link
    }

    /// Whether the device is plugged in.
    pub fn is_plugged(&self) -> bool {
        self.pair.is_some()
    }

    /// Pulls the cable: the pair closes and the path disappears.
    pub fn unplug(&mut self) {
        self.pair = None;
        let _ = std::fs::remove_file(&self.link);
    }

    /// Plugs a fresh pair in at the same path (a no-op while plugged in).
    pub fn replug(&mut self) -> io::Result<()> {
        if self.pair.is_some() {
            return Ok(());
        }
        let pty = openpty(None, None).map_err(io::Error::from)?;
        let mut termios = tcgetattr(&pty.slave).map_err(io::Error::from)?;
        cfmakeraw(&mut termios);
        tcsetattr(&pty.slave, SetArg::TCSANOW, &termios).map_err(io::Error::from)?;
        let slave_path = nix::unistd::ttyname(&pty.slave).map_err(io::Error::from)?;
        // Non-blocking, so that a reader that stops reading loses bytes (as
        // on a real UART) instead of blocking the device.
        let flags = fcntl(&pty.master, FcntlArg::F_GETFL).map_err(io::Error::from)?;
        let flags = OFlag::from_bits_truncate(flags) | OFlag::O_NONBLOCK;
        fcntl(&pty.master, FcntlArg::F_SETFL(flags)).map_err(io::Error::from)?;
        let _ = std::fs::remove_file(&self.link);
        std::os::unix::fs::symlink(&slave_path, &self.link)?;
        self.pair = Some(Pair {
            master: File::from(pty.master),
            _slave: pty.slave,
        });
        Ok(())
    }

    /// Reads what the reader wrote, waiting at most `timeout`; `Ok(0)` on
    /// timeout or while unplugged.
    pub fn read_timeout(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        let Some(pair) = &mut self.pair else {
            std::thread::sleep(timeout);
            return Ok(0);
        };
        let millis = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
        let mut fds = [PollFd::new(pair.master.as_fd(), PollFlags::POLLIN)];
        if poll(&mut fds, PollTimeout::from(millis)).map_err(io::Error::from)? == 0 {
            return Ok(0);
        }
        match pair.master.read(buf) {
            Err(error) if error.kind() == io::ErrorKind::WouldBlock => Ok(0),
            result => result,
        }
    }

    /// Writes bytes for the reader and returns how many the terminal took:
    /// what does not fit its buffer (a reader that stopped reading), and
    /// everything while unplugged, is lost, as on a real UART.
    pub fn write_lossy(&mut self, mut bytes: &[u8]) -> io::Result<usize> {
        let Some(pair) = &mut self.pair else {
            return Ok(0);
        };
        let mut written = 0;
        while !bytes.is_empty() {
            match pair.master.write(bytes) {
                Ok(n) => {
                    written += n;
                    bytes = &bytes[n..];
                }
                Err(error) if error.kind() == io::ErrorKind::WouldBlock => break,
                Err(error) if error.kind() == io::ErrorKind::Interrupted => {}
                Err(error) => return Err(error),
            }
        }
        Ok(written)
    }
}

impl Drop for PtyDevice {
    fn drop(&mut self) {
        self.unplug();
    }
}
