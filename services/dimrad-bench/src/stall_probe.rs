//! The machine's own stalls during a pipeline run, measured the way
//! cyclictest measures a system's latency: one thread per CPU, pinned to it
//! at SCHED_FIFO priority 99 where the system permits, sleeps to an
//! absolute 1 ms timer and records how late each wake-up is. A wake-up
//! [`STALL_THRESHOLD`] or more late is a stall: for that long the CPU did
//! not run the most urgent thread it had (the hypervisor held the vCPU, or
//! the kernel did not preempt). The bench sets each deadline miss beside
//! the stalls that overlapped it (docs/latency.md, "Machine stalls").

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use dimrad_ipc::trace::monotonic_ns;
use dimrad_runtime::realtime::{current_affinity, CpuSet, Policy, RealtimeSettings, Scheduling};
use serde::Serialize;

use dimrad_runtime::latency::LatencyHistogram;

use crate::stats::{InMicroseconds, LatencyStatsUs};
use crate::threads::StoppableThreads;

/// Wake-up interval of the probe threads.
pub const PROBE_INTERVAL: Duration = Duration::from_millis(1);
/// A wake-up at least this late is a stall.
pub const STALL_THRESHOLD: Duration = Duration::from_micros(500);
/// Stalls at least this long are counted apart: the default per-hop budget.
const LONG_STALL: Duration = Duration::from_millis(5);
/// Stalls kept per CPU (16 bytes each); more are counted only.
const STALLS_KEPT: usize = 65_536;
/// The probe threads' priority: the highest, as cyclictest's `-p 99`.
const PROBE_PRIORITY: u8 = 99;

/// A span of CLOCK_MONOTONIC time, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Span {
    /// Start.
    pub start_ns: u64,
    /// End (not before the start).
    pub end_ns: u64,
}

impl Span {
    /// The span of `length_ns` that ends at `end_ns`.
    pub fn ending_at(end_ns: u64, length_ns: u64) -> Self {
        Self {
            start_ns: end_ns.saturating_sub(length_ns),
            end_ns,
        }
    }

    /// Length, ns.
    pub fn length_ns(&self) -> u64 {
        self.end_ns - self.start_ns
    }

    /// How much of this span lies inside `other`, ns.
    pub fn overlap_ns(&self, other: &Span) -> u64 {
        self.end_ns
            .min(other.end_ns)
            .saturating_sub(self.start_ns.max(other.start_ns))
    }
}

/// What one CPU's probe thread saw.
#[derive(Debug, Clone)]
pub struct CpuStalls {
    /// The CPU it was pinned to.
    pub cpu: usize,
    /// The scheduling it ran with (SCHED_FIFO 99, or the bench's own where
    /// that is not permitted).
    pub scheduling: Scheduling,
    /// Whether it was pinned to `cpu` alone.
    pub pinned: bool,
    /// Lateness of every wake-up.
    pub lateness: LatencyHistogram,
    /// The stalls, in time order: from the timer's due time to the wake-up.
    pub stalls: Vec<Span>,
    /// Stalls beyond [`STALLS_KEPT`], counted only.
    pub stalls_not_kept: u64,
}

/// The probe threads, one per CPU the bench may run on, until
/// [`StallProbe::finish`] (or drop) stops them.
#[derive(Debug)]
pub struct StallProbe {
    threads: StoppableThreads<CpuStalls>,
    steal_at_start: Option<Vec<(usize, u64)>>,
}

impl StallProbe {
    /// Starts one probe thread per CPU of the bench's affinity. The threads
    /// are started from the calling thread, which keeps its scheduling:
    /// processes it starts later inherit nothing from them.
    pub fn start() -> std::io::Result<Self> {
        let cpus: Vec<usize> = match current_affinity() {
            Some(set) if !set.is_empty() => set.iter().collect(),
            _ => (0..std::thread::available_parallelism().map_or(1, |n| n.get())).collect(),
        };
        let mut threads = StoppableThreads::with_capacity(cpus.len());
        let steal_at_start = steal_ticks();
        for cpu in cpus {
            threads.spawn(format!("stall-probe-{cpu}"), move |stop| {
                probe_cpu(cpu, stop)
            })?;
        }
        Ok(Self {
            threads,
            steal_at_start,
        })
    }

    /// Stops the threads and collects what they saw.
    pub fn finish(mut self) -> MachineStalls {
        let cpus = self.threads.stop_and_join();
        let steal_ms = match (self.steal_at_start.take(), steal_ticks()) {
            (Some(start), Some(end)) => Some(steal_ms_between(&start, &end)),
            _ => None,
        };
        MachineStalls { cpus, steal_ms }
    }
}

