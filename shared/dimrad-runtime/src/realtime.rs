//! The real-time set-up every service process makes at start-up, on its
//! per-frame thread, from `[realtime]` and the process's own
//! `[<service>.realtime]` section of `config/dimrad.toml`:
//! `mlockall(MCL_CURRENT | MCL_FUTURE)`, a SCHED_FIFO priority and a CPU
//! affinity.
//!
//! What the system does not permit (no CAP_SYS_NICE and no rtprio limit, a
//! finite RLIMIT_MEMLOCK without CAP_IPC_LOCK, a CPU that is not present) is
//! one warning line naming the process, what failed and why; the process
//! runs on with what it has. Then one line reports what is in force, read
//! back from the kernel. Bad values in the settings are errors naming the
//! section and the key.
//!
//! ```
//! use dimrad_runtime::realtime::{
//!     CpuSet, RealtimeDefaults, RealtimeSection, RealtimeService, RealtimeSettings,
//! };
//!
//! // [realtime] as shipped, and a [dsp_worker.realtime] that pins the worker to CPU 0.
//! let global = RealtimeDefaults::default();
//! let own = RealtimeSection { cpus: Some(CpuSet::from_cpus(&[0])?), ..RealtimeSection::default() };
//! let settings = RealtimeSettings::resolve(RealtimeService::DspWorker, &global, &own)?;
//! assert_eq!(settings.fifo_priority, 0); // keep the scheduling it was started with
//! assert!(settings.lock_memory);
//! assert_eq!(settings.cpus.to_string(), "0");
//!
//! // A priority out of range names its section and key.
//! let bad = RealtimeSection { fifo_priority: Some(120), ..RealtimeSection::default() };
//! let error = RealtimeSettings::resolve(RealtimeService::DspWorker, &global, &bad).unwrap_err();
//! assert_eq!(
//!     error.to_string(),
//!     "dsp_worker.realtime.fifo_priority = 120: expected 1 to 99 (SCHED_FIFO) or 0 (keep the scheduling the process was started with)"
//! );
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Applying them (`RealtimeSettings::apply`) changes the calling thread
//! (and, for the memory lock, the process); threads it starts afterwards
//! inherit the scheduling and the affinity. A thread that must not pass
//! its priority on, because it starts other processes or threads that
//! make their own set-up, applies them with [`Inheritance::NotInherited`]
//! (`SCHED_RESET_ON_FORK`). A process or thread that works in a service's
//! place (the latency bench's reference peers and receiving ends) makes
//! that service's set-up with [`set_up_standing_in`].

use core::fmt;

use serde::Deserialize;
use thiserror::Error;

/// The processes that make a real-time set-up: their binary (the name in
/// their log lines) and their section of `config/dimrad.toml`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RealtimeService {
    /// `dimrad-radar-reader`, `[radar_reader]`.
    RadarReader,
    /// `dimrad-imu-reader`, `[imu_reader]`.
    ImuReader,
    /// `dimrad-dsp-worker`, `[dsp_worker]`.
    DspWorker,
    /// `dimrad-deadline-monitor`, `[deadline_monitor]`.
    DeadlineMonitor,
    /// `dimrad-prosthesis-controller`, `[prosthesis_controller]`.
    ProsthesisController,
    /// `dimrad-bridge`, `[bridge]`: runs at normal priority, so it is not
    /// among [`RealtimeService::ALL`] and its set-up is always
    /// [`RealtimeSettings::NORMAL`].
    Bridge,
}

impl RealtimeService {
    /// Every service with a real-time set-up, in start-up order of a
    /// deployment.
    pub const ALL: [Self; 5] = [
        Self::DeadlineMonitor,
        Self::DspWorker,
        Self::RadarReader,
        Self::ImuReader,
        Self::ProsthesisController,
    ];

    /// The binary's name (also the name in its log lines).
    pub const fn binary(self) -> &'static str {
        match self {
            Self::RadarReader => "dimrad-radar-reader",
            Self::ImuReader => "dimrad-imu-reader",
            Self::DspWorker => "dimrad-dsp-worker",
            Self::DeadlineMonitor => "dimrad-deadline-monitor",
            Self::ProsthesisController => "dimrad-prosthesis-controller",
            Self::Bridge => "dimrad-bridge",
        }
    }

    /// Its section of `config/dimrad.toml`; the overrides are in
    /// `[<section>.realtime]`.
    pub const fn section(self) -> &'static str {
        match self {
            Self::RadarReader => "radar_reader",
            Self::ImuReader => "imu_reader",
            Self::DspWorker => "dsp_worker",
            Self::DeadlineMonitor => "deadline_monitor",
            Self::ProsthesisController => "prosthesis_controller",
            Self::Bridge => "bridge",
        }
    }
}

