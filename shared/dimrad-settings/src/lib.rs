//! DimRad's settings document: the whole of `config/dimrad.toml` as one
//! typed [`Settings`], parsed once per process with unknown sections and
//! keys refused at every level, then range-checked before anything starts.
//! Each process uses its own sections; every process validates them all,
//! so that a typo anywhere stops the start-up, naming the file, the line
//! and the key:
//!
//! ```text
//! config/dimrad.toml:63: dimensioning.tracking.window = 1000000000: expected 1 to 10000
//! config/dimrad.toml:8: [dsq]: unknown section `dsq`, expected one of `dsp`, `dimensioning`, …
//! ```
//!
//! Each section's type lives with its stage ([`DspConfig`] in
//! `dimrad-dsp`, [`DimensioningConfig`] in `dimrad-dimensioning`,
//! [`LiveSimSettings`] in `dimrad-sim`, `[ipc]` and `[realtime]` in
//! `dimrad-ipc`); the processes' own sections are the modules below, so
//! that every process binary can check all of them.
//!
//! ```
//! use dimrad_settings::Settings;
//!
//! let settings = Settings::parse("[dsp_worker]\nmount_height_cm = 50.0\n", "x.toml")?;
//! assert_eq!(settings.dsp_worker.mount_height_cm, 50.0);
//! let error = Settings::parse("[dsp]\nangle_fft_size = 3\n", "x.toml").unwrap_err();
//! assert_eq!(error.to_string(),
//!            "x.toml:2: dsp.angle_fft_size = 3: expected a power of two from 2 to 4096");
//! # Ok::<(), dimrad_settings::SettingsError>(())
//! ```

pub mod bridge;
pub mod cli;
pub mod deadline_monitor;
pub mod dsp_worker;
pub mod imu_reader;
mod location;
pub mod prosthesis_controller;
pub mod radar_cfg;
pub mod radar_reader;

use std::path::{Path, PathBuf};

use dimrad_core::settings::InvalidSetting;
use dimrad_dimensioning::inclination::ImuFilterConfig;
use dimrad_dimensioning::pipeline::DimensioningConfig;
use dimrad_dsp::DspConfig;
use dimrad_pipeline::{ImuHistoryConfig, PipelineConfig};
use dimrad_runtime::realtime::{
    RealtimeDefaults, RealtimeSection, RealtimeService, RealtimeSettings,
};
use dimrad_runtime::settings::IpcSection;
use dimrad_sim::live::LiveSimSettings;
use serde::Deserialize;
use thiserror::Error;

use crate::bridge::BridgeSettings;
use crate::deadline_monitor::DeadlineMonitorSettings;
use crate::dsp_worker::DspWorkerSettings;
use crate::imu_reader::ImuReaderSettings;
pub use crate::location::Location;
use crate::prosthesis_controller::ProsthesisControllerSettings;
use crate::radar_reader::RadarReaderSettings;

/// The shipped `config/dimrad.toml`: the settings every process runs on
/// when no `--config` is given and [`DEFAULT_PATH`] does not exist.
pub const DEFAULT_SETTINGS: &str = include_str!("../../../config/dimrad.toml");

/// The settings file read when no `--config` is given, relative to the
/// working directory.
pub const DEFAULT_PATH: &str = "config/dimrad.toml";

/// The whole of `config/dimrad.toml`: every section, each key optional
/// (missing keys take their defaults), unknown sections and keys refused.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// `[dsp]`: the DSP chain.
    pub dsp: DspConfig,
    /// `[dimensioning]`: corner pairs, standards, the staircase estimator and the tracker.
    pub dimensioning: DimensioningConfig,
    /// `[imu_filter]`: the inclination filter and gait-phase detector.
    pub imu_filter: ImuFilterConfig,
    /// `[imu_history]`: the IMU history of the per-frame chain.
    pub imu_history: ImuHistoryConfig,
    /// `[realtime]`: every process's real-time set-up.
    pub realtime: RealtimeDefaults,
    /// `[ipc]`: transport and service names.
    pub ipc: IpcSection,
    /// `[radar_reader]`, with `[sim]` filled in.
    pub radar_reader: RadarReaderSettings,
    /// `[imu_reader]`, with `[imu_filter]` and `[sim]` filled in.
    pub imu_reader: ImuReaderSettings,
    /// `[sim]`: the live simulation of both readers' `sim` sources.
    pub sim: LiveSimSettings,
    /// `[dsp_worker]`.
    pub dsp_worker: DspWorkerSettings,
    /// `[deadline_monitor]`.
    pub deadline_monitor: DeadlineMonitorSettings,
    /// `[prosthesis_controller]`.
    pub prosthesis_controller: ProsthesisControllerSettings,
    /// `[bridge]`: what `dimrad-bridge` republishes on zenoh.
    pub bridge: BridgeSettings,
}

/// Why the settings could not be used.
#[derive(Debug, Error)]
pub enum SettingsError {
    /// The file could not be read (a `--config` that does not exist).
    #[error("{}: cannot read the settings file", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file is no TOML, or a section, key or value is not one of the
    /// document's.
    #[error("{location}: {message}")]
    Parse {
        /// File and line.
        location: Location,
        /// The key and TOML's message.
        message: String,
    },
    /// A value is out of its range.
    #[error("{location}: {setting}")]
    Invalid {
        /// File and line (of the key, when the file sets it).
        location: Location,
        /// The key (dotted from the top of the file), value and range.
        setting: InvalidSetting,
    },
}

impl SettingsError {
    /// The file and line the error is about.
    pub fn location(&self) -> Option<&Location> {
        match self {
            Self::Read { .. } => None,
            Self::Parse { location, .. } | Self::Invalid { location, .. } => Some(location),
        }
    }
}

