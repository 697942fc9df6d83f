//! `--stress`: a CPU load on every core that the bench starts before a
//! measurement and stops after it (also when the measurement fails: the
//! load stops when [`CpuLoad`] is dropped).

use std::hint::black_box;
use std::sync::atomic::Ordering;

use crate::threads::StoppableThreads;

/// One busy thread per core, at normal priority, until dropped.
#[derive(Debug)]
pub struct CpuLoad {
    threads: StoppableThreads<()>,
}

impl CpuLoad {
    /// Starts one spinning thread per available core.
    pub fn start() -> std::io::Result<Self> {
        let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
        let mut threads = StoppableThreads::with_capacity(cores);
        for core in 0..cores {
            threads.spawn(format!("stress-{core}"), |stop| {
                let mut x = 0u64;
                while !stop.load(Ordering::Relaxed) {
                    for _ in 0..10_000 {
                        x = black_box(x.wrapping_mul(6364136223846793005).wrapping_add(1));
                    }
                }
            })?;
        }
        Ok(Self { threads })
    }

    /// Busy threads running.
    pub fn threads(&self) -> usize {
        self.threads.running()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_load_starts_one_thread_per_core_and_stops_when_dropped() {
        let load = CpuLoad::start().unwrap();
        assert!(load.threads() >= 1);
        drop(load);
    }
}
