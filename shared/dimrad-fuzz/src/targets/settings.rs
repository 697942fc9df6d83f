//! The settings document (`dimrad_settings::Settings`): the shipped
//! `config/dimrad.toml` with values replaced by hostile typed values (huge,
//! negative, zero, NaN, inf, strings, booleans, arrays, tables), keys and
//! section headers misspelt, lines dropped, repeated or added, bytes
//! damaged, or noise. Each input is accepted — and then every range the
//! settings promise holds — or rejected with an error naming the file and,
//! for a malformed document, a line within it.

use dimrad_runtime::realtime::RealtimeService;
use dimrad_settings::{Settings, SettingsError, DEFAULT_SETTINGS};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::counters::{Counters, FuzzTarget};
use crate::mutate::unstructured_text;

/// Values of every TOML type, in and out of every range.
const VALUES: [&str; 30] = [
    "0",
    "1",
    "-1",
    "3",
    "64",
    "1000000000",
    "10000000000",
    "9223372036854775807",
    "-9223372036854775808",
    "0.0",
    "-0.0",
    "1.5",
    "-20.0",
    "1e300",
    "-1e300",
    "1e-300",
    "nan",
    "inf",
    "-inf",
    "true",
    "false",
    "\"\"",
    "\"x\"",
    "\"hann\"",
    "\"/nonexistent\"",
    "[]",
    "[1, 5000]",
    "[0, 0]",
    "{}",
    "1979-05-27",
];

pub(crate) struct SettingsTarget {
    lines: Vec<String>,
    text: String,
    bytes: Vec<u8>,
}

impl SettingsTarget {
    pub(crate) fn new() -> Self {
        Self {
            lines: Vec::new(),
            text: String::new(),
            bytes: Vec::new(),
        }
    }

    /// A random `key = value` or `[section]` line of the file, if any.
    fn pick(&self, rng: &mut ChaCha8Rng, header: bool) -> Option<usize> {
        let candidates: Vec<usize> = (0..self.lines.len())
            .filter(|&i| {
                let line = self.lines[i].trim_start();
                !line.starts_with('#')
                    && if header {
                        line.starts_with('[')
                    } else {
                        line.contains('=')
                    }
            })
            .collect();
        (!candidates.is_empty()).then(|| candidates[rng.random_range(0..candidates.len())])
    }

    fn mutated_lines(&mut self, rng: &mut ChaCha8Rng) {
        self.lines.clear();
        self.lines
            .extend(DEFAULT_SETTINGS.lines().map(str::to_owned));
        for _ in 0..rng.random_range(1..4) {
            match rng.random_range(0..10) {
                0..=4 => {
                    if let Some(at) = self.pick(rng, false) {
                        let key = self.lines[at].split('=').next().unwrap_or_default();
                        let value = if rng.random_range(0..3) == 0 {
                            rng.random_range(-1e7f64..1e7).to_string()
                        } else {
                            VALUES[rng.random_range(0..VALUES.len())].to_owned()
                        };
                        self.lines[at] = format!("{}= {value}", key);
                    }
                }
                5 => {
                    // A misspelt key or section: a character dropped.
                    let header = rng.random();
                    if let Some(at) = self.pick(rng, header) {
                        let line = &mut self.lines[at];
                        let name_end = line.find(['=', ']']).unwrap_or(line.len());
                        if name_end > 2 {
                            line.remove(rng.random_range(1..name_end - 1));
                        }
                    }
                }
                6 => {
                    let at = rng.random_range(0..self.lines.len());
                    self.lines.remove(at);
                }
                7 => {
                    let copy = self.lines[rng.random_range(0..self.lines.len())].clone();
                    let at = rng.random_range(0..=self.lines.len());
                    self.lines.insert(at, copy);
                }
                8 => {
                    let at = rng.random_range(0..=self.lines.len());
                    self.lines.insert(at, "extra_key = 1".to_owned());
                }
                _ => {
                    let at = rng.random_range(0..=self.lines.len());
                    self.lines.insert(at, "[dsq]".to_owned());
                }
            }
        }
        self.text = self.lines.join("\n");
        self.text.push('\n');
    }
}

/// The ranges an accepted document promises, checked independently of
/// `Settings::validate`.
fn assert_in_range(settings: &Settings, input: u64) {
    let track_window = settings.dimensioning.tracking.window;
    let standards = &settings.dimensioning.standards;
    let ok = (1..=10_000).contains(&track_window)
        && (1..=100_000).contains(&settings.imu_history.capacity)
        && settings.imu_history.stale_after_s > 0.0
        && settings.dsp.angle_fft_size.is_power_of_two()
        && settings.dsp.max_targets >= 1
        && settings.dimensioning.max_targets >= 1
        && (0.0..=1.0).contains(&settings.dsp.range_cfar.os_rank)
        && settings.dsp.range_cfar.threshold_db.is_finite()
        && settings.dsp.range_cfar.training_cells >= 1
        && settings.imu_filter.time_constant_s > 0.0
        && settings.imu_filter.time_constant_s.is_finite()
        && standards.depth_min_cm <= standards.depth_max_cm
        && standards.height_min_cm <= standards.height_max_cm
        && settings.dsp_worker.imu_timeout_ms >= 1
        && settings.dsp_worker.imu_queue_capacity >= 1
        && settings.dsp_worker.max_frame_hold_ms >= settings.dsp_worker.imu_timeout_ms
        && settings.sim.speed > 0.0
        && settings.sim.speed.is_finite()
        && settings.deadline_monitor.report_interval_ms >= 1
        && RealtimeService::ALL
            .iter()
            .all(|&service| settings.realtime_settings(service).is_ok());
    assert!(
        ok,
        "input {input}: accepted settings out of range: {settings:?}"
    );
}

impl FuzzTarget for SettingsTarget {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        match unstructured_text(rng, DEFAULT_SETTINGS, b"\n[dsp]\n", &mut self.bytes) {
            Some(text) => self.text = text,
            None => self.mutated_lines(rng),
        }
        let lines = self.text.lines().count();
        match Settings::parse(&self.text, "fuzz.toml") {
            Ok(settings) => {
                assert_in_range(&settings, input);
                counters.add("accepted", 1);
            }
            Err(error) => {
                let message = error.to_string();
                assert!(message.starts_with("fuzz.toml"), "input {input}: {message}");
                if let SettingsError::Parse { location, .. } = &error {
                    let line = location.line.unwrap_or_else(|| {
                        panic!("input {input}: a malformed document's error has no line: {message}")
                    });
                    assert!(
                        (1..=lines + 1).contains(&line),
                        "input {input}: error at line {line} of a {lines}-line file: {message}"
                    );
                    counters.add("rejected_malformed", 1);
                } else {
                    counters.add("rejected_out_of_range", 1);
                }
            }
        }
        self.text.len() as u64
    }
}