/// The body of one probe thread.
fn probe_cpu(cpu: usize, stop: &AtomicBool) -> CpuStalls {
    let only_this = CpuSet::from_cpus(&[cpu as u64]).unwrap_or_default();
    // Neither refusal is an error: the probe then measures what a thread
    // of the bench's own scheduling sees, and the report says so.
    let report = RealtimeSettings {
        lock_memory: false,
        fifo_priority: PROBE_PRIORITY,
        cpus: only_this,
    }
    .apply();
    let mut seen = CpuStalls {
        cpu,
        scheduling: report.scheduling,
        pinned: report.cpus == only_this,
        lateness: LatencyHistogram::new(),
        stalls: Vec::with_capacity(STALLS_KEPT),
        stalls_not_kept: 0,
    };
    let interval_ns = PROBE_INTERVAL.as_nanos() as u64;
    let threshold_ns = STALL_THRESHOLD.as_nanos() as u64;
    let mut due_ns = monotonic_ns() + interval_ns;
    while !stop.load(Ordering::Relaxed) {
        sleep_until_monotonic(due_ns);
        let woke_ns = monotonic_ns();
        let late_ns = woke_ns.saturating_sub(due_ns);
        seen.lateness.record_ns(late_ns);
        if late_ns >= threshold_ns {
            if seen.stalls.len() < STALLS_KEPT {
                seen.stalls.push(Span {
                    start_ns: due_ns,
                    end_ns: woke_ns,
                });
            } else {
                seen.stalls_not_kept += 1;
            }
        }
        // The next due time after the wake-up: a stall skips the ticks it
        // swallowed instead of firing them back to back.
        due_ns += interval_ns * (late_ns / interval_ns + 1);
    }
    seen
}

/// Sleeps until CLOCK_MONOTONIC reads `due_ns` (returns at once if past).
fn sleep_until_monotonic(due_ns: u64) {
    let due = libc::timespec {
        tv_sec: (due_ns / 1_000_000_000) as libc::time_t,
        tv_nsec: (due_ns % 1_000_000_000) as libc::c_long,
    };
    // An absolute sleep interrupted by a signal (the bench's Ctrl-C
    // handler) is simply taken again: the due time does not move.
    loop {
        // SAFETY: a valid timespec read by the kernel; no remainder is
        // asked for (it is not needed with TIMER_ABSTIME).
        let result = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &due,
                std::ptr::null_mut(),
            )
        };
        if result != libc::EINTR {
            return;
        }
    }
}

/// Each CPU's steal time so far, clock ticks (`/proc/stat`, the 8th value
/// of each `cpuN` line: time the hypervisor ran something else while this
/// guest's vCPU was ready). None where it cannot be read.
fn steal_ticks() -> Option<Vec<(usize, u64)>> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    parse_steal_ticks(&stat)
}

/// The per-CPU steal ticks of a `/proc/stat` text.
fn parse_steal_ticks(stat: &str) -> Option<Vec<(usize, u64)>> {
    let cpus: Vec<(usize, u64)> = stat
        .lines()
        .filter_map(|line| {
            let mut fields = line.split_whitespace();
            let cpu = fields.next()?.strip_prefix("cpu")?.parse().ok()?;
            let steal = fields.nth(7)?.parse().ok()?;
            Some((cpu, steal))
        })
        .collect();
    (!cpus.is_empty()).then_some(cpus)
}

/// Steal time between two readings, summed over the CPUs, ms.
fn steal_ms_between(start: &[(usize, u64)], end: &[(usize, u64)]) -> f64 {
    // SAFETY: sysconf has no preconditions.
    let ticks_per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) }.max(1) as f64;
    let ticks: u64 = end
        .iter()
        .filter_map(|(cpu, at_end)| {
            let at_start = start.iter().find(|(c, _)| c == cpu)?.1;
            Some(at_end.saturating_sub(at_start))
        })
        .sum();
    ticks as f64 * 1e3 / ticks_per_s
}

/// Everything the probe saw during one run.
#[derive(Debug, Clone)]
pub struct MachineStalls {
    /// Per CPU.
    pub cpus: Vec<CpuStalls>,
    /// Steal time over the run, ms, summed over the CPUs (None: not read).
    pub steal_ms: Option<f64>,
}