impl Settings {
    /// Parses and range-checks a whole settings document; `file` names it
    /// in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, SettingsError> {
        let mut settings: Self = toml::from_str(text).map_err(|error| {
            let line = error.span().map(|span| location::line_of(text, span.start));
            SettingsError::Parse {
                location: Location::new(file, line),
                message: location::describe(text, line, error.message().trim()),
            }
        })?;
        settings.radar_reader.sim = settings.sim.clone();
        settings.imu_reader.sim = settings.sim.clone();
        settings.imu_reader.filter = settings.imu_filter;
        settings
            .validate()
            .map_err(|setting| SettingsError::Invalid {
                location: Location::new(file, location::line_of_key(text, &setting.key)),
                setting,
            })?;
        Ok(settings)
    }

    /// Reads, parses and checks the settings file `path`.
    pub fn read(path: &Path) -> Result<Self, SettingsError> {
        let text = std::fs::read_to_string(path).map_err(|error| SettingsError::Read {
            path: path.to_owned(),
            source: error,
        })?;
        Self::parse(&text, &path.display().to_string())
    }

    /// Checks every key of every section; the error names the key from the
    /// top of the file (`dimensioning.tracking.window`).
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        self.pipeline().validate()?;
        self.sim.validate().map_err(|e| e.within("sim"))?;
        self.radar_reader
            .validate()
            .map_err(|e| e.within("radar_reader"))?;
        self.imu_reader
            .validate()
            .map_err(|e| e.within("imu_reader"))?;
        self.dsp_worker
            .validate()
            .map_err(|e| e.within("dsp_worker"))?;
        self.deadline_monitor
            .validate()
            .map_err(|e| e.within("deadline_monitor"))?;
        self.bridge.validate().map_err(|e| e.within("bridge"))?;
        for service in RealtimeService::ALL {
            self.realtime_settings(service)?;
        }
        Ok(())
    }

    /// The per-frame chain's sections.
    pub fn pipeline(&self) -> PipelineConfig {
        PipelineConfig {
            dsp: self.dsp,
            dimensioning: self.dimensioning,
            imu_filter: self.imu_filter,
            imu_history: self.imu_history,
        }
    }

    /// `service`'s own `[<service>.realtime]` (none for the bridge, which
    /// runs at normal priority).
    pub fn realtime_section(&self, service: RealtimeService) -> Option<&RealtimeSection> {
        match service {
            RealtimeService::RadarReader => Some(&self.radar_reader.realtime),
            RealtimeService::ImuReader => Some(&self.imu_reader.realtime),
            RealtimeService::DspWorker => Some(&self.dsp_worker.realtime),
            RealtimeService::DeadlineMonitor => Some(&self.deadline_monitor.realtime),
            RealtimeService::ProsthesisController => Some(&self.prosthesis_controller.realtime),
            RealtimeService::Bridge => None,
        }
    }

    /// `service`'s real-time set-up: its own section over `[realtime]`,
    /// range-checked; [`RealtimeSettings::NORMAL`] for the bridge.
    pub fn realtime_settings(
        &self,
        service: RealtimeService,
    ) -> Result<RealtimeSettings, InvalidSetting> {
        let Some(own) = self.realtime_section(service) else {
            return Ok(RealtimeSettings::NORMAL);
        };
        RealtimeSettings::resolve(service, &self.realtime, own).map_err(|error| {
            InvalidSetting::new(
                &format!("{}.{}", error.section, error.key),
                &error.value,
                error.reason,
            )
        })
    }
}

impl dimrad_runtime::startup::StartupSettings for Settings {
    type Error = InvalidSetting;

    fn realtime_settings(
        &self,
        service: RealtimeService,
    ) -> Result<RealtimeSettings, InvalidSetting> {
        Settings::realtime_settings(self, service)
    }

    fn ipc_section(&self) -> &IpcSection {
        &self.ipc
    }
}

/// Where a process's settings came from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Origin {
    /// A settings file (the `--config` given, or [`DEFAULT_PATH`]).
    File(PathBuf),
    /// No `--config` and no [`DEFAULT_PATH`]: [`DEFAULT_SETTINGS`].
    BuiltIn,
}

/// A process's settings and where they came from.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadedSettings {
    /// The document, checked.
    pub settings: Settings,
    /// Its origin.
    pub origin: Origin,
}

impl LoadedSettings {
    /// The settings of a process: the file `config` when given (a missing
    /// file is an error); without one [`DEFAULT_PATH`] if it exists, else
    /// the built-in [`DEFAULT_SETTINGS`], said in one log line.
    pub fn load(config: Option<&Path>) -> Result<Self, SettingsError> {
        let path = match config {
            Some(path) => path,
            None if Path::new(DEFAULT_PATH).is_file() => Path::new(DEFAULT_PATH),
            None => {
                let settings = Settings::parse(DEFAULT_SETTINGS, "config/dimrad.toml (built in)")?;
                tracing::warn!(
                    "no --config and no {DEFAULT_PATH} in {}: running on the built-in default settings",
                    std::env::current_dir()
                        .map(|dir| dir.display().to_string())
                        .unwrap_or_else(|_| "the working directory".to_owned())
                );
                return Ok(Self {
                    settings,
                    origin: Origin::BuiltIn,
                });
            }
        };
        Ok(Self {
            settings: Settings::read(path)?,
            origin: Origin::File(path.to_owned()),
        })
    }

    /// The settings file, if the settings came from one (to pass on to
    /// the processes a command starts).
    pub fn path(&self) -> Option<&Path> {
        match &self.origin {
            Origin::File(path) => Some(path),
            Origin::BuiltIn => None,
        }
    }
}

#[cfg(test)]
mod tests;
