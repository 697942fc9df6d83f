//! A simulated IWR1642 running the mmWave SDK demo: its CLI port answers
//! like the demo, and after `sensorStart` its data port streams TLV frames,
//! paced as the UART's baud rate would.

use std::path::Path;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use crate::pty::PtyDevice;
use crate::Worker;

/// The demo's prompt.
pub const PROMPT: &str = "mmwDemo:/>";

/// Produces the data-port bytes of the frame with device frame number `n`
/// (counted from 1 after each `sensorStart`): usually one encoded TLV frame,
/// possibly with garbage around it.
pub type FrameBytes = Box<dyn FnMut(u32) -> Vec<u8> + Send>;

/// How the CLI port answers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum CliReplies {
    /// As the demo: echo, `Done` (or `Error -1`), prompt, at once.
    Prompt,
    /// Never answers (a device that hangs).
    Silent,
    /// Answers every line with bytes that are no CLI text (a wrong baud
    /// rate, a broken link).
    Garbled,
    /// Answers as the demo, and after the line starting with this word
    /// prints one more `Done` (an answer that came too late for an earlier
    /// line, or for the reader before a restart).
    StrayDoneAfter(String),
}

/// How the simulated device behaves.
pub struct Iwr1642Options {
    /// Answer `Error -1` to the first command line starting with this word
    /// (a line the firmware rejects); `None` accepts every line.
    pub reject_command: Option<String>,
    /// How the CLI port answers.
    pub replies: CliReplies,
    /// Time between frames.
    pub frame_period: Duration,
    /// Baud rate of the data port, for pacing (the demo's is 921600).
    pub data_baud: u32,
    /// The frames to stream: caller-made test frames, or the simulator's
    /// point clouds ([`crate::iwr1642_sim::SimulatedPointClouds::into_frame_bytes`]).
    pub frames: FrameBytes,
}

impl std::fmt::Debug for Iwr1642Options {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Iwr1642Options")
            .field("reject_command", &self.reject_command)
            .field("replies", &self.replies)
            .field("frame_period", &self.frame_period)
            .field("data_baud", &self.data_baud)
            .finish_non_exhaustive()
    }
}

#[derive(Debug, Default)]
struct Log {
    commands: Vec<String>,
    sensor_starts: u32,
    frames_sent: u32,
}

struct Device {
    cli: PtyDevice,
    data: PtyDevice,
    options: Iwr1642Options,
    log: Log,
    line: Vec<u8>,
    streaming: Option<(u32, Instant)>,
}

/// The running device: two pseudo-terminals at `dir/cli` and `dir/data`.
/// Dropping it stops the device and removes both paths.
pub struct Iwr1642Emulator {
    device: Arc<Mutex<Device>>,
    worker: Worker,
}

impl std::fmt::Debug for Iwr1642Emulator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Iwr1642Emulator").finish_non_exhaustive()
    }
}

