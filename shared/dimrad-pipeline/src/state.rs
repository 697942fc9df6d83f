//! The chain's state between two frames, saved by a running worker and
//! restored by a replay, so that a recording begun in the middle of a run
//! replays to the events the live system gave (docs/recording.md).
//!
//! What a later frame depends on: the inclination filter (γ, rate, gyro
//! bias, the rest interval it is in), the IMU estimates a later lookup can
//! still use, and the staircase tracker. The DSP chain keeps nothing from
//! one frame to the next. The bytes are postcard's encoding, written
//! without allocating (the worker saves on the per-frame thread).

use dimrad_dimensioning::inclination::{
    InclinationEstimate, InclinationFilter, InclinationHistory,
};
use dimrad_dimensioning::tracking::StaircaseTracker;
use serde::{Deserialize, Serialize, Serializer};

use crate::frame::FramePipeline;

/// Version of the encoding; bump it with every change of a saved type.
pub const STATE_VERSION: u32 = 7;

/// Why a state could not be saved or restored.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    /// The state does not fit in the buffer.
    #[error("the chain's state needs more than the {capacity} bytes available")]
    TooLarge {
        /// The buffer's size, bytes.
        capacity: usize,
    },
    /// The bytes are not a state of this build.
    #[error("not a chain state of this build: {source}")]
    Malformed {
        /// The decoder's error.
        #[source]
        source: postcard::Error,
    },
    /// The state is of another encoding version.
    #[error("chain state version {found}, this build reads version {STATE_VERSION}")]
    Version {
        /// The version in the bytes.
        found: u32,
    },
    /// The state was taken with other settings than this chain's.
    #[error(
        "the state was saved with other {what} settings than this chain's: it would not \
         continue as the running system did"
    )]
    SettingsDiffer {
        /// Which settings: `imu_filter` (or the mount), `imu_history`,
        /// `dimensioning.tracking`.
        what: &'static str,
    },
}

/// The IMU estimates a frame at `from_t_s` or later can still use,
/// serialised as a sequence without copying them out of the ring buffer.
struct UsableHistory<'a> {
    history: &'a InclinationHistory,
    from_t_s: f64,
}

impl Serialize for UsableHistory<'_> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.collect_seq(self.history.usable_from(self.from_t_s))
    }
}

/// The saved state as it is written.
#[derive(Serialize)]
struct SavedRef<'a> {
    version: u32,
    filter: &'a InclinationFilter,
    history_capacity: u64,
    history_stale_after_s: f64,
    history: UsableHistory<'a>,
    tracker: &'a StaircaseTracker,
}

/// The saved state as it is read back.
#[derive(Deserialize)]
struct Saved {
    version: u32,
    filter: InclinationFilter,
    history_capacity: u64,
    history_stale_after_s: f64,
    history: Vec<InclinationEstimate>,
    tracker: StaircaseTracker,
}

/// Only the version, read first so that another version's bytes give a
/// version error rather than a decoding one.
#[derive(Deserialize)]
struct VersionOnly {
    version: u32,
}

impl FramePipeline {
    /// Writes the chain's state into `out` as it is before the frame at
    /// `frame_t_s` is dimensioned (every IMU sample it may see already
    /// taken); returns the bytes written. Allocation-free.
    pub fn save_state(&self, frame_t_s: f64, out: &mut [u8]) -> Result<usize, StateError> {
        let (filter, history, tracker) = self.saved_parts();
        let saved = SavedRef {
            version: STATE_VERSION,
            filter,
            history_capacity: history.capacity() as u64,
            history_stale_after_s: history.stale_after_s(),
            history: UsableHistory {
                history,
                from_t_s: frame_t_s,
            },
            tracker,
        };
        let capacity = out.len();
        postcard::to_slice(&saved, out)
            .map(|written| written.len())
            .map_err(|_| StateError::TooLarge { capacity })
    }

