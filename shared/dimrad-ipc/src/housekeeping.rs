//! Cleaning up after processes that died, and finding what a deployment
//! left behind: what a supervisor does after a child crashed and what tests
//! check after a run.
//!
//! ```no_run
//! use dimrad_ipc::housekeeping::{remove_dead_nodes, services_of};
//! use dimrad_ipc::IpcSettings;
//!
//! let settings = IpcSettings::default();
//! let removed = remove_dead_nodes(&settings)?;
//! println!("{removed} dead nodes cleaned; services left: {:?}", services_of(&settings)?);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use iceoryx2::node::{NodeListFailure, NodeState, NodeView};
use iceoryx2::prelude::*;
use iceoryx2::service::ServiceListError;
use thiserror::Error;

use crate::config::{load_config, IpcSettings};
use crate::error::IpcOpenError;

/// Why housekeeping failed.
#[derive(Debug, Error)]
pub enum HousekeepingError {
    /// The iceoryx2 configuration could not be loaded.
    #[error(transparent)]
    Config(#[from] IpcOpenError),
    /// The nodes could not be listed.
    #[error("the iceoryx2 nodes could not be listed: {0}")]
    ListNodes(#[source] NodeListFailure),
    /// The services could not be listed.
    #[error("the iceoryx2 services could not be listed: {0}")]
    ListServices(#[source] ServiceListError),
}

/// Removes the stale resources of every dead node of this iceoryx2
/// configuration (a process killed before it could clean up; its file lock
/// is released once it is reaped). Returns how many nodes were cleaned.
pub fn remove_dead_nodes(settings: &IpcSettings) -> Result<usize, HousekeepingError> {
    let config = load_config(&settings.iceoryx2_config)?;
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&config, |state| {
        if let NodeState::Dead(view) = state {
            dead.push(view);
        }
        CallbackProgression::Continue
    })
    .map_err(HousekeepingError::ListNodes)?;
    let mut removed = 0;
    for view in dead {
        let name = view
            .details()
            .as_ref()
            .map(|details| details.name().to_string())
            .unwrap_or_default();
        match view.try_remove_stale_resources() {
            Ok(()) => {
                removed += 1;
                tracing::info!(node = %name, "removed the stale iceoryx2 resources of a dead node");
            }
            Err(error) => tracing::warn!(node = %name, "stale resources not removed: {error}"),
        }
    }
    Ok(removed)
}

/// The names of the services of this deployment (`{prefix}/...`) that
/// exist now.
pub fn services_of(settings: &IpcSettings) -> Result<Vec<String>, HousekeepingError> {
    let config = load_config(&settings.iceoryx2_config)?;
    let prefix = format!("{}/", settings.service_prefix);
    let mut names = Vec::new();
    ipc::Service::list(&config, |service| {
        let name = service.static_details.name().to_string();
        if name.starts_with(&prefix) {
            names.push(name);
        }
        CallbackProgression::Continue
    })
    .map_err(HousekeepingError::ListServices)?;
    names.sort();
    Ok(names)
}
