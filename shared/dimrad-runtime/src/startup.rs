//! The start-up every service `main` shares, between loading its settings
//! and running its body: the real-time set-up of its `[realtime]`
//! sections, the SIGINT/SIGTERM [`Shutdown`] flag, its `[ipc]` settings
//! with the command-line overrides, and at the end its summary as one JSON
//! line.
//!
//! The settings document itself is `dimrad-settings` (which builds on this
//! crate); it gives the start-up what it reads through [`StartupSettings`].

use std::io::Write;

use anyhow::Context;
use serde::Serialize;

use dimrad_ipc::IpcSettings;

use crate::realtime::{set_up, RealtimeService, RealtimeSettings};
use crate::runtime::Shutdown;
use crate::settings::{IpcOverrides, IpcSection};

/// What the start-up reads of a settings document.
pub trait StartupSettings {
    /// Why a service's real-time settings are invalid.
    type Error: std::error::Error + Send + Sync + 'static;

    /// `service`'s real-time set-up, range-checked.
    fn realtime_settings(&self, service: RealtimeService) -> Result<RealtimeSettings, Self::Error>;

    /// The document's `[ipc]` section.
    fn ipc_section(&self) -> &IpcSection;
}

/// Where a service prints its summary line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SummaryStream {
    /// Standard output (the services whose stdout carries nothing else).
    Stdout,
    /// Standard error (a service whose stdout carries its decisions).
    Stderr,
}

/// What a service's body is given by [`ServiceStart::run`].
#[derive(Debug, Clone)]
pub struct Started {
    /// The `[ipc]` settings in force (command line over file over defaults).
    pub ipc: IpcSettings,
    /// Raised by SIGINT or SIGTERM.
    pub shutdown: Shutdown,
}

/// The start-up of one service, as its `main` builds it:
/// `ServiceStart::new(service, &settings, &ipc_overrides).run(body)`.
#[derive(Debug)]
pub struct ServiceStart<'a, D> {
    service: RealtimeService,
    settings: &'a D,
    ipc_overrides: &'a IpcOverrides,
    summary_to: SummaryStream,
}

impl<'a, D: StartupSettings> ServiceStart<'a, D> {
    /// The start-up of `service` with the settings document `settings`
    /// and the command line's `[ipc]` overrides; the summary goes to
    /// stdout.
    pub fn new(service: RealtimeService, settings: &'a D, ipc_overrides: &'a IpcOverrides) -> Self {
        Self {
            service,
            settings,
            ipc_overrides,
            summary_to: SummaryStream::Stdout,
        }
    }

    /// Prints the summary on `stream` instead.
    pub fn summary_to(self, stream: SummaryStream) -> Self {
        Self {
            summary_to: stream,
            ..self
        }
    }

    /// Checks the service's real-time settings, applies them, installs the
    /// [`Shutdown`] flag, resolves `[ipc]` over the overrides, runs `body`,
    /// prints the summary it returns as one JSON line and returns that
    /// summary.
    pub fn run<S: Serialize>(
        self,
        body: impl FnOnce(Started) -> anyhow::Result<S>,
    ) -> anyhow::Result<S> {
        let realtime = self.settings.realtime_settings(self.service)?;
        set_up(self.service, &realtime);
        let started = Started {
            ipc: self.settings.ipc_section().resolve(self.ipc_overrides),
            shutdown: Shutdown::install()?,
        };
        let summary = body(started)?;
        let line = serde_json::to_string(&summary).context("the summary line")?;
        match self.summary_to {
            SummaryStream::Stdout => writeln!(std::io::stdout(), "{line}"),
            SummaryStream::Stderr => writeln!(std::io::stderr(), "{line}"),
        }
        .context("printing the summary line")?;
        Ok(summary)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::realtime::{CpuSet, InvalidRealtimeSetting};

    /// A settings document whose real-time set-up changes nothing, or is
    /// invalid.
    struct Document {
        ipc: IpcSection,
        invalid: bool,
    }

    impl StartupSettings for Document {
        type Error = InvalidRealtimeSetting;

        fn realtime_settings(
            &self,
            service: RealtimeService,
        ) -> Result<RealtimeSettings, InvalidRealtimeSetting> {
            if self.invalid {
                return Err(InvalidRealtimeSetting {
                    section: format!("{service:?}"),
                    key: "fifo_priority",
                    value: "120".to_owned(),
                    reason: "1 to 99",
                });
            }
            Ok(RealtimeSettings {
                lock_memory: false,
                fifo_priority: 0,
                cpus: CpuSet::default(),
            })
        }

        fn ipc_section(&self) -> &IpcSection {
            &self.ipc
        }
    }

    #[test]
    fn the_body_gets_the_ipc_settings_with_the_overrides_and_returns_its_summary() {
        let document = Document {
            ipc: IpcSection {
                service_prefix: Some("from-file".to_owned()),
                ..IpcSection::default()
            },
            invalid: false,
        };
        let overrides = IpcOverrides {
            iceoryx2_config: Some("other.toml".into()),
            ..IpcOverrides::default()
        };
        let summary = ServiceStart::new(RealtimeService::DeadlineMonitor, &document, &overrides)
            .summary_to(SummaryStream::Stderr)
            .run(|started| {
                assert!(!started.shutdown.is_requested());
                Ok((started.ipc.service_prefix, started.ipc.iceoryx2_config))
            })
            .unwrap();
        assert_eq!(summary, ("from-file".to_owned(), "other.toml".into()));
    }

    #[test]
    fn invalid_realtime_settings_stop_the_start_before_the_body() {
        let document = Document {
            ipc: IpcSection::default(),
            invalid: true,
        };
        let error = ServiceStart::new(
            RealtimeService::DspWorker,
            &document,
            &IpcOverrides::default(),
        )
        .run(|_| -> anyhow::Result<()> { panic!("the body ran") })
        .unwrap_err();
        assert!(error.to_string().contains("fifo_priority = 120"), "{error}");
    }

    #[test]
    fn an_error_of_the_body_is_returned_and_no_summary_printed() {
        let document = Document {
            ipc: IpcSection::default(),
            invalid: false,
        };
        let error = ServiceStart::new(
            RealtimeService::ImuReader,
            &document,
            &IpcOverrides::default(),
        )
        .run(|_| -> anyhow::Result<u32> { anyhow::bail!("device lost") })
        .unwrap_err();
        assert_eq!(error.to_string(), "device lost");
    }
}
