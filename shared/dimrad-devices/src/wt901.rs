//! A simulated WitMotion WT901 on a pseudo-terminal, streaming its packets
//! at its output rate.

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::pty::PtyDevice;
use crate::Worker;

/// Produces the bytes the module sends for output cycle `n` (from 0):
/// usually its accel, gyro and angle packets
/// ([`dimrad_core::wt901::encode_wt901_packet`]), possibly corrupted.
pub type CycleBytes = Box<dyn FnMut(u64) -> Vec<u8> + Send>;

/// The running module. Dropping it stops it and removes its path.
pub struct Wt901Emulator {
    port: Arc<Mutex<PtyDevice>>,
    cycles: Arc<AtomicU64>,
    silent: Arc<AtomicBool>,
    garbling: Arc<AtomicBool>,
    _worker: Worker,
}

impl std::fmt::Debug for Wt901Emulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Wt901Emulator").finish_non_exhaustive()
    }
}

impl Wt901Emulator {
    /// Starts the module at `path`, sending `cycle_bytes(n)` every `period`
    /// for `cycles` cycles (then it falls silent).
    pub fn start(
        path: &Path,
        period: Duration,
        cycles: u64,
        mut cycle_bytes: CycleBytes,
    ) -> std::io::Result<Self> {
        let port = Arc::new(Mutex::new(PtyDevice::open(path)?));
        let sent = Arc::new(AtomicU64::new(0));
        let silent = Arc::new(AtomicBool::new(false));
        let (shared_port, shared_sent) = (Arc::clone(&port), Arc::clone(&sent));
        let shared_silent = Arc::clone(&silent);
        let garbling = Arc::new(AtomicBool::new(false));
        let shared_garbling = Arc::clone(&garbling);
        let worker = Worker::spawn("wt901-emulator", move |stop| {
            let mut due = Instant::now() + period;
            let mut n = 0;
            while !stop.load(Ordering::Relaxed) && n < cycles {
                let now = Instant::now();
                if now < due {
                    std::thread::sleep((due - now).min(Duration::from_millis(10)));
                    continue;
                }
                due += period;
                if shared_silent.load(Ordering::Relaxed) {
                    continue;
                }
                let mut bytes = cycle_bytes(n);
                if shared_garbling.load(Ordering::Relaxed) {
                    garble(&mut bytes);
                }
                let mut port = shared_port.lock().unwrap_or_else(|p| p.into_inner());
                if port.is_plugged() {
                    let _ = port.write_lossy(&bytes);
                    n += 1;
                    shared_sent.store(n, Ordering::Relaxed);
                }
            }
        });
        Ok(Self {
            port,
            cycles: sent,
            silent,
            garbling,
            _worker: worker,
        })
    }

    /// While `true`, every packet is sent with a wrong checksum (bytes keep
    /// flowing, none decodes: a broken module or a wrong baud rate).
    pub fn set_garbling(&self, garbling: bool) {
        self.garbling.store(garbling, Ordering::Relaxed);
    }

    /// Output cycles sent so far (cycles while unplugged are not sent).
    pub fn cycles_sent(&self) -> u64 {
        self.cycles.load(Ordering::Relaxed)
    }

    /// A stalled module: connected, but sending nothing (`true`) until
    /// `false` again; the stalled cycles are not sent.
    pub fn set_silent(&self, silent: bool) {
        self.silent.store(silent, Ordering::Relaxed);
    }

    /// Pulls the cable.
    pub fn unplug(&self) {
        self.port.lock().unwrap_or_else(|p| p.into_inner()).unplug();
    }

    /// Plugs it back in at the same path.
    pub fn replug(&self) -> std::io::Result<()> {
        self.port.lock().unwrap_or_else(|p| p.into_inner()).replug()
    }
}

/// Breaks the checksum (last byte) of every 11-byte packet of `bytes`.
fn garble(bytes: &mut [u8]) {
    for packet in bytes.chunks_mut(dimrad_core::wt901::WT901_PACKET_BYTES) {
        if let Some(checksum) = packet.last_mut() {
            *checksum ^= 0x5a;
        }
    }
}

/// The packets a WT901 mounted X forward, Z up sends for `sample` (in the
/// sensor frame, conventions §1): an acceleration and an angular-rate
/// packet at the module's full scales (values beyond them saturate).
pub fn encode_sample(sample: &dimrad_core::imu::ImuSample) -> Vec<u8> {
    use dimrad_core::wt901::{
        encode_wt901_packet, Wt901PacketKind, WT901_ACCEL_FULL_SCALE_G, WT901_GYRO_FULL_SCALE_DPS,
    };
    const G_MPS2: f64 = 9.806_65;
    let counts = |value: f64, full_scale: f64| {
        (value / full_scale * 32768.0)
            .round()
            .clamp(-32768.0, 32767.0) as i16
    };
    let accel = sample
        .accel_mps2
        .map(|a| counts(f64::from(a) / G_MPS2, f64::from(WT901_ACCEL_FULL_SCALE_G)));
    let gyro = sample.gyro_radps.map(|w| {
        counts(
            f64::from(w).to_degrees(),
            f64::from(WT901_GYRO_FULL_SCALE_DPS),
        )
    });
    let mut bytes =
        encode_wt901_packet(Wt901PacketKind::Accel, [accel[0], accel[1], accel[2], 0]).to_vec();
    bytes.extend(encode_wt901_packet(
        Wt901PacketKind::Gyro,
        [gyro[0], gyro[1], gyro[2], 0],
    ));
    bytes
}
