//! The IMU reader process (`dimrad-imu-reader`): reads the IMU, runs the
//! inclination filter and gait-phase detector of `dimrad-dimensioning` on
//! every sample, and publishes [`dimrad_ipc::payload::ImuSample`]s at the
//! IMU rate (docs/sensors.md).
//!
//! Sources: `serial` (a WitMotion WT901, [`dimrad_core::wt901`]; a device
//! that disappears is reopened with backoff), `csv` (a recording's
//! `imu.csv`, paced at its own times or as fast as possible), `sim` (the
//! IMU stream of the simulation of `[sim]`, the same approach the radar
//! reader's `sim` source simulates, paced at the IMU rate; the default;
//! only in a build with the cargo feature `sim`, on by default).

pub mod cli;

use std::io::{ErrorKind, Read};
use std::path::PathBuf;
use std::time::{Duration, Instant};

use alloc_counter::allocations_on_this_thread;
use dimrad_core::imu::ImuSample as CoreSample;
use dimrad_core::wt901::{Wt901Decoder, Wt901Mount};
use dimrad_dimensioning::inclination::{GaitPhase, InclinationFilter};
use dimrad_ipc::flow::WorkerProgress;
use dimrad_ipc::payload::{ImuSample, ImuStreamStats, SourceKind, GAIT_STANCE, GAIT_SWING};
use dimrad_ipc::port::{FramePublisher, PortError, PublishError};
use dimrad_ipc::trace::{monotonic_ns, sensor_time_ns, Stage};
use dimrad_ipc::{Ipc, IpcOpenError, IpcSettings};
use dimrad_runtime::runtime::{Backoff, Pacer, Shutdown};
#[cfg(feature = "sim")]
use dimrad_sim::live::{LiveSimError, LiveSimSettings};
use serde::Serialize;
use thiserror::Error;

/// The iceoryx2 node name of the reader.
pub const NODE_NAME: &str = "dimrad-imu-reader";
/// Samples published before the steady state begins.
pub const WARMUP_SAMPLES: u64 = 2;
/// How long one wait for the device may block (bounds shutdown latency).
const POLL_INTERVAL: Duration = Duration::from_millis(20);

pub use dimrad_settings::imu_reader::{ImuReaderSettings, ImuSourceChoice, MountChoice};

