//! Threads of the bench that run until they are told to stop (the stress
//! load, the stall probe): started one by one, stopped and joined
//! together, also when the measurement fails (on drop).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;

/// A group of threads sharing one stop flag; each returns a `T`.
#[derive(Debug)]
pub struct StoppableThreads<T> {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<T>>,
}

impl<T: Send + 'static> StoppableThreads<T> {
    /// An empty group with room for `capacity` threads.
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::with_capacity(capacity),
        }
    }

    /// Starts a thread named `name` running `body`, which should return
    /// soon after the flag it is given reads true.
    pub fn spawn(
        &mut self,
        name: String,
        body: impl FnOnce(&AtomicBool) -> T + Send + 'static,
    ) -> std::io::Result<()> {
        let stop = Arc::clone(&self.stop);
        let thread = std::thread::Builder::new()
            .name(name)
            .spawn(move || body(&stop))?;
        self.threads.push(thread);
        Ok(())
    }

    /// Threads running.
    pub fn running(&self) -> usize {
        self.threads.len()
    }

    /// Stops every thread and returns what each returned, in start order
    /// (a thread that panicked returns nothing).
    pub fn stop_and_join(&mut self) -> Vec<T> {
        self.stop.store(true, Ordering::Relaxed);
        self.threads
            .drain(..)
            .filter_map(|thread| thread.join().ok())
            .collect()
    }
}

impl<T> Drop for StoppableThreads<T> {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}