impl fmt::Display for RealtimeService {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.binary())
    }
}

/// The largest CPU number plus one that a [`CpuSet`] holds (glibc's and
/// musl's `CPU_SETSIZE`).
pub const MAX_CPUS: usize = 1024;

const WORDS: usize = MAX_CPUS / 64;

// A `cpu_set_t` must hold every CPU of a `CpuSet`.
const _: () = assert!(core::mem::size_of::<libc::cpu_set_t>() * 8 >= MAX_CPUS);

/// A set of CPU numbers below [`MAX_CPUS`]; written as a TOML list
/// (`cpus = [2, 3]`) and shown as ranges (`2-3`).
#[derive(Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuSet {
    bits: [u64; WORDS],
}

/// A CPU number a [`CpuSet`] cannot hold.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("CPU {cpu} is out of range (CPU numbers go up to {})", MAX_CPUS - 1)]
pub struct CpuOutOfRange {
    /// The number given.
    pub cpu: u64,
}

impl CpuSet {
    /// The empty set.
    pub const fn new() -> Self {
        Self { bits: [0; WORDS] }
    }

    /// The set of `cpus`.
    pub fn from_cpus(cpus: &[u64]) -> Result<Self, CpuOutOfRange> {
        let mut set = Self::new();
        for &cpu in cpus {
            set.insert(cpu)?;
        }
        Ok(set)
    }

    /// Adds `cpu`.
    pub fn insert(&mut self, cpu: u64) -> Result<(), CpuOutOfRange> {
        let index = usize::try_from(cpu)
            .ok()
            .filter(|&i| i < MAX_CPUS)
            .ok_or(CpuOutOfRange { cpu })?;
        self.bits[index / 64] |= 1 << (index % 64);
        Ok(())
    }

    /// Whether `cpu` is in the set.
    pub fn contains(&self, cpu: usize) -> bool {
        cpu < MAX_CPUS && self.bits[cpu / 64] & (1 << (cpu % 64)) != 0
    }

    /// Whether the set is empty.
    pub fn is_empty(&self) -> bool {
        self.bits.iter().all(|&word| word == 0)
    }

    /// The CPUs in ascending order.
    pub fn iter(&self) -> impl Iterator<Item = usize> + '_ {
        (0..MAX_CPUS).filter(|&cpu| self.contains(cpu))
    }

    /// The CPUs of `self` that are not in `other`.
    pub fn difference(&self, other: &Self) -> Self {
        let mut bits = self.bits;
        for (word, other) in bits.iter_mut().zip(other.bits) {
            *word &= !other;
        }
        Self { bits }
    }

    fn to_libc(self) -> libc::cpu_set_t {
        // SAFETY: cpu_set_t is a plain array of integers; all zeroes is the
        // empty set (what CPU_ZERO writes).
        let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
        for cpu in self.iter() {
            // SAFETY: cpu < MAX_CPUS, which fits the set (asserted above).
            unsafe { libc::CPU_SET(cpu, &mut set) };
        }
        set
    }

    fn from_libc(set: &libc::cpu_set_t) -> Self {
        let mut cpus = Self::new();
        for cpu in 0..MAX_CPUS {
            // SAFETY: cpu < MAX_CPUS, within the set (asserted above).
            if unsafe { libc::CPU_ISSET(cpu, set) } {
                cpus.bits[cpu / 64] |= 1 << (cpu % 64);
            }
        }
        cpus
    }
}

impl fmt::Display for CpuSet {
    /// Ranges as in `/proc/self/status`'s `Cpus_allowed_list`: `0-1,3`;
    /// the empty set is `none`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_empty() {
            return f.write_str("none");
        }
        let mut first = true;
        let mut cpus = self.iter().peekable();
        while let Some(start) = cpus.next() {
            let mut end = start;
            while cpus.peek() == Some(&(end + 1)) {
                end += 1;
                cpus.next();
            }
            if !first {
                f.write_str(",")?;
            }
            first = false;
            if end == start {
                write!(f, "{start}")?;
            } else {
                write!(f, "{start}-{end}")?;
            }
        }
        Ok(())
    }
}

