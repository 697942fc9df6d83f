//! `[prosthesis_controller]` of `config/dimrad.toml`: the example
//! controller's settings.

use dimrad_runtime::realtime::RealtimeSection;
use serde::Deserialize;

/// `[prosthesis_controller]`.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProsthesisControllerSettings {
    /// `[prosthesis_controller.realtime]`: this process's overrides of
    /// `[realtime]` (`dimrad_runtime::realtime`).
    pub realtime: RealtimeSection,
}