    /// Continues from a state [`FramePipeline::save_state`] wrote, taken
    /// with the same settings and mount; on an error nothing changes.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Result<(), StateError> {
        let malformed = |source| StateError::Malformed { source };
        let VersionOnly { version } = postcard::from_bytes(bytes).map_err(malformed)?;
        if version != STATE_VERSION {
            return Err(StateError::Version { found: version });
        }
        let saved: Saved = postcard::from_bytes(bytes).map_err(malformed)?;
        debug_assert_eq!(saved.version, STATE_VERSION);
        let (filter, history, tracker) = self.saved_parts();
        let mut restored_filter = filter.clone();
        if !restored_filter.continue_from(saved.filter) {
            return Err(StateError::SettingsDiffer { what: "imu_filter" });
        }
        if saved.history_capacity != history.capacity() as u64
            || saved.history_stale_after_s != history.stale_after_s()
        {
            return Err(StateError::SettingsDiffer {
                what: "imu_history",
            });
        }
        let mut restored_tracker = tracker.clone();
        if !restored_tracker.continue_from(saved.tracker) {
            return Err(StateError::SettingsDiffer {
                what: "dimensioning.tracking",
            });
        }
        self.restore_parts(restored_filter, saved.history, restored_tracker);
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PipelineConfig;
    use dimrad_core::imu::ImuSample;
    use dimrad_core::radar_config::RadarConfig;
    use dimrad_dimensioning::pipeline::Mount;

    fn pipeline(config: &PipelineConfig) -> FramePipeline {
        let radar = RadarConfig::parse(dimrad_sim::simulation::DEFAULT_CFG, "radar.cfg").unwrap();
        let mount = Mount {
            height_cm: 45.0,
            tilt_rad: (-20f32).to_radians(),
        };
        FramePipeline::new(&radar, config, mount, None).unwrap()
    }

    fn feed(pipeline: &mut FramePipeline, from: u32, to: u32) {
        for k in from..to {
            let t_s = f64::from(k) * 0.005;
            let gy = if k % 97 < 40 { 0.01 } else { -1.5 };
            pipeline.push_imu(&ImuSample {
                t_s,
                accel_mps2: [3.0 + (t_s as f32).sin(), 0.1, 9.2],
                gyro_radps: [0.0, gy, 0.02],
            });
        }
    }

    #[test]
    fn a_restored_chain_continues_as_the_saved_one_does() {
        let config = PipelineConfig::default();
        let mut running = pipeline(&config);
        feed(&mut running, 0, 600);
        let mut bytes = vec![0u8; 64 * 1024];
        let written = running.save_state(3.0, &mut bytes).unwrap();
        let mut restored = pipeline(&config);
        restored.restore_state(&bytes[..written]).unwrap();
        feed(&mut running, 600, 900);
        feed(&mut restored, 600, 900);
        let (filter, history, tracker) = running.saved_parts();
        let (filter_restored, history_restored, tracker_restored) = restored.saved_parts();
        assert_eq!(format!("{filter:?}"), format!("{filter_restored:?}"));
        assert_eq!(format!("{tracker:?}"), format!("{tracker_restored:?}"));
        for k in 0..400 {
            let t_s = 3.0 + f64::from(k) * 0.0041;
            assert_eq!(history.at(t_s), history_restored.at(t_s), "γ at {t_s} s");
        }
    }

    #[test]
    fn a_state_of_other_settings_or_garbage_is_refused_and_changes_nothing() {
        let mut running = pipeline(&PipelineConfig::default());
        feed(&mut running, 0, 100);
        let mut bytes = vec![0u8; 64 * 1024];
        let written = running.save_state(0.5, &mut bytes).unwrap();
        let mut other = PipelineConfig::default();
        other.dimensioning.tracking.window = 64;
        let mut fresh = pipeline(&other);
        let before = format!("{:?}", fresh.saved_parts());
        let error = fresh.restore_state(&bytes[..written]).unwrap_err();
        assert!(
            matches!(
                error,
                StateError::SettingsDiffer {
                    what: "dimensioning.tracking"
                }
            ),
            "{error}"
        );
        assert!(fresh.restore_state(&bytes[..written / 2]).is_err());
        // Another version (one varint byte while below 128).
        let other_version = STATE_VERSION + 1;
        assert!(matches!(
            fresh.restore_state(&[other_version as u8, 0, 0]),
            Err(StateError::Version { found }) if found == other_version
        ));
        assert_eq!(before, format!("{:?}", fresh.saved_parts()));
        assert!(matches!(
            running.save_state(0.5, &mut bytes[..16]),
            Err(StateError::TooLarge { capacity: 16 })
        ));
    }
}