impl Iwr1642Emulator {
    /// Starts the device with its ports at `cli_path` and `data_path`.
    pub fn start(
        cli_path: &Path,
        data_path: &Path,
        options: Iwr1642Options,
    ) -> std::io::Result<Self> {
        let mut cli = PtyDevice::open(cli_path)?;
        let data = PtyDevice::open(data_path)?;
        cli.write_lossy(PROMPT.as_bytes())?;
        let device = Arc::new(Mutex::new(Device {
            cli,
            data,
            options,
            log: Log::default(),
            line: Vec::new(),
            streaming: None,
        }));
        let shared = Arc::clone(&device);
        let worker = Worker::spawn("iwr1642-emulator", move |stop| {
            while !stop.load(Ordering::Relaxed) {
                if step(&shared).is_err() {
                    // An I/O error of the emulator itself: keep serving, the
                    // test sees the effect on the reader.
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
        });
        Ok(Self { device, worker })
    }

    fn lock(&self) -> MutexGuard<'_, Device> {
        self.device
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    /// Every CLI line received so far, in order.
    pub fn commands(&self) -> Vec<String> {
        self.lock().log.commands.clone()
    }

    /// How often `sensorStart` was received.
    pub fn sensor_starts(&self) -> u32 {
        self.lock().log.sensor_starts
    }

    /// Frames written to the data port so far.
    pub fn frames_sent(&self) -> u32 {
        self.lock().log.frames_sent
    }

    /// Writes `bytes` to the data port now (e.g. a frame of an earlier
    /// stream still in the port's buffers when a reader opens it).
    pub fn inject_data(&self, bytes: &[u8]) -> std::io::Result<()> {
        self.lock().data.write_lossy(bytes).map(drop)
    }

    /// Pulls the USB cable: both ports close and their paths disappear; the
    /// device forgets its configuration, as a power cycle does.
    pub fn unplug(&self) {
        let mut device = self.lock();
        device.cli.unplug();
        device.data.unplug();
        device.streaming = None;
        device.line.clear();
    }

    /// Plugs the cable back in: new ports at the same paths.
    pub fn replug(&self) -> std::io::Result<()> {
        let mut device = self.lock();
        device.cli.replug()?;
        device.data.replug()?;
        device.cli.write_lossy(PROMPT.as_bytes())?;
        Ok(())
    }

    /// Stops the device (also done on drop).
    pub fn stop(mut self) {
        self.worker.stop();
    }
}

/// One turn of the device: answer CLI lines, then send a due frame.
fn step(shared: &Mutex<Device>) -> std::io::Result<()> {
    let mut buf = [0u8; 256];
    let mut device = shared
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    let read = device
        .cli
        .read_timeout(&mut buf, Duration::from_millis(2))?;
    for &byte in &buf[..read] {
        if byte == b'\n' || byte == b'\r' {
            let line = String::from_utf8_lossy(&device.line).trim().to_owned();
            device.line.clear();
            if !line.is_empty() {
                answer(&mut device, &line)?;
            }
        } else {
            device.line.push(byte);
        }
    }
    let Some((frame_number, due)) = device.streaming else {
        return Ok(());
    };
    if Instant::now() < due {
        return Ok(());
    }
    let bytes = (device.options.frames)(frame_number);
    let period = device.options.frame_period;
    device.streaming = Some((frame_number + 1, due + period));
    device.log.frames_sent += 1;
    let byte_time = Duration::from_secs_f64(10.0 / f64::from(device.options.data_baud));
    drop(device);
    // Paced as the UART would carry it: 10 bit times per byte (8N1), in
    // chunks, without holding the lock so the CLI stays responsive.
    for chunk in bytes.chunks(64) {
        let mut device = shared
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if device.streaming.is_none() {
            break;
        }
        device.data.write_lossy(chunk)?;
        drop(device);
        std::thread::sleep(byte_time * chunk.len() as u32);
    }
    Ok(())
}

fn answer(device: &mut Device, line: &str) -> std::io::Result<()> {
    device.log.commands.push(line.to_owned());
    let stray_done = match &device.options.replies {
        CliReplies::Silent => return Ok(()),
        CliReplies::Garbled => {
            // What a CLI at the wrong baud rate prints: no text, no echo.
            device
                .cli
                .write_lossy(&[0xf8, 0x80, 0x1e, 0xfe, 0x00, 0x9c, b'\r', b'\n'])?;
            return Ok(());
        }
        CliReplies::Prompt => false,
        CliReplies::StrayDoneAfter(word) => line.split_whitespace().next() == Some(word.as_str()),
    };
    let command = line.split_whitespace().next().unwrap_or("");
    let rejected = device
        .options
        .reject_command
        .as_deref()
        .is_some_and(|rejected| rejected == command);
    let reply = if rejected {
        "Error -1"
    } else {
        match command {
            "sensorStart" => {
                device.log.sensor_starts += 1;
                device.streaming = Some((1, Instant::now() + device.options.frame_period));
            }
            "sensorStop" => device.streaming = None,
            _ => {}
        }
        "Done"
    };
    // The demo echoes the line, answers, and prompts again.
    let mut text = format!("{line}\r\n{reply}\r\n{PROMPT}");
    if stray_done {
        text.push_str(&format!("Done\r\n{PROMPT}"));
    }
    device.cli.write_lossy(text.as_bytes())?;
    Ok(())
}
