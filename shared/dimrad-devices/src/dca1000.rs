//! A simulated DCA1000 EVM streaming raw-mode UDP packets to a receiver on
//! this machine, with optional packet loss and reordering.

use std::collections::BTreeSet;
use std::net::{Ipv4Addr, SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use dimrad_core::dca1000::{packetize, PACKET_HEADER_BYTES};
use thiserror::Error;

use crate::Worker;

/// The DCA1000's usual payload per datagram.
pub const DEFAULT_PAYLOAD_BYTES: usize = 1456;

/// What the simulated board sends and how badly.
#[derive(Debug, Clone)]
pub struct Dca1000Options {
    /// Where to send: must be a loopback address (this emulator never sends
    /// anywhere else).
    pub target: SocketAddr,
    /// Bytes of one frame.
    pub frame_bytes: usize,
    /// Time between frames.
    pub frame_period: Duration,
    /// Payload bytes per datagram.
    pub payload_bytes: usize,
    /// Sequence numbers (from 1) that are never sent.
    pub drop_sequences: BTreeSet<u32>,
    /// Sequence numbers whose packet is sent after the next one.
    pub swap_after_sequences: BTreeSet<u32>,
}

/// Why the emulator did not start.
#[derive(Debug, Error)]
pub enum Dca1000StartError {
    /// The target is not on the loopback interface.
    #[error("target {0} is not a loopback address; the emulator sends only to this machine")]
    NotLoopback(SocketAddr),
    /// The stream does not hold whole frames of the given size.
    #[error("the stream is {stream} bytes, not a whole number of {frame}-byte frames")]
    PartialFrame {
        /// Stream length.
        stream: usize,
        /// Frame length.
        frame: usize,
    },
    /// The socket could not be opened.
    #[error("the emulator's UDP socket could not be opened: {0}")]
    Socket(#[from] std::io::Error),
}

/// The running board. Dropping it stops the stream.
#[derive(Debug)]
pub struct Dca1000Emulator {
    packets_sent: Arc<AtomicU64>,
    frames_sent: Arc<AtomicU64>,
    cable_pulled: Arc<AtomicBool>,
    _worker: Worker,
}

impl Dca1000Emulator {
    /// Starts streaming `stream` (frames back to back, `adc_data.bin`
    /// format), one frame per period, each frame's packets in a burst.
    pub fn start(stream: Vec<u8>, options: Dca1000Options) -> Result<Self, Dca1000StartError> {
        if !options.target.ip().is_loopback() {
            return Err(Dca1000StartError::NotLoopback(options.target));
        }
        if options.frame_bytes == 0 || !stream.len().is_multiple_of(options.frame_bytes) {
            return Err(Dca1000StartError::PartialFrame {
                stream: stream.len(),
                frame: options.frame_bytes,
            });
        }
        let socket = UdpSocket::bind((Ipv4Addr::LOCALHOST, 0))?;
        let packets_sent = Arc::new(AtomicU64::new(0));
        let frames_sent = Arc::new(AtomicU64::new(0));
        let cable_pulled = Arc::new(AtomicBool::new(false));
        let (packets, frames) = (Arc::clone(&packets_sent), Arc::clone(&frames_sent));
        let pulled = Arc::clone(&cable_pulled);
        let worker = Worker::spawn("dca1000-emulator", move |stop| {
            let mut datagram = vec![0u8; PACKET_HEADER_BYTES + options.payload_bytes];
            let mut held: Option<Vec<u8>> = None;
            let send = |bytes: &[u8]| {
                // The board keeps streaming; the cable loses it.
                if pulled.load(Ordering::Relaxed) {
                    return;
                }
                if socket.send_to(bytes, options.target).is_ok() {
                    packets.fetch_add(1, Ordering::Relaxed);
                }
            };
            let mut due = Instant::now();
            let mut packets_of_frames = packetize(&stream, options.payload_bytes, 1, 0).peekable();
            let mut frame_end = options.frame_bytes as u64;
            while !stop.load(Ordering::Relaxed) && packets_of_frames.peek().is_some() {
                let now = Instant::now();
                if now < due {
                    std::thread::sleep((due - now).min(Duration::from_millis(10)));
                    continue;
                }
                due += options.frame_period;
                // Every packet that starts within this frame.
                while let Some(packet) = packets_of_frames.next_if(|p| p.byte_count < frame_end) {
                    if options.drop_sequences.contains(&packet.sequence) {
                        continue;
                    }
                    let bytes = packet.write_datagram(&mut datagram);
                    if options.swap_after_sequences.contains(&packet.sequence) {
                        held = Some(bytes.to_vec());
                        continue;
                    }
                    send(bytes);
                    if let Some(late) = held.take() {
                        send(&late);
                    }
                }
                if let Some(late) = held.take() {
                    send(&late);
                }
                frame_end += options.frame_bytes as u64;
                frames.fetch_add(1, Ordering::Relaxed);
            }
        });
        Ok(Self {
            packets_sent,
            frames_sent,
            cable_pulled,
            _worker: worker,
        })
    }

    /// Pulls (`true`) or plugs back (`false`) the Ethernet cable: the board
    /// streams on, its packets meanwhile are lost (the byte counts of the
    /// packets after the gap continue the stream).
    pub fn set_cable_pulled(&self, pulled: bool) {
        self.cable_pulled.store(pulled, Ordering::Relaxed);
    }

    /// Datagrams sent so far.
    pub fn packets_sent(&self) -> u64 {
        self.packets_sent.load(Ordering::Relaxed)
    }

    /// Frames whose packets have all been sent (or dropped).
    pub fn frames_sent(&self) -> u64 {
        self.frames_sent.load(Ordering::Relaxed)
    }
}
