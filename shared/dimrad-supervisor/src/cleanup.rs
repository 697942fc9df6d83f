//! What a starting system does first: claims its deployment (one system,
//! no service of it running on its own) and removes what crashed processes
//! left in iceoryx2.

use std::time::{Duration, Instant};

use dimrad_ipc::housekeeping::remove_dead_nodes;
use dimrad_ipc::instance::InstanceLock;
use dimrad_ipc::IpcSettings;

/// Before anything opens a service: removes what processes killed earlier
/// (`kill -9`, a crash, a power cut of a supervisor) left in iceoryx2 —
/// their nodes' ports and the services only they held, which may even have
/// another payload type or layout version than this build's — and says so.
pub fn clean_up_after_crashes(ipc: &IpcSettings) -> anyhow::Result<()> {
    let removed = remove_dead_nodes(ipc)?;
    if removed > 0 {
        tracing::warn!(
            removed,
            "start-up: cleaned the iceoryx2 resources that {removed} dead node(s) of earlier \
             processes left behind"
        );
    }
    Ok(())
}

/// How long a service left by a dead process may take to disappear (another
/// process may be cleaning the same dead node, or it died a moment ago).
const STALE_SERVICE_GRACE: Duration = Duration::from_secs(2);

/// Opens with `open`; while it fails (an incompatible service of a dead
/// process that is still being removed), cleans dead nodes again and
/// retries for up to [`STALE_SERVICE_GRACE`], then returns the last error.
pub fn open_after_cleanup<T, E: std::error::Error + Send + Sync + 'static>(
    ipc: &IpcSettings,
    mut open: impl FnMut() -> Result<T, E>,
) -> anyhow::Result<T> {
    let deadline = Instant::now() + STALE_SERVICE_GRACE;
    loop {
        match open() {
            Ok(opened) => return Ok(opened),
            Err(error) if Instant::now() >= deadline => return Err(error.into()),
            Err(error) => {
                tracing::debug!("{error}; cleaning dead nodes and retrying");
                std::thread::sleep(Duration::from_millis(100));
                clean_up_after_crashes(ipc)?;
            }
        }
    }
}

/// The services `dimrad run` starts, by their iceoryx2 node names (each
/// holds its [`InstanceLock`] of that name while it runs).
const SERVICE_NODES: [&str; 4] = [
    deadline_monitor::NODE_NAME,
    dsp_worker::NODE_NAME,
    imu_reader::NODE_NAME,
    radar_reader::NODE_NAME,
];

/// Makes this the one system of its deployment: takes the `dimrad run`
/// lock, and checks that no service of the deployment runs on its own
/// (under systemd, say), before anything is opened or cleaned.
pub fn claim_deployment(ipc: &IpcSettings) -> anyhow::Result<InstanceLock> {
    let system = InstanceLock::acquire(ipc, "dimrad run")?;
    for node in SERVICE_NODES {
        drop(InstanceLock::acquire(ipc, node)?);
    }
    Ok(system)
}