/// Why the reader stopped with an error.
#[derive(Debug, Error)]
pub enum ImuReaderError {
    /// The iceoryx2 node could not be created.
    #[error(transparent)]
    Ipc(#[from] IpcOpenError),
    /// The IMU service could not be opened.
    #[error(transparent)]
    Port(#[from] PortError),
    /// The csv replay was asked for without a file.
    #[error("source csv needs a file ([imu_reader] csv or --csv)")]
    NoCsv,
    /// The csv could not be opened.
    #[error("{}: {source}", path.display())]
    OpenCsv {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// An unpaced csv replay could not follow the worker's events.
    #[error("following the DSP worker's stair events: {0}")]
    Progress(#[from] dimrad_ipc::port::ReceiveFrameError),
    /// The simulation of `[sim]` could not be set up.
    #[cfg(feature = "sim")]
    #[error("[sim]: {0}")]
    Sim(#[from] LiveSimError),
    /// The simulator was asked for in a build without it.
    #[error(
        "[imu_reader] source = \"sim\": this dimrad-imu-reader was built without its \
         simulator (cargo feature `sim`; build it with `--features sim`), use source serial \
         or csv"
    )]
    SimNotBuilt,
}

/// Counters of one run, printed as one JSON line when the reader stops.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct ImuRunSummary {
    /// Samples published.
    pub samples_published: u64,
    /// Samples that could not be published.
    pub publish_errors: u64,
    /// Device reconnections.
    pub reconnects: u64,
    /// Bytes read from the serial port.
    pub bytes_in: u64,
    /// Bytes skipped while resynchronising.
    pub skipped_bytes: u64,
    /// Packets with a wrong checksum.
    pub checksum_errors: u64,
    /// Allocations on the per-sample path after warm-up, iceoryx2's loan
    /// allocation excluded (counted apart).
    pub steady_state_allocations: u64,
    /// iceoryx2 0.10's per-loan allocations in the same span.
    pub iceoryx2_loan_allocations: u64,
    /// Unpaced csv: waits for the worker that gave up after the stall
    /// timeout (samples published then may be lost, and are counted by the
    /// worker).
    pub backpressure_stalls: u64,
    /// The csv's bad data that ended its stream (file, line, field), if
    /// any: the reader then exits with
    /// [`dimrad_runtime::runtime::STREAM_ENDED_EXIT_CODE`].
    pub csv_error: Option<String>,
}

impl ImuRunSummary {
    /// How the run ended for the supervisor: its stream ended on bad data
    /// (a damaged csv, already reported), or it finished.
    pub fn service_end(&self) -> dimrad_runtime::runtime::ServiceEnd {
        match self.csv_error {
            Some(_) => dimrad_runtime::runtime::ServiceEnd::StreamEnded,
            None => dimrad_runtime::runtime::ServiceEnd::Finished,
        }
    }
}

/// Everything [`run`] needs besides the settings.
#[derive(Debug)]
pub struct ImuRunOptions {
    /// iceoryx2 configuration and service prefix.
    pub ipc: IpcSettings,
    /// Raised by SIGINT/SIGTERM.
    pub shutdown: Shutdown,
    /// Stop after this many samples (0: until shut down or the csv or a
    /// non-looping simulation ends).
    pub max_samples: u64,
    /// Sensor-clock time (ns) of a csv's or simulation's t = 0; `None`: now.
    /// A simulation publishes sample t when CLOCK_MONOTONIC reaches it.
    pub clock_origin_ns: Option<u64>,
}

/// The per-sample path: filter, fill the payload in place, publish.
struct SamplePath {
    publisher: FramePublisher<ImuSample>,
    filter: InclinationFilter,
    summary: ImuRunSummary,
    allocations_at: u64,
    published_at: u64,
}

impl SamplePath {
    fn begin(&mut self) {
        self.allocations_at = allocations_on_this_thread();
        self.published_at = self.summary.samples_published;
    }

    fn end(&mut self) {
        if self.published_at < WARMUP_SAMPLES {
            return;
        }
        let allocations = allocations_on_this_thread() - self.allocations_at;
        let loans = ((self.summary.samples_published - self.published_at)
            * self.publisher.allocations_per_publish())
        .min(allocations);
        self.summary.iceoryx2_loan_allocations += loans;
        self.summary.steady_state_allocations += allocations - loans;
    }

    /// Publishes one sample taken at `t_ns` on the sensor clock (`t_s` on
    /// the filter's clock).
    fn publish(
        &mut self,
        sample: &CoreSample,
        angle_rad: [f32; 3],
        t_ns: u64,
        source: SourceKind,
        stats: ImuStreamStats,
    ) {
        let acquired_ns = monotonic_ns();
        let estimate = self.filter.update(sample);
        let index = self.summary.samples_published;
        let result = self.publisher.publish(|out| {
            out.header.source = source as u32;
            out.header.frame_index = index;
            out.header.t_ns = t_ns;
            out.header
                .trace
                .stamp(Stage::AcquisitionComplete, acquired_ns);
            out.accel_mps2 = sample.accel_mps2;
            out.gyro_radps = sample.gyro_radps;
            out.angle_rad = angle_rad;
            out.gamma_rad = estimate.gamma_rad;
            out.gamma_rate_radps = estimate.rate_radps;
            out.gait_phase = match estimate.phase {
                GaitPhase::Stance => GAIT_STANCE,
                GaitPhase::Swing => GAIT_SWING,
            };
            out.stats = stats;
        });
        match result {
            Ok(_) => self.summary.samples_published += 1,
            Err(PublishError::Notify(error)) => {
                self.summary.samples_published += 1;
                tracing::warn!("sample sent, but the wake-up event failed: {error}");
            }
            Err(error) => {
                self.summary.publish_errors += 1;
                tracing::error!("sample dropped: {error}");
            }
        }
    }
}

fn should_stop(options: &ImuRunOptions, path: &SamplePath) -> bool {
    options.shutdown.is_requested()
        || (options.max_samples > 0 && path.summary.samples_published >= options.max_samples)
}

/// Runs the reader until shutdown, the sample limit, or the end of a csv.
pub fn run(
    settings: &ImuReaderSettings,
    options: &ImuRunOptions,
) -> Result<ImuRunSummary, ImuReaderError> {
    let ipc = Ipc::open_exclusive(&options.ipc, NODE_NAME)?;
    let mut path = SamplePath {
        publisher: ipc.publisher::<ImuSample>(Stage::ReaderPublish)?,
        filter: InclinationFilter::new(settings.filter),
        summary: ImuRunSummary::default(),
        allocations_at: 0,
        published_at: 0,
    };
    match settings.source {
        ImuSourceChoice::Serial => run_serial(settings, options, &mut path),
        ImuSourceChoice::Csv => run_csv(&ipc, settings, options, &mut path)?,
        #[cfg(feature = "sim")]
        ImuSourceChoice::Sim => run_sim(&settings.sim, options, &mut path)?,
        #[cfg(not(feature = "sim"))]
        ImuSourceChoice::Sim => return Err(ImuReaderError::SimNotBuilt),
    }
    Ok(path.summary)
}

fn run_serial(settings: &ImuReaderSettings, options: &ImuRunOptions, path: &mut SamplePath) {
    let mount = match settings.mount {
        MountChoice::XForwardZUp => Wt901Mount::XForwardZUp,
        MountChoice::XForwardZDown => Wt901Mount::XForwardZDown,
    };
    let mut decoder = Wt901Decoder::new(mount);
    let mut backoff = Backoff::new(
        Duration::from_millis(settings.initial_backoff_ms),
        Duration::from_millis(settings.max_backoff_ms),
    );
    let origin_ns = monotonic_ns();
    let mut opened_before = false;
    let mut buf = [0u8; 1024];
    while !should_stop(options, path) {
        let mut port = match serialport::new(settings.port.to_string_lossy(), settings.baud)
            .timeout(POLL_INTERVAL)
            .open_native()
        {
            Ok(port) => port,
            Err(error) => {
                let delay = backoff.next_delay();
                tracing::warn!(
                    "IMU {} not reachable ({error}); retrying in {delay:?}",
                    settings.port.display()
                );
                if !options.shutdown.sleep(delay) {
                    return;
                }
                continue;
            }
        };
        if opened_before {
            path.summary.reconnects += 1;
        }
        opened_before = true;
        backoff.reset();
        decoder.reset();
        tracing::info!("reading the WT901 on {}", settings.port.display());
        let timeout = Duration::from_millis(settings.data_timeout_ms);
        // The device is lost when no *valid* reading came for the timeout:
        // bytes that never decode (a wrong baud rate, a broken module) are
        // no better than silence.
        let mut last_reading = Instant::now();
        let mut stats_at_last_reading = decoder.stats();
        let lost = loop {
            if should_stop(options, path) {
                break None;
            }
            path.begin();
            if last_reading.elapsed() > timeout {
                path.end();
                break Some(no_valid_packets(
                    settings.data_timeout_ms,
                    stats_at_last_reading,
                    decoder.stats(),
                ));
            }
            match dimrad_runtime::runtime::wait_readable(&port, POLL_INTERVAL) {
                Ok(true) => {}
                Ok(false) => {
                    path.end();
                    continue;
                }
                Err(error) => break Some(error),
            }
            let read = match port.read(&mut buf) {
                Ok(0) => break Some(ErrorKind::UnexpectedEof.into()),
                Ok(n) => n,
                Err(error)
                    if matches!(error.kind(), ErrorKind::TimedOut | ErrorKind::Interrupted) =>
                {
                    path.end();
                    continue;
                }
                Err(error) => break Some(error),
            };
            let stats = decoder.stats();
            let reconnects = path.summary.reconnects;
            decoder.push(&buf[..read], |reading| {
                let t_ns = monotonic_ns();
                let sample = CoreSample {
                    t_s: (t_ns - origin_ns) as f64 * 1e-9,
                    accel_mps2: reading.accel_mps2,
                    gyro_radps: reading.gyro_radps,
                };
                let stats = ImuStreamStats {
                    bytes_in: stats.bytes_in,
                    skipped_bytes: stats.skipped_bytes,
                    checksum_errors: stats.checksum_errors,
                    reconnects,
                };
                path.publish(&sample, reading.angle_rad, t_ns, SourceKind::Device, stats);
            });
            let stats = decoder.stats();
            if stats.readings > stats_at_last_reading.readings {
                last_reading = Instant::now();
                stats_at_last_reading = stats;
            }
            path.summary.bytes_in = stats.bytes_in;
            path.summary.skipped_bytes = stats.skipped_bytes;
            path.summary.checksum_errors = stats.checksum_errors;
            path.end();
        };
        let Some(error) = lost else { return };
        let delay = backoff.next_delay();
        tracing::error!(
            "IMU {} lost ({error}); reopening in {delay:?}",
            settings.port.display()
        );
        drop(port);
        if !options.shutdown.sleep(delay) {
            return;
        }
    }
}

/// Why the IMU counts as lost when no valid reading came for `timeout_ms`:
/// silence, or bytes that never decoded (with their checksum-error share).
fn no_valid_packets(
    timeout_ms: u64,
    before: dimrad_core::wt901::Wt901Stats,
    now: dimrad_core::wt901::Wt901Stats,
) -> std::io::Error {
    let bytes = now.bytes_in - before.bytes_in;
    if bytes == 0 {
        return std::io::Error::new(ErrorKind::TimedOut, format!("no data for {timeout_ms} ms"));
    }
    let bad = now.checksum_errors - before.checksum_errors;
    let good = now.packets - before.packets;
    let share = 100.0 * bad as f64 / (bad + good).max(1) as f64;
    std::io::Error::new(
        ErrorKind::InvalidData,
        format!(
            "no valid reading for {timeout_ms} ms although {bytes} bytes arrived \
             (checksum errors: {share:.0} % of {} packets, {} bytes skipped; wrong baud rate or a broken module?)",
            bad + good,
            now.skipped_bytes - before.skipped_bytes
        ),
    )
}

/// How far (ns) an unpaced csv replay may run ahead of the DSP worker's
/// latest event: 1.5 radar frame periods (the worker runs a frame once the
/// sample of its time arrived), at least 150 ms. At 200 Hz that is 30
/// samples for the shipped 100 ms frames, within the worker's subscriber
/// buffer of 64.
fn unpaced_lead_ns(progress: &WorkerProgress) -> u64 {
    let period_ns = progress.frame_period_ns().unwrap_or(0);
    (period_ns + period_ns / 2).max(150_000_000)
}

/// How long an unpaced csv replay waits for a worker that makes no
/// progress, and how long after its last sample it waits for the worker
/// to go quiet before its publisher (and any unread sample) goes.
const STALL_TIMEOUT: Duration = Duration::from_secs(2);
const QUIET_AT_END: Duration = Duration::from_millis(500);

fn run_csv(
    ipc: &Ipc,
    settings: &ImuReaderSettings,
    options: &ImuRunOptions,
    path: &mut SamplePath,
) -> Result<(), ImuReaderError> {
    if settings.csv.as_os_str().is_empty() {
        return Err(ImuReaderError::NoCsv);
    }
    let file = std::fs::File::open(&settings.csv).map_err(|error| ImuReaderError::OpenCsv {
        path: settings.csv.clone(),
        source: error,
    })?;
    let name = settings.csv.display().to_string();
    let samples = dimrad_recording::imu_csv::read_imu_csv(std::io::BufReader::new(file), &name);
    let origin_ns = options.clock_origin_ns.unwrap_or_else(monotonic_ns);
    // A replay is paced from its start, whatever its clock origin; an
    // unpaced one never runs ahead of the worker (dimrad_ipc::flow).
    let pacer = Pacer::new(monotonic_ns(), settings.pace);
    let mut backpressure = if settings.pace {
        None
    } else {
        Some(WorkerProgress::open(ipc, origin_ns, STALL_TIMEOUT)?)
    };
    for sample in samples {
        if should_stop(options, path) {
            break;
        }
        let sample = match sample {
            Ok(sample) => sample,
            Err(error) => {
                // Bad data ends the stream: reported once, the samples
                // before it stand, and a restart would only meet it again.
                tracing::error!("{error}; the IMU stream ends here");
                path.summary.csv_error = Some(error.to_string());
                break;
            }
        };
        let t_ns = sensor_time_ns(origin_ns, sample.t_s);
        let due = match &mut backpressure {
            Some(progress) => {
                let lead_ns = unpaced_lead_ns(progress);
                let due =
                    progress.wait_until_due(t_ns, lead_ns, &|| options.shutdown.is_requested())?;
                path.summary.backpressure_stalls = progress.stalls();
                due
            }
            None => pacer.wait_until(sample.t_s, &options.shutdown),
        };
        if !due {
            break;
        }
        path.begin();
        path.publish(
            &sample,
            [f32::NAN; 3],
            t_ns,
            SourceKind::Replay,
            ImuStreamStats::default(),
        );
        path.end();
    }
    if let Some(progress) = &mut backpressure {
        progress.wait_until_quiet(QUIET_AT_END, &|| options.shutdown.is_requested())?;
    }
    Ok(())
}

/// The simulation's IMU stream, each sample published when it is due on
/// CLOCK_MONOTONIC (the clock origin plus its time), like the radar
/// reader's `sim` frames.
#[cfg(feature = "sim")]
fn run_sim(
    settings: &LiveSimSettings,
    options: &ImuRunOptions,
    path: &mut SamplePath,
) -> Result<(), ImuReaderError> {
    let mut live = settings.open()?;
    let origin_ns = options.clock_origin_ns.unwrap_or_else(monotonic_ns);
    let pacer = Pacer::new(origin_ns, settings.pace).at_speed(settings.speed);
    tracing::info!(
        "simulating the IMU at {} Hz, seed {}",
        live.simulation().params().imu.rate_hz,
        settings.seed
    );
    while !should_stop(options, path) {
        path.begin();
        let Some(sample) = live.next_imu_sample() else {
            break;
        };
        if !pacer.wait_until(sample.t_s, &options.shutdown) {
            break;
        }
        path.publish(
            &sample,
            [f32::NAN; 3],
            sensor_time_ns(origin_ns, sample.t_s),
            SourceKind::Sim,
            ImuStreamStats::default(),
        );
        path.end();
    }
    Ok(())
}
