//! An example consumer of DimRad's stair events: the mode switch of a
//! powered prosthesis between level walking and stair ascent.
//!
//! [`ModeSwitch`] decides with hysteresis, so that one odd frame never
//! flips the leg's mode: it enters stair ascent after `enter_frames`
//! consecutive stair frames with the first riser within
//! `enter_distance_m` and sure enough to act on — the distance's σ at most
//! `max_distance_sigma_m` and the tracked height's σ at most
//! `max_height_sigma_cm` — and returns to walking after `exit_frames`
//! consecutive frames without stairs. Sensor faults count for neither.
//!
//! ```
//! use dimrad_client::{StairDimensionsMsg, StairEvent, StairStatus};
//! use prosthesis_controller::{Mode, ModeSwitch, SwitchSettings};
//!
//! let mut switch = ModeSwitch::new(SwitchSettings::default());
//! let mut event = StairEvent::EMPTY;
//! event.status = StairStatus::Stairs as u32;
//! event.distance_to_riser_m = 1.2;
//! event.fused = StairDimensionsMsg::new(29.0, 17.0);
//! (event.distance_sigma_m, event.height_sigma_cm) = (0.3, 0.8);
//! assert_eq!(switch.update(&event), None);
//! assert_eq!(switch.update(&event), None, "the distance is too uncertain");
//! event.distance_sigma_m = 0.03;
//! assert_eq!(switch.update(&event), None);
//! assert_eq!(switch.update(&event).map(|d| d.to), Some(Mode::StairAscent));
//! ```

pub mod cli;
pub mod controller;

use dimrad_client::{StairEvent, StairStatus};
use serde::Serialize;

/// The leg's mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Level-ground walking.
    Walking,
    /// Stair ascent.
    StairAscent,
}

/// The hysteresis of [`ModeSwitch`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwitchSettings {
    /// Consecutive stair frames needed to enter stair ascent.
    pub enter_frames: u32,
    /// ... with the first riser at most this far ahead, m.
    pub enter_distance_m: f32,
    /// ... and that distance's σ at most this, m.
    pub max_distance_sigma_m: f32,
    /// ... and the tracked height's σ at most this, cm.
    pub max_height_sigma_cm: f32,
    /// Consecutive frames without stairs needed to return to walking.
    pub exit_frames: u32,
}

impl Default for SwitchSettings {
    /// Two stair frames (0.2 s at 10 Hz) with the riser within 2 m (about
    /// one stride and a half), its σ at most 10 cm and the height's at
    /// most 1.5 cm; back to walking after 1 s without stairs.
    fn default() -> Self {
        Self {
            enter_frames: 2,
            enter_distance_m: 2.0,
            max_distance_sigma_m: 0.1,
            max_height_sigma_cm: 1.5,
            exit_frames: 10,
        }
    }
}

/// A change of mode and what it was based on.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Decision {
    /// The radar frame that decided.
    pub frame: u64,
    /// The mode before.
    pub from: Mode,
    /// The mode after.
    pub to: Mode,
    /// Distance to the first riser, m (entering only).
    pub riser_m: Option<f32>,
    /// The fused step depth and height, cm (entering only).
    pub step_cm: Option<(f32, f32)>,
}

/// The mode switch.
#[derive(Debug, Clone)]
pub struct ModeSwitch {
    settings: SwitchSettings,
    mode: Mode,
    stair_frames: u32,
    clear_frames: u32,
}