impl fmt::Debug for CpuSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "CpuSet({self})")
    }
}

impl<'de> Deserialize<'de> for CpuSet {
    fn deserialize<D: serde::Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct Cpus;
        impl<'de> serde::de::Visitor<'de> for Cpus {
            type Value = CpuSet;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a list of CPU numbers, e.g. [2, 3]")
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> Result<CpuSet, A::Error> {
                let mut set = CpuSet::new();
                while let Some(cpu) = seq.next_element::<u64>()? {
                    set.insert(cpu)
                        .map_err(|e| serde::de::Error::custom(format!("cpus: {e}")))?;
                }
                Ok(set)
            }
        }
        deserializer.deserialize_seq(Cpus)
    }
}

/// `[realtime]` as written: the defaults of every process, each key
/// optional.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealtimeDefaults {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` at start-up (default true).
    pub lock_memory: Option<bool>,
    /// SCHED_FIFO priority of the per-frame threads, 1 to 99; 0 keeps the
    /// scheduling each process was started with (default 0).
    pub fifo_priority: Option<i64>,
    /// The CPUs the per-frame threads may run on; empty keeps the affinity
    /// each process was started with (default empty).
    pub cpus: Option<CpuSet>,
}

/// A process's `[<service>.realtime]` as written: every key optional; a
/// key set here overrides `[realtime]`'s.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RealtimeSection {
    /// `mlockall(MCL_CURRENT | MCL_FUTURE)` at start-up.
    pub lock_memory: Option<bool>,
    /// SCHED_FIFO priority of the per-frame thread, 1 to 99; 0 keeps the
    /// scheduling the process was started with.
    pub fifo_priority: Option<i64>,
    /// The CPUs the per-frame thread may run on; empty keeps the affinity
    /// the process was started with.
    pub cpus: Option<CpuSet>,
}

/// The real-time set-up of one process, resolved and range-checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RealtimeSettings {
    /// Lock all current and future memory.
    pub lock_memory: bool,
    /// SCHED_FIFO priority 1 to 99; 0 keeps the scheduling as started.
    pub fifo_priority: u8,
    /// CPUs of the per-frame thread; empty keeps the affinity as started.
    pub cpus: CpuSet,
}

/// A real-time setting out of its range.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("{section}.{key} = {value}: expected {reason}")]
pub struct InvalidRealtimeSetting {
    /// The section it came from: `realtime` or `<service>.realtime`.
    pub section: String,
    /// The key.
    pub key: &'static str,
    /// Its value as given.
    pub value: String,
    /// The allowed range.
    pub reason: &'static str,
}

impl RealtimeSettings {
    /// Normal scheduling, no memory lock, the affinity as started: the
    /// set-up of a process that must never compete with the pipeline (the
    /// bridge).
    pub const NORMAL: Self = Self {
        lock_memory: false,
        fifo_priority: 0,
        cpus: CpuSet::new(),
    };

    /// The settings of `service`: its own section's keys first, then
    /// `[realtime]`'s, then the defaults (memory locked, the scheduling and
    /// the affinity as started).
    pub fn resolve(
        service: RealtimeService,
        global: &RealtimeDefaults,
        own: &RealtimeSection,
    ) -> Result<Self, InvalidRealtimeSetting> {
        let (priority, section) = match (own.fifo_priority, global.fifo_priority) {
            (Some(p), _) => (p, format!("{}.realtime", service.section())),
            (None, Some(p)) => (p, "realtime".to_owned()),
            (None, None) => (0, "realtime".to_owned()),
        };
        let fifo_priority = u8::try_from(priority)
            .ok()
            .filter(|p| *p <= 99)
            .ok_or_else(|| InvalidRealtimeSetting {
                section,
                key: "fifo_priority",
                value: priority.to_string(),
                reason:
                    "1 to 99 (SCHED_FIFO) or 0 (keep the scheduling the process was started with)",
            })?;
        Ok(Self {
            lock_memory: own.lock_memory.or(global.lock_memory).unwrap_or(true),
            fifo_priority,
            cpus: own.cpus.or(global.cpus).unwrap_or_default(),
        })
    }