/// A deadline miss as a span of time: the hop (or the silence) that went
/// over its budget.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MissSpan {
    /// When the late hop ran.
    pub span: Span,
    /// Its budget, ns.
    pub budget_ns: u64,
}

impl MachineStalls {
    /// Whether the machine's stalls explain `miss`: on some CPU the stalls
    /// overlapping the late hop add up to at least its excess over the
    /// budget, so that without them it would have kept its budget. Which
    /// CPU the hop ran on is not known: a stall of either counts.
    pub fn explain(&self, miss: &MissSpan) -> bool {
        let excess_ns = miss.span.length_ns().saturating_sub(miss.budget_ns);
        self.cpus.iter().any(|cpu| {
            let stalled_ns: u64 = cpu
                .stalls
                .iter()
                .map(|stall| stall.overlap_ns(&miss.span))
                .sum();
            stalled_ns > 0 && stalled_ns >= excess_ns
        })
    }

    /// The report of the run: how the probe ran, its wake-up lateness, the
    /// stalls, and how many of `misses` they explain.
    pub fn report(&self, misses: &[MissSpan]) -> MachineStallReport {
        let mut lateness = LatencyHistogram::new();
        for cpu in &self.cpus {
            lateness.merge(&cpu.lateness);
        }
        let long_ns = LONG_STALL.as_nanos() as u64;
        let per_cpu: Vec<CpuStallSummary> = self
            .cpus
            .iter()
            .map(|cpu| CpuStallSummary {
                cpu: cpu.cpu,
                stalls: cpu.stalls.len() as u64 + cpu.stalls_not_kept,
                stalls_over_5_ms: cpu
                    .stalls
                    .iter()
                    .filter(|stall| stall.length_ns() >= long_ns)
                    .count() as u64,
                longest_stall_ms: cpu.stalls.iter().map(Span::length_ns).max().unwrap_or(0) as f64
                    / 1e6,
            })
            .collect();
        let fifo = self
            .cpus
            .iter()
            .all(|cpu| cpu.scheduling.policy == Policy::Fifo && cpu.pinned);
        let probe = if fifo {
            format!(
                "one thread per CPU ({}), pinned, SCHED_FIFO priority {PROBE_PRIORITY}",
                self.cpus.len()
            )
        } else {
            let first = self.cpus.first().map(|cpu| cpu.scheduling);
            format!(
                "one thread per CPU ({}) at {} (SCHED_FIFO {PROBE_PRIORITY} or pinning not \
                 permitted: lateness includes the scheduler's)",
                self.cpus.len(),
                first.map_or_else(|| "-".to_owned(), |s| s.to_string())
            )
        };
        MachineStallReport {
            probe,
            interval_us: PROBE_INTERVAL.as_secs_f64() * 1e6,
            wakeup_lateness: lateness.stats_us(),
            stalls: per_cpu.iter().map(|cpu| cpu.stalls).sum(),
            stalls_over_5_ms: per_cpu.iter().map(|cpu| cpu.stalls_over_5_ms).sum(),
            longest_stall_ms: per_cpu
                .iter()
                .map(|cpu| cpu.longest_stall_ms)
                .fold(0.0, f64::max),
            per_cpu,
            steal_ms: self.steal_ms,
            misses_measured: misses.len() as u64,
            misses_explained_by_stalls: misses.iter().filter(|miss| self.explain(miss)).count()
                as u64,
        }
    }
}

/// The machine's stalls during one run, for the table and the JSON.
#[derive(Debug, Clone, Serialize)]
pub struct MachineStallReport {
    /// How the probe ran.
    pub probe: String,
    /// Wake-up interval of each probe thread, µs.
    pub interval_us: f64,
    /// Lateness of the wake-ups, every CPU together.
    pub wakeup_lateness: LatencyStatsUs,
    /// Wake-ups at least 0.5 ms late.
    pub stalls: u64,
    /// Of those, at least 5 ms (the default per-hop budget).
    pub stalls_over_5_ms: u64,
    /// The longest, ms.
    pub longest_stall_ms: f64,
    /// The stalls of each CPU.
    pub per_cpu: Vec<CpuStallSummary>,
    /// Hypervisor steal time over the run, summed over the CPUs, ms.
    pub steal_ms: Option<f64>,
    /// Over-budget misses and silences during the run.
    pub misses_measured: u64,
    /// Of those, the ones the stalls explain ([`MachineStalls::explain`]).
    pub misses_explained_by_stalls: u64,
}