impl ModeSwitch {
    /// Starts in walking mode.
    pub fn new(settings: SwitchSettings) -> Self {
        Self {
            settings,
            mode: Mode::Walking,
            stair_frames: 0,
            clear_frames: 0,
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Takes one event; returns the decision when the mode changes.
    pub fn update(&mut self, event: &StairEvent) -> Option<Decision> {
        // NaN (no track, no confirmed distance) compares false: not near.
        let near_stairs = event.stair_status() == Some(StairStatus::Stairs)
            && event.distance_to_riser_m <= self.settings.enter_distance_m
            && event.distance_sigma_m <= self.settings.max_distance_sigma_m
            && event.height_sigma_cm <= self.settings.max_height_sigma_cm;
        match event.stair_status() {
            Some(StairStatus::SensorFault) | None => return None,
            Some(StairStatus::NoStairs) => {
                self.stair_frames = 0;
                self.clear_frames += 1;
            }
            Some(_) if near_stairs => {
                self.stair_frames += 1;
                self.clear_frames = 0;
            }
            Some(_) => self.clear_frames = 0,
        }
        let to = match self.mode {
            Mode::Walking if self.stair_frames >= self.settings.enter_frames => Mode::StairAscent,
            Mode::StairAscent if self.clear_frames >= self.settings.exit_frames => Mode::Walking,
            _ => return None,
        };
        let entering = to == Mode::StairAscent;
        let decision = Decision {
            frame: event.header.frame_index,
            from: self.mode,
            to,
            riser_m: entering.then_some(event.distance_to_riser_m),
            step_cm: if entering { event.fused.get() } else { None },
        };
        self.mode = to;
        Some(decision)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn event(status: StairStatus, riser_m: f32) -> StairEvent {
        StairEvent {
            status: status as u32,
            distance_to_riser_m: riser_m,
            distance_sigma_m: 0.03,
            height_sigma_cm: 0.8,
            ..StairEvent::EMPTY
        }
    }

    #[test]
    fn uncertain_numbers_never_enter_stair_mode() {
        let mut switch = ModeSwitch::new(SwitchSettings::default());
        let vague_distance = StairEvent {
            distance_sigma_m: 0.25,
            ..event(StairStatus::Stairs, 1.0)
        };
        let vague_height = StairEvent {
            height_sigma_cm: 3.0,
            ..event(StairStatus::Stairs, 1.0)
        };
        let no_distance = event(StairStatus::Stairs, f32::NAN);
        for vague in [vague_distance, vague_height, no_distance] {
            assert_eq!(switch.update(&vague), None);
            assert_eq!(switch.update(&vague), None);
            assert_eq!(switch.mode(), Mode::Walking);
        }
        switch.update(&event(StairStatus::Stairs, 1.0));
        assert!(switch.update(&event(StairStatus::Stairs, 1.0)).is_some());
    }

    #[test]
    fn one_odd_frame_never_switches() {
        let mut switch = ModeSwitch::new(SwitchSettings::default());
        assert_eq!(switch.update(&event(StairStatus::Stairs, 1.0)), None);
        assert_eq!(switch.update(&event(StairStatus::NoStairs, f32::NAN)), None);
        assert_eq!(switch.update(&event(StairStatus::Stairs, 1.0)), None);
        assert_eq!(switch.mode(), Mode::Walking);
        // Far stairs do not count.
        assert_eq!(switch.update(&event(StairStatus::Stairs, 3.5)), None);
        assert_eq!(switch.mode(), Mode::Walking);
    }

    #[test]
    fn enters_and_leaves_with_hysteresis_and_ignores_faults() {
        let mut switch = ModeSwitch::new(SwitchSettings::default());
        switch.update(&event(StairStatus::Stairs, 1.5));
        switch.update(&event(StairStatus::SensorFault, f32::NAN));
        let decision = switch.update(&event(StairStatus::Stairs, 1.4)).unwrap();
        assert_eq!(
            (decision.from, decision.to),
            (Mode::Walking, Mode::StairAscent)
        );
        assert_eq!(decision.riser_m, Some(1.4));
        for _ in 0..9 {
            assert_eq!(switch.update(&event(StairStatus::NoStairs, f32::NAN)), None);
        }
        let decision = switch
            .update(&event(StairStatus::NoStairs, f32::NAN))
            .unwrap();
        assert_eq!(decision.to, Mode::Walking);
    }
}
