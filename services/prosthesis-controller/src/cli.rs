//! The command line of `dimrad-prosthesis-controller`.

use clap::Parser;
use dimrad_runtime::settings::IpcOverrides;
use dimrad_settings::cli::{f32_in, f64_in, ConfigArg, MAX_DURATION_S};

use crate::controller::ControllerOptions;
use crate::SwitchSettings;

/// An example prosthesis controller.
#[derive(Debug, Parser)]
#[command(name = "dimrad-prosthesis-controller", version)]
pub struct Args {
    /// The settings file (the controller uses `[ipc]`, `[realtime]` and
    /// `[prosthesis_controller.realtime]`).
    #[command(flatten)]
    pub config: ConfigArg,
    /// Overrides of the running system's `[ipc]` settings.
    #[command(flatten)]
    pub ipc: IpcOverrides,
    /// Consecutive stair frames to enter stair ascent.
    #[arg(long, default_value_t = SwitchSettings::default().enter_frames,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub enter_frames: u32,
    /// Largest distance to the first riser that counts, m.
    #[arg(long, default_value_t = SwitchSettings::default().enter_distance_m,
          value_parser = f32_in(0.0..=100.0))]
    pub enter_distance_m: f32,
    /// Largest σ of that distance that counts, m.
    #[arg(long, default_value_t = SwitchSettings::default().max_distance_sigma_m)]
    pub max_distance_sigma_m: f32,
    /// Largest σ of the tracked step height that counts, cm.
    #[arg(long, default_value_t = SwitchSettings::default().max_height_sigma_cm)]
    pub max_height_sigma_cm: f32,
    /// Consecutive frames without stairs to return to walking.
    #[arg(long, default_value_t = SwitchSettings::default().exit_frames,
          value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub exit_frames: u32,
    /// Decisions as JSON lines.
    #[arg(long)]
    pub json: bool,
    /// Stop after this many seconds (default: until SIGINT/SIGTERM).
    #[arg(long, value_parser = f64_in(0.0..=MAX_DURATION_S))]
    pub duration_s: Option<f64>,
}

impl Args {
    /// The controller's options: the mode switch's hysteresis, the output
    /// format and how long to run.
    pub fn controller_options(&self) -> ControllerOptions {
        ControllerOptions {
            switch: SwitchSettings {
                enter_frames: self.enter_frames,
                enter_distance_m: self.enter_distance_m,
                max_distance_sigma_m: self.max_distance_sigma_m,
                max_height_sigma_cm: self.max_height_sigma_cm,
                exit_frames: self.exit_frames,
            },
            json: self.json,
            duration_s: self.duration_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_the_switch_defaults_and_options_override_them() {
        let none = Args::try_parse_from(["c"]).unwrap().controller_options();
        assert_eq!(none.switch, SwitchSettings::default());
        assert!(!none.json);
        assert_eq!(none.duration_s, None);
        let given =
            Args::try_parse_from(["c", "--exit-frames", "4", "--json", "--duration-s", "1.5"])
                .unwrap()
                .controller_options();
        assert_eq!(given.switch.exit_frames, 4);
        assert_eq!(
            given.switch.enter_frames,
            SwitchSettings::default().enter_frames
        );
        assert!(given.json);
        assert_eq!(given.duration_s, Some(1.5));
    }
}