    /// Applies the settings to the calling thread (the memory lock to the
    /// whole process) and reads back what is in force. Never fails: what
    /// the system refuses is in [`RealtimeReport::warnings`]. Call it on
    /// the per-frame thread before its loop starts. Threads and processes
    /// the thread starts afterwards inherit its scheduling and affinity.
    pub fn apply(&self) -> RealtimeReport {
        self.apply_with(Inheritance::Inherited)
    }

    /// As [`RealtimeSettings::apply`], with `inheritance` saying whether
    /// what the thread starts afterwards inherits the set-up.
    pub fn apply_with(&self, inheritance: Inheritance) -> RealtimeReport {
        let mut warnings = Vec::new();
        let memory_locked = if self.lock_memory {
            match lock_memory() {
                Ok(()) => true,
                Err(error) => {
                    warnings.push(RealtimeWarning::MemoryLock(error));
                    false
                }
            }
        } else {
            false
        };
        if self.fifo_priority > 0 {
            if let Err(error) = set_fifo(self.fifo_priority, inheritance) {
                warnings.push(RealtimeWarning::Scheduling(error));
            }
        }
        if !self.cpus.is_empty() {
            let applied = match inheritance {
                Inheritance::Inherited => set_affinity(self.cpus),
                Inheritance::NotInherited => Err(AffinityError::WouldBeInherited {
                    requested: self.cpus,
                }),
            };
            if let Err(error) = applied {
                warnings.push(RealtimeWarning::Affinity(error));
            }
        }
        RealtimeReport {
            memory_locked,
            scheduling: Scheduling::current(),
            cpus: current_affinity().unwrap_or_default(),
            warnings,
        }
    }
}

/// Applies the real-time settings of `service` (resolved and checked with
/// the rest of the settings), logs one warning line per refusal and one
/// info line with what is in force, and returns the report.
pub fn set_up(service: RealtimeService, settings: &RealtimeSettings) -> RealtimeReport {
    let report = settings.apply();
    report.log(&service);
    report
}

/// Whether the threads and processes a thread starts after its real-time
/// set-up inherit it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Inheritance {
    /// They inherit the priority and the affinity (a service's per-frame
    /// thread, which starts nothing that should run otherwise).
    Inherited,
    /// They begin with normal scheduling (`SCHED_FIFO |
    /// SCHED_RESET_ON_FORK`), and the affinity is not set at all, since
    /// no flag keeps it from being inherited: for a thread that starts
    /// processes or threads that make their own set-up (the latency
    /// bench's receiving ends).
    NotInherited,
}

/// The real-time set-up of a process or thread that stands in for
/// `service` without being it (the latency bench's reference peers, which
/// send a stream in the service's place, and its receiving ends):
/// `service`'s settings, applied with `inheritance` and logged as
/// [`set_up`] does, the lines naming `process` and the service.
pub fn set_up_standing_in(
    service: RealtimeService,
    process: &str,
    settings: &RealtimeSettings,
    inheritance: Inheritance,
) -> RealtimeReport {
    let report = settings.apply_with(inheritance);
    report.log(&format_args!("{process} (standing in for {service})"));
    report
}

/// The scheduling policy of a thread.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Policy {
    /// SCHED_OTHER, the normal time-sharing policy.
    Other,
    /// SCHED_FIFO.
    Fifo,
    /// SCHED_RR.
    RoundRobin,
    /// SCHED_BATCH.
    Batch,
    /// SCHED_IDLE.
    Idle,
    /// A policy this code does not name (e.g. SCHED_DEADLINE), or the read
    /// failed (-1).
    Unknown(i32),
}

/// A thread's scheduling: policy and static priority.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Scheduling {
    /// The policy.
    pub policy: Policy,
    /// The static priority (0 for the non-real-time policies).
    pub priority: i32,
}

impl Scheduling {
    /// The calling thread's scheduling.
    pub fn current() -> Self {
        // SAFETY: sched_getscheduler takes no pointer; 0 is the calling thread.
        let raw = unsafe { libc::sched_getscheduler(0) };
        // The reset-on-fork flag is or-ed into the policy when set.
        let raw = if raw < 0 {
            raw
        } else {
            raw & !libc::SCHED_RESET_ON_FORK
        };
        let policy = match raw {
            libc::SCHED_OTHER => Policy::Other,
            libc::SCHED_FIFO => Policy::Fifo,
            libc::SCHED_RR => Policy::RoundRobin,
            libc::SCHED_BATCH => Policy::Batch,
            libc::SCHED_IDLE => Policy::Idle,
            other => Policy::Unknown(other),
        };
        let mut param = libc::sched_param { sched_priority: 0 };
        // SAFETY: one valid sched_param for the kernel to fill.
        let priority = if unsafe { libc::sched_getparam(0, &mut param) } == 0 {
            param.sched_priority
        } else {
            0
        };
        Self { policy, priority }
    }
}

