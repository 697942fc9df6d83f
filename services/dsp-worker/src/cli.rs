//! The command line of `dimrad-dsp-worker` and how its options override
//! `[dsp_worker]`.

use std::path::PathBuf;

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_runtime::startup::Started;
use dimrad_settings::cli::{f32_in, given_over, ConfigArg};

use crate::settings::{DspWorkerSettings, RadarInput, WaitStrategy};
use crate::types::WorkerOptions;

/// DimRad's DSP/dimensioning worker.
#[derive(Debug, Parser)]
#[command(name = "dimrad-dsp-worker", version)]
pub struct Args {
    /// The settings file.
    #[command(flatten)]
    pub config: ConfigArg,
    /// Which radar frames to read (overrides radar_input).
    #[arg(long, value_enum)]
    pub radar_input: Option<RadarInput>,
    /// The radar configuration of the frames (overrides radar_cfg).
    #[arg(long)]
    pub radar_cfg: Option<PathBuf>,
    /// The network's model file; "" for none (overrides model).
    #[arg(long)]
    pub model: Option<String>,
    /// Mount height h_i, cm (overrides mount_height_cm).
    #[arg(long, value_parser = f32_in(0.1..=500.0))]
    pub mount_height_cm: Option<f32>,
    /// Mount tilt τ, degrees (overrides mount_tilt_deg).
    #[arg(long, allow_hyphen_values = true, value_parser = f32_in(-89.9..=89.9))]
    pub mount_tilt_deg: Option<f32>,
    /// How to wait for the next frame (overrides wait_strategy).
    #[arg(long, value_enum)]
    pub wait_strategy: Option<WaitStrategy>,
    /// Sensor-clock time in ns of the chain's t = 0 (the replay origin).
    #[arg(long, default_value_t = 0)]
    pub clock_origin_ns: u64,
    /// Stop after this many frames (default: run until SIGINT/SIGTERM).
    #[arg(long, default_value_t = 0)]
    pub frames: u64,
    /// Start the chain from a recording's worker_state.bin.
    #[arg(long)]
    pub restore_state: Option<PathBuf>,
    /// Overrides of [ipc].
    #[command(flatten)]
    pub ipc: IpcOverrides,
}

impl Args {
    /// `[dsp_worker]` of the settings file with the options given written
    /// over it.
    pub fn worker_settings(&self, file: &DspWorkerSettings) -> DspWorkerSettings {
        let mut settings = file.clone();
        given_over(&mut settings.radar_input, &self.radar_input);
        given_over(&mut settings.radar_cfg, &self.radar_cfg);
        if let Some(path) = &self.model {
            settings.model = PathBuf::from(path);
        }
        given_over(&mut settings.mount_height_cm, &self.mount_height_cm);
        given_over(&mut settings.wait_strategy, &self.wait_strategy);
        given_over(&mut settings.mount_tilt_deg, &self.mount_tilt_deg);
        settings
    }

    /// The worker's run options: the start-up's, then these options'.
    pub fn worker_options(&self, started: Started) -> WorkerOptions {
        WorkerOptions {
            ipc: started.ipc,
            shutdown: started.shutdown,
            clock_origin_ns: self.clock_origin_ns,
            max_frames: self.frames,
            restore_state: self.restore_state.clone(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_given_override_the_file_and_the_rest_is_kept() {
        let file = DspWorkerSettings::default();
        let args = Args::try_parse_from([
            "dimrad-dsp-worker",
            "--model",
            "",
            "--mount-tilt-deg",
            "-12.5",
            "--frames",
            "40",
        ])
        .unwrap();
        let settings = args.worker_settings(&file);
        assert_eq!(settings.model, PathBuf::new());
        assert_eq!(settings.mount_tilt_deg, -12.5);
        assert_eq!(settings.mount_height_cm, file.mount_height_cm);
        assert_eq!(settings.wait_strategy, file.wait_strategy);
        let options = args.worker_options(Started {
            ipc: dimrad_ipc::IpcSettings::default(),
            shutdown: dimrad_runtime::runtime::Shutdown::new(),
        });
        assert_eq!((options.max_frames, options.clock_origin_ns), (40, 0));
        let none = Args::try_parse_from(["dimrad-dsp-worker"]).unwrap();
        assert_eq!(none.worker_settings(&file), file);
    }
}
