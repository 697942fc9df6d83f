//! The bridge hop of `dimrad bench latency --bridge`: a remote subscriber
//! in a process of its own (`dimrad monitor --remote --json
//! --stamp-receive`, on this machine over loopback) reads the bridge's
//! events while the pipeline runs; each event's `EventPublish` →
//! `ConsumerReceive` there is the hop through the bridge and zenoh.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::thread::JoinHandle;

use anyhow::Context;

/// The remote subscriber process and what it has shown so far.
pub struct RemoteProbe {
    child: Child,
    reader: JoinHandle<Vec<f64>>,
}

/// The bridge hop's figures, µs.
#[derive(Debug, Clone)]
pub struct BridgeHop {
    /// Events the remote subscriber received.
    pub events: usize,
    /// Median.
    pub p50_us: f64,
    /// 99th percentile.
    pub p99_us: f64,
    /// Largest.
    pub max_us: f64,
}

impl RemoteProbe {
    /// Starts `dir/dimrad monitor --remote endpoint --json --stamp-receive`
    /// with the settings file `config` (its `[bridge] leg_id`).
    pub fn start(dir: &Path, config: Option<&Path>, endpoint: &str) -> anyhow::Result<Self> {
        let mut command = Command::new(dir.join("dimrad"));
        // It waits for the bridge, which the pipeline's start brings up.
        command.args(["monitor", "--remote", endpoint, "--json", "--stamp-receive"]);
        command.args(["--wait-s", "60"]);
        if let Some(config) = config {
            command.arg("--config").arg(config);
        }
        let mut child = command
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("cannot start the remote subscriber (dimrad monitor --remote)")?;
        let stdout = child
            .stdout
            .take()
            .context("the remote subscriber's output")?;
        let reader = std::thread::spawn(move || {
            BufReader::new(stdout)
                .lines()
                .map_while(Result::ok)
                .filter_map(|line| {
                    let event: serde_json::Value = serde_json::from_str(&line).ok()?;
                    event["latency"]["delivery_us"].as_f64()
                })
                .collect()
        });
        Ok(Self { child, reader })
    }

    /// Stops the subscriber (SIGTERM) and returns the hop's figures.
    pub fn finish(mut self) -> anyhow::Result<BridgeHop> {
        // SAFETY: kill(2) on our own, not yet reaped child.
        unsafe { libc::kill(self.child.id() as libc::pid_t, libc::SIGTERM) };
        self.child
            .wait()
            .context("waiting for the remote subscriber")?;
        let mut hops_us = self
            .reader
            .join()
            .map_err(|_| anyhow::anyhow!("the remote subscriber's reader panicked"))?;
        anyhow::ensure!(
            !hops_us.is_empty(),
            "the remote subscriber received no event through the bridge"
        );
        hops_us.sort_by(f64::total_cmp);
        let rank = |q: f64| {
            hops_us[((q * hops_us.len() as f64).ceil() as usize).clamp(1, hops_us.len()) - 1]
        };
        Ok(BridgeHop {
            events: hops_us.len(),
            p50_us: rank(0.5),
            p99_us: rank(0.99),
            max_us: hops_us[hops_us.len() - 1],
        })
    }
}