impl fmt::Display for Scheduling {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.policy {
            Policy::Other => f.write_str("SCHED_OTHER"),
            Policy::Fifo => write!(f, "SCHED_FIFO priority {}", self.priority),
            Policy::RoundRobin => write!(f, "SCHED_RR priority {}", self.priority),
            Policy::Batch => f.write_str("SCHED_BATCH"),
            Policy::Idle => f.write_str("SCHED_IDLE"),
            Policy::Unknown(raw) => write!(f, "scheduling policy {raw}"),
        }
    }
}

/// Why the memory was not locked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum MemoryLockError {
    /// RLIMIT_MEMLOCK is finite and the process lacks CAP_IPC_LOCK. Locking
    /// all future memory would then make allocations and new shared-memory
    /// mappings fail once the process outgrows the limit, so it is not
    /// tried.
    #[error(
        "mlockall not applied: RLIMIT_MEMLOCK is {} KiB, not unlimited, and the process lacks CAP_IPC_LOCK (needs LimitMEMLOCK=infinity or `ulimit -l unlimited`)",
        limit_bytes / 1024
    )]
    LimitTooSmall {
        /// The soft limit.
        limit_bytes: u64,
    },
    /// `mlockall` itself failed.
    #[error("mlockall failed: {}", std::io::Error::from_raw_os_error(*errno))]
    Os {
        /// The error number.
        errno: i32,
    },
}

/// Why the SCHED_FIFO priority was not applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum SchedulingError {
    /// EPERM: neither CAP_SYS_NICE nor an RLIMIT_RTPRIO of at least the
    /// priority.
    #[error(
        "SCHED_FIFO priority {priority} not permitted (needs CAP_SYS_NICE or an rtprio limit of at least {priority}; RLIMIT_RTPRIO is {})",
        rtprio_limit.map_or_else(|| "unlimited".to_owned(), |l| l.to_string())
    )]
    NotPermitted {
        /// The priority asked for.
        priority: u8,
        /// The soft RLIMIT_RTPRIO (`None`: unlimited).
        rtprio_limit: Option<u64>,
    },
    /// Another error of `sched_setscheduler`.
    #[error(
        "SCHED_FIFO priority {priority} failed: {}",
        std::io::Error::from_raw_os_error(*errno)
    )]
    Os {
        /// The priority asked for.
        priority: u8,
        /// The error number.
        errno: i32,
    },
}

/// Why the CPU affinity was not (fully) applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum AffinityError {
    /// None of the CPUs is present or allowed to this process (EINVAL).
    #[error("CPU affinity {requested} not applied: no CPU of {requested} is present or allowed")]
    NoneAvailable {
        /// The CPUs asked for.
        requested: CpuSet,
    },
    /// Some of the CPUs are not present or not allowed; the others were
    /// applied.
    #[error(
        "CPU affinity {requested} only partly applied: CPU {missing} is not present or not allowed"
    )]
    SomeUnavailable {
        /// The CPUs asked for.
        requested: CpuSet,
        /// The CPUs asked for that the thread did not get.
        missing: CpuSet,
    },
    /// Another error of `sched_setaffinity`.
    #[error(
        "CPU affinity {requested} failed: {}",
        std::io::Error::from_raw_os_error(*errno)
    )]
    Os {
        /// The CPUs asked for.
        requested: CpuSet,
        /// The error number.
        errno: i32,
    },
    /// Not applied on purpose: the set-up must not be passed on
    /// ([`Inheritance::NotInherited`]), and an affinity always is.
    #[error(
        "CPU affinity {requested} not applied: this thread must not pass its set-up on, and an affinity is always inherited"
    )]
    WouldBeInherited {
        /// The CPUs asked for.
        requested: CpuSet,
    },
}

