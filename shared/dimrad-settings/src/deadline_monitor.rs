//! `[deadline_monitor]` of `config/dimrad.toml`: the latency budgets per
//! gait phase (derived from the gait timing in docs/running.md, "Budgets")
//! and the report interval, validated at start-up.

use core::time::Duration;

use dimrad_core::settings::{check_positive, check_range, InvalidSetting};
use dimrad_ipc::events::HOP_COUNT;
use dimrad_runtime::realtime::RealtimeSection;
use serde::Deserialize;

/// The budgets of one gait phase, ms: one per hop of the trace, and end to
/// end (acquisition complete → consumer receive).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PhaseBudget {
    /// Acquisition complete → reader publish.
    pub reader_ms: f64,
    /// Reader publish → worker receive (one iceoryx2 hop).
    pub transport_ms: f64,
    /// Worker receive → DSP done (includes the wait for the IMU sample of
    /// the frame's time).
    pub dsp_ms: f64,
    /// DSP done → event publish.
    pub publish_ms: f64,
    /// Event publish → consumer receive (one iceoryx2 hop).
    pub delivery_ms: f64,
    /// The whole chain.
    pub end_to_end_ms: f64,
}

impl PhaseBudget {
    /// The stance budget: half the 90 ms delay that amputee users tolerate
    /// after a gait event, end to end.
    pub const STANCE: Self = Self {
        reader_ms: 5.0,
        transport_ms: 5.0,
        dsp_ms: 25.0,
        publish_ms: 2.0,
        delivery_ms: 5.0,
        end_to_end_ms: 45.0,
    };

    /// The swing budget: swing frames carry little (the stairs leave the
    /// zero-Doppler bin); the event must still arrive within 90 ms, before
    /// the next frame is due (100 ms).
    pub const SWING: Self = Self {
        reader_ms: 10.0,
        transport_ms: 10.0,
        dsp_ms: 50.0,
        publish_ms: 5.0,
        delivery_ms: 10.0,
        end_to_end_ms: 90.0,
    };

    /// The hop budgets in trace order, ns.
    pub fn hops_ns(&self) -> [u64; HOP_COUNT] {
        [
            self.reader_ms,
            self.transport_ms,
            self.dsp_ms,
            self.publish_ms,
            self.delivery_ms,
        ]
        .map(ms_to_ns)
    }

    /// The end-to-end budget, ns.
    pub fn end_to_end_ns(&self) -> u64 {
        ms_to_ns(self.end_to_end_ms)
    }

    /// Each budget above 0 ms, at most 10 s.
    fn validate(&self) -> Result<(), InvalidSetting> {
        let keys = [
            ("reader_ms", self.reader_ms),
            ("transport_ms", self.transport_ms),
            ("dsp_ms", self.dsp_ms),
            ("publish_ms", self.publish_ms),
            ("delivery_ms", self.delivery_ms),
            ("end_to_end_ms", self.end_to_end_ms),
        ];
        for (key, value) in keys {
            check_positive(key, value, MAX_BUDGET_MS)?;
        }
        Ok(())
    }
}

/// Largest budget of one hop or of the whole chain, ms.
pub const MAX_BUDGET_MS: f64 = 10_000.0;

impl Default for PhaseBudget {
    fn default() -> Self {
        Self::STANCE
    }
}

fn ms_to_ns(ms: f64) -> u64 {
    (ms * 1e6).round() as u64
}

/// `[deadline_monitor]`.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DeadlineMonitorSettings {
    /// How often percentiles and counts are published and logged, ms.
    pub report_interval_ms: u64,
    /// No event within this many frame periods is a silent producer.
    pub silence_frame_periods: f64,
    /// `[deadline_monitor.stance]` (also used when the phase is unknown).
    pub stance: PhaseBudget,
    /// `[deadline_monitor.swing]`.
    pub swing: PhaseBudget,
    /// `[deadline_monitor.realtime]`: this process's overrides of
    /// `[realtime]` (`dimrad_runtime::realtime`).
    pub realtime: RealtimeSection,
}

impl Default for DeadlineMonitorSettings {
    fn default() -> Self {
        Self {
            report_interval_ms: 1000,
            silence_frame_periods: 1.5,
            stance: PhaseBudget::STANCE,
            swing: PhaseBudget::SWING,
            realtime: RealtimeSection::default(),
        }
    }
}

impl DeadlineMonitorSettings {
    /// Checks every key's range; the error names the key below
    /// `[deadline_monitor]`.
    pub fn validate(&self) -> Result<(), InvalidSetting> {
        check_range("report_interval_ms", self.report_interval_ms, 1, 3_600_000)?;
        check_range(
            "silence_frame_periods",
            self.silence_frame_periods,
            1.0,
            1000.0,
        )?;
        self.stance.validate().map_err(|e| e.within("stance"))?;
        self.swing.validate().map_err(|e| e.within("swing"))
    }

    /// The report interval.
    pub fn report_interval(&self) -> Duration {
        Duration::from_millis(self.report_interval_ms)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_errors_name_the_phase_and_key() {
        let mut settings = DeadlineMonitorSettings::default();
        assert!(settings.validate().is_ok());
        settings.swing.dsp_ms = -1.0;
        assert_eq!(
            settings.validate().unwrap_err().to_string(),
            "swing.dsp_ms = -1: expected more than 0, at most 10000"
        );
    }
}