/// One CPU's stalls during a run.
#[derive(Debug, Clone, Serialize)]
pub struct CpuStallSummary {
    /// The CPU.
    pub cpu: usize,
    /// Wake-ups at least 0.5 ms late.
    pub stalls: u64,
    /// Of those, at least 5 ms.
    pub stalls_over_5_ms: u64,
    /// The longest, ms.
    pub longest_stall_ms: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu_with(stalls: Vec<Span>) -> CpuStalls {
        CpuStalls {
            cpu: 0,
            scheduling: Scheduling::current(),
            pinned: true,
            lateness: LatencyHistogram::new(),
            stalls,
            stalls_not_kept: 0,
        }
    }

    fn span(start_ms: u64, end_ms: u64) -> Span {
        Span {
            start_ns: start_ms * 1_000_000,
            end_ns: end_ms * 1_000_000,
        }
    }

    #[test]
    fn a_miss_is_explained_only_by_stalls_that_cover_its_excess() {
        // A 12 ms hop against a 5 ms budget, from 100 to 112 ms.
        let miss = MissSpan {
            span: span(100, 112),
            budget_ns: 5_000_000,
        };
        let machine = |stalls| MachineStalls {
            cpus: vec![cpu_with(Vec::new()), cpu_with(stalls)],
            steal_ms: None,
        };
        // A 9 ms stall inside it: without the stall, 3 ms.
        assert!(machine(vec![span(101, 110)]).explain(&miss));
        // Two stalls of 4 ms on the same CPU add up to the 7 ms excess.
        assert!(machine(vec![span(100, 104), span(106, 110)]).explain(&miss));
        // 6 ms of stall: the hop would still have taken 6 ms.
        assert!(!machine(vec![span(104, 110)]).explain(&miss));
        // A long stall that ended before the hop began explains nothing.
        assert!(!machine(vec![span(50, 99)]).explain(&miss));
        // Stalls on two CPUs do not add up.
        let split = MachineStalls {
            cpus: vec![
                cpu_with(vec![span(100, 104)]),
                cpu_with(vec![span(106, 110)]),
            ],
            steal_ms: None,
        };
        assert!(!split.explain(&miss));
        // The report counts them.
        let report = machine(vec![span(101, 110), span(200, 201)]).report(&[
            miss,
            MissSpan {
                span: span(300, 310),
                budget_ns: 5_000_000,
            },
        ]);
        assert_eq!(report.misses_measured, 2);
        assert_eq!(report.misses_explained_by_stalls, 1);
        assert_eq!(report.stalls, 2);
        assert_eq!(report.stalls_over_5_ms, 1);
        assert!((report.longest_stall_ms - 9.0).abs() < 1e-9);
    }

    #[test]
    fn steal_time_is_read_per_cpu_and_summed() {
        let start =
            "cpu  10 0 0 0 0 0 0 7 0 0\ncpu0 5 0 0 0 0 0 0 3 0 0\ncpu1 5 0 0 0 0 0 0 4 0 0\n\
                     intr 1 2 3\n";
        let end =
            "cpu  10 0 0 0 0 0 0 20 0 0\ncpu0 5 0 0 0 0 0 0 10 0 0\ncpu1 5 0 0 0 0 0 0 10 0 0\n";
        let start = parse_steal_ticks(start).unwrap();
        assert_eq!(start, vec![(0, 3), (1, 4)]);
        let end = parse_steal_ticks(end).unwrap();
        // SAFETY: sysconf has no preconditions.
        let ticks_per_s = unsafe { libc::sysconf(libc::_SC_CLK_TCK) } as f64;
        let expected_ms = 13.0 * 1e3 / ticks_per_s;
        assert!((steal_ms_between(&start, &end) - expected_ms).abs() < 1e-9);
        assert_eq!(parse_steal_ticks("intr 1 2\n"), None);
    }

    #[test]
    fn the_probe_wakes_about_once_a_millisecond_on_every_cpu_until_finished() {
        let probe = StallProbe::start().unwrap();
        std::thread::sleep(Duration::from_millis(50));
        let machine = probe.finish();
        assert!(!machine.cpus.is_empty());
        for cpu in &machine.cpus {
            // About 50 wake-ups in 50 ms; a stall swallows some.
            let wakeups = cpu.lateness.stats_us().count;
            assert!((1..=60).contains(&wakeups), "CPU {}: {wakeups}", cpu.cpu);
        }
        let report = machine.report(&[]);
        assert_eq!(report.misses_measured, 0);
        assert!(report.wakeup_lateness.count > 0);
    }
}