/// One thing the system refused; the process runs on without it.
// The CPU sets make the affinity variant 256 bytes; a warning is built at
// most once per process, at start-up, so it stays a plain `Copy` value.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum RealtimeWarning {
    /// The memory is not locked.
    #[error(transparent)]
    MemoryLock(MemoryLockError),
    /// The priority is not applied.
    #[error(transparent)]
    Scheduling(SchedulingError),
    /// The affinity is not (fully) applied.
    #[error(transparent)]
    Affinity(AffinityError),
}

/// What [`RealtimeSettings::apply`] left in force, read back from the kernel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RealtimeReport {
    /// Whether `mlockall(MCL_CURRENT | MCL_FUTURE)` succeeded.
    pub memory_locked: bool,
    /// The per-frame thread's scheduling.
    pub scheduling: Scheduling,
    /// The CPUs it may run on.
    pub cpus: CpuSet,
    /// What the system refused, one entry per setting.
    pub warnings: Vec<RealtimeWarning>,
}

impl RealtimeReport {
    /// Logs each warning as one line, `<process>: <what failed and why>;
    /// <what it runs with>`, then what is in force as one info line
    /// (`process`: a service's binary name, or who stands in for it).
    pub fn log(&self, process: &dyn fmt::Display) {
        for warning in &self.warnings {
            let consequence = match warning {
                RealtimeWarning::MemoryLock(_) => "memory not locked".to_owned(),
                RealtimeWarning::Scheduling(_) if self.scheduling.policy == Policy::Other => {
                    "running with normal scheduling".to_owned()
                }
                RealtimeWarning::Scheduling(_) => format!("running with {}", self.scheduling),
                RealtimeWarning::Affinity(_) => format!("running on CPUs {}", self.cpus),
            };
            tracing::warn!("{process}: {warning}; {consequence}");
        }
        tracing::info!("{process}: real-time set-up: {self}");
    }
}

impl fmt::Display for RealtimeReport {
    /// `memory locked, SCHED_FIFO priority 70, CPUs 2`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "memory {}, {}, CPUs {}",
            if self.memory_locked {
                "locked"
            } else {
                "not locked"
            },
            self.scheduling,
            self.cpus
        )
    }
}

fn errno() -> i32 {
    std::io::Error::last_os_error().raw_os_error().unwrap_or(0)
}

/// The soft limit of `resource`; `None` when unlimited.
fn soft_limit(resource: libc::__rlimit_resource_t) -> Option<u64> {
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: one valid rlimit for the kernel to fill.
    if unsafe { libc::getrlimit(resource, &mut limit) } != 0 {
        return Some(0);
    }
    (limit.rlim_cur != libc::RLIM_INFINITY).then_some(limit.rlim_cur)
}

/// Whether the process's effective capabilities (`CapEff` of
/// `/proc/self/status`) include capability number `cap`.
fn has_capability(cap: u32) -> bool {
    let Ok(status) = std::fs::read_to_string("/proc/self/status") else {
        return false;
    };
    status
        .lines()
        .find_map(|line| line.strip_prefix("CapEff:"))
        .and_then(|hex| u64::from_str_radix(hex.trim(), 16).ok())
        .is_some_and(|caps| caps & (1 << cap) != 0)
}

/// CAP_IPC_LOCK's number (linux/capability.h).
const CAP_IPC_LOCK: u32 = 14;

fn lock_memory() -> Result<(), MemoryLockError> {
    if let Some(limit_bytes) = soft_limit(libc::RLIMIT_MEMLOCK) {
        if !has_capability(CAP_IPC_LOCK) {
            return Err(MemoryLockError::LimitTooSmall { limit_bytes });
        }
    }
    // SAFETY: mlockall takes no pointer; it only changes how the process's
    // pages are kept.
    if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
        return Err(MemoryLockError::Os { errno: errno() });
    }
    Ok(())
}

fn set_fifo(priority: u8, inheritance: Inheritance) -> Result<(), SchedulingError> {
    let param = libc::sched_param {
        sched_priority: i32::from(priority),
    };
    let policy = match inheritance {
        Inheritance::Inherited => libc::SCHED_FIFO,
        Inheritance::NotInherited => libc::SCHED_FIFO | libc::SCHED_RESET_ON_FORK,
    };
    // SAFETY: one valid sched_param read by the kernel; 0 is the calling thread.
    if unsafe { libc::sched_setscheduler(0, policy, &param) } == 0 {
        return Ok(());
    }
    match errno() {
        libc::EPERM => Err(SchedulingError::NotPermitted {
            priority,
            rtprio_limit: soft_limit(libc::RLIMIT_RTPRIO),
        }),
        errno => Err(SchedulingError::Os { priority, errno }),
    }
}

// Once at start-up: the size of the error (two CPU sets) does not matter.
#[allow(clippy::result_large_err)]
fn set_affinity(requested: CpuSet) -> Result<(), AffinityError> {
    let set = requested.to_libc();
    // SAFETY: a valid cpu_set_t of the size passed, read by the kernel; 0 is
    // the calling thread.
    let result =
        unsafe { libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set) };
    if result != 0 {
        return Err(match errno() {
            libc::EINVAL => AffinityError::NoneAvailable { requested },
            errno => AffinityError::Os { requested, errno },
        });
    }
    let applied = current_affinity().unwrap_or(requested);
    let missing = requested.difference(&applied);
    if missing.is_empty() {
        Ok(())
    } else {
        Err(AffinityError::SomeUnavailable { requested, missing })
    }
}

/// The CPUs the calling thread may run on.
pub fn current_affinity() -> Option<CpuSet> {
    // SAFETY: as in `CpuSet::to_libc`: all zeroes is the empty set.
    let mut set: libc::cpu_set_t = unsafe { core::mem::zeroed() };
    // SAFETY: a valid cpu_set_t of the size passed, for the kernel to fill.
    let result =
        unsafe { libc::sched_getaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &mut set) };
    (result == 0).then(|| CpuSet::from_libc(&set))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<RealtimeSection, toml::de::Error> {
        toml::from_str(text)
    }

    fn parse_defaults(text: &str) -> Result<RealtimeDefaults, toml::de::Error> {
        toml::from_str(text)
    }

    #[test]
    fn a_service_section_overrides_realtime_key_by_key() {
        let global =
            parse_defaults("lock_memory = false\nfifo_priority = 10\ncpus = [1]\n").unwrap();
        let own = parse("fifo_priority = 42\n").unwrap();
        let settings =
            RealtimeSettings::resolve(RealtimeService::ImuReader, &global, &own).unwrap();
        assert_eq!(
            settings,
            RealtimeSettings {
                lock_memory: false,
                fifo_priority: 42,
                cpus: CpuSet::from_cpus(&[1]).unwrap(),
            }
        );
        // An empty list in the service's own section keeps the affinity
        // although [realtime] names CPUs.
        let own = parse("cpus = []\n").unwrap();
        let settings =
            RealtimeSettings::resolve(RealtimeService::ImuReader, &global, &own).unwrap();
        assert!(settings.cpus.is_empty());
        assert_eq!(settings.fifo_priority, 10);
        assert!(!settings.lock_memory);
    }

    #[test]
    fn without_settings_memory_is_locked_and_the_rest_kept() {
        for service in RealtimeService::ALL {
            let settings = RealtimeSettings::resolve(
                service,
                &RealtimeDefaults::default(),
                &RealtimeSection::default(),
            )
            .unwrap();
            assert_eq!(settings.fifo_priority, 0);
            assert!(settings.lock_memory);
            assert!(settings.cpus.is_empty());
        }
    }

    #[test]
    fn bad_values_name_the_section_and_the_key() {
        let none = RealtimeDefaults::default();
        let global = parse_defaults("fifo_priority = -1\n").unwrap();
        let error = RealtimeSettings::resolve(
            RealtimeService::RadarReader,
            &global,
            &RealtimeSection::default(),
        )
        .unwrap_err();
        assert_eq!(
            error.to_string(),
            "realtime.fifo_priority = -1: expected 1 to 99 (SCHED_FIFO) or 0 (keep the scheduling the process was started with)"
        );
        // The process's own priority is the one checked.
        let own = parse("fifo_priority = 5\n").unwrap();
        let settings = RealtimeSettings::resolve(RealtimeService::RadarReader, &global, &own);
        assert_eq!(settings.unwrap().fifo_priority, 5);
        let own = parse("fifo_priority = 100\n").unwrap();
        let error =
            RealtimeSettings::resolve(RealtimeService::DeadlineMonitor, &none, &own).unwrap_err();
        assert_eq!(error.section, "deadline_monitor.realtime");
        assert_eq!(error.key, "fifo_priority");
        assert_eq!(error.value, "100");

        let unknown = parse("priority = 80\n").unwrap_err().to_string();
        assert!(unknown.contains("unknown field `priority`"), "{unknown}");
        let too_big = parse("cpus = [0, 4096]\n").unwrap_err().to_string();
        assert!(
            too_big.contains("cpus: CPU 4096 is out of range (CPU numbers go up to 1023)"),
            "{too_big}"
        );
        let not_a_list = parse("cpus = 2\n").unwrap_err().to_string();
        assert!(not_a_list.contains("a list of CPU numbers"), "{not_a_list}");
    }

    #[test]
    fn cpu_sets_read_and_print_like_the_kernel_s_lists() {
        let set = CpuSet::from_cpus(&[3, 0, 1, 7, 8, 9, 1023]).unwrap();
        assert_eq!(set.to_string(), "0-1,3,7-9,1023");
        assert_eq!(CpuSet::new().to_string(), "none");
        assert_eq!(
            set.difference(&CpuSet::from_cpus(&[0, 1, 8]).unwrap())
                .to_string(),
            "3,7,9,1023"
        );
        assert_eq!(CpuSet::from_libc(&set.to_libc()), set);
        assert_eq!(
            CpuSet::from_cpus(&[1024]).unwrap_err(),
            CpuOutOfRange { cpu: 1024 }
        );
    }

    #[test]
    fn the_calling_thread_reports_what_is_in_force() {
        // No change asked: nothing refused, the thread's own state reported.
        let settings = RealtimeSettings {
            lock_memory: false,
            fifo_priority: 0,
            cpus: CpuSet::new(),
        };
        let report = std::thread::spawn(move || settings.apply()).join().unwrap();
        assert!(report.warnings.is_empty());
        assert!(!report.memory_locked);
        assert_eq!(Some(report.cpus), current_affinity());
        assert!(report.to_string().starts_with("memory not locked, "));
    }

    #[test]
    fn a_priority_not_inherited_is_not_passed_on_to_threads_started_after_it() {
        let settings = RealtimeSettings {
            lock_memory: false,
            fifo_priority: 10,
            cpus: CpuSet::from_cpus(&[0]).unwrap(),
        };
        let before = current_affinity().unwrap();
        let (report, child, child_cpus) = std::thread::spawn(move || {
            let report = settings.apply_with(Inheritance::NotInherited);
            let child = std::thread::spawn(|| (Scheduling::current(), current_affinity()))
                .join()
                .unwrap();
            (report, child.0, child.1)
        })
        .join()
        .unwrap();
        // The affinity is left alone (it would be passed on), with a warning.
        assert_eq!(report.cpus, before);
        assert_eq!(child_cpus, Some(before));
        let (affinity, others) = report.warnings.split_last().unwrap();
        assert_eq!(
            *affinity,
            RealtimeWarning::Affinity(AffinityError::WouldBeInherited {
                requested: settings.cpus
            })
        );
        assert!(affinity
            .to_string()
            .starts_with("CPU affinity 0 not applied: "));
        match others {
            // Permitted (root, CAP_SYS_NICE or an rtprio limit): the thread
            // runs SCHED_FIFO 10, the thread it started normally.
            [] => {
                assert_eq!(
                    report.scheduling,
                    Scheduling {
                        policy: Policy::Fifo,
                        priority: 10
                    }
                );
                assert_eq!(child.policy, Policy::Other, "{child}");
            }
            // Not permitted: one warning, both run as they were started.
            [RealtimeWarning::Scheduling(SchedulingError::NotPermitted { priority: 10, .. })] => {
                assert_eq!(report.scheduling, child);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_cpu_that_is_not_present_is_a_warning_and_the_affinity_stays() {
        let before = current_affinity().unwrap();
        let settings = RealtimeSettings {
            lock_memory: false,
            fifo_priority: 0,
            cpus: CpuSet::from_cpus(&[1023]).unwrap(),
        };
        // In a thread of its own: the affinity is per thread.
        let report = std::thread::spawn(move || settings.apply()).join().unwrap();
        assert_eq!(
            report.warnings,
            vec![RealtimeWarning::Affinity(AffinityError::NoneAvailable {
                requested: settings.cpus
            })]
        );
        assert_eq!(report.cpus, before);
        assert_eq!(
            report.warnings[0].to_string(),
            "CPU affinity 1023 not applied: no CPU of 1023 is present or allowed"
        );
    }
}
