//! The `.cfg` parser: the shipped profile with lines dropped, repeated,
//! swapped, arguments replaced by hostile tokens (huge, negative, NaN,
//! hex, empty), added or removed, bytes damaged, or noise. Each input is
//! accepted or rejected with an error whose line lies within the file; an
//! accepted configuration's derived quantities are computed too.

use dimrad_core::radar_config::RadarConfig;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::counters::{Counters, FuzzTarget};
use crate::mutate::{mutate_bytes, noise};

const SHIPPED: &str = include_str!("../../../../config/iwr1642_dimrad.cfg");

const TOKENS: [&str; 16] = [
    "0",
    "1",
    "-1",
    "2",
    "4294967296",
    "99999999999999999999999",
    "1e309",
    "-1e309",
    "NaN",
    "inf",
    "0x10",
    "",
    "abc",
    "0.0000001",
    "-0",
    "65535",
];

pub(crate) struct CfgTarget {
    lines: Vec<Vec<String>>,
    text: String,
    bytes: Vec<u8>,
}

impl CfgTarget {
    pub(crate) fn new() -> Self {
        Self {
            lines: Vec::new(),
            text: String::new(),
            bytes: Vec::new(),
        }
    }

    fn mutated_lines(&mut self, rng: &mut ChaCha8Rng) {
        self.lines.clear();
        self.lines.extend(
            SHIPPED
                .lines()
                .map(|line| line.split(' ').map(str::to_owned).collect()),
        );
        for _ in 0..rng.random_range(1..6) {
            let at = rng.random_range(0..self.lines.len());
            match rng.random_range(0..7) {
                0 => {
                    self.lines.remove(at);
                }
                1 => {
                    let copy = self.lines[at].clone();
                    self.lines
                        .insert(rng.random_range(0..self.lines.len()), copy);
                }
                2 => {
                    let other = rng.random_range(0..self.lines.len());
                    self.lines.swap(at, other);
                }
                3 | 4 => {
                    let line = &mut self.lines[at];
                    let arg = rng.random_range(0..line.len());
                    line[arg] = if rng.random() {
                        TOKENS[rng.random_range(0..TOKENS.len())].to_owned()
                    } else {
                        rng.random_range(-1e6f64..1e6).to_string()
                    };
                }
                5 => {
                    let line = &mut self.lines[at];
                    line.insert(rng.random_range(0..=line.len()), "1".to_owned());
                }
                _ => {
                    let line = &mut self.lines[at];
                    if line.len() > 1 {
                        line.remove(rng.random_range(1..line.len()));
                    }
                }
            }
        }
        self.text.clear();
        for line in &self.lines {
            self.text.push_str(&line.join(" "));
            self.text.push_str(if rng.random_range(0..8) == 0 {
                "\r\n"
            } else {
                "\n"
            });
        }
    }
}

impl FuzzTarget for CfgTarget {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        match rng.random_range(0..8) {
            0 => {
                self.bytes.clear();
                noise(rng, 400, &mut self.bytes);
                self.text = String::from_utf8_lossy(&self.bytes).into_owned();
            }
            1 | 2 => {
                self.bytes.clear();
                self.bytes.extend_from_slice(SHIPPED.as_bytes());
                mutate_bytes(rng, &mut self.bytes, b"profileCfg ", 8);
                self.text = String::from_utf8_lossy(&self.bytes).into_owned();
            }
            _ => self.mutated_lines(rng),
        }
        let lines = self.text.lines().count();
        match RadarConfig::parse(&self.text, "fuzz.cfg") {
            Ok(config) => {
                let derived = config.derived();
                assert!(
                    derived.frame_period_s.is_finite(),
                    "input {input}: an accepted configuration has no finite frame period"
                );
                let _ = config.raw_frame_layout();
                counters.add("accepted", 1);
            }
            Err(error) => {
                if let Some(line) = error.line {
                    assert!(
                        (1..=lines).contains(&line),
                        "input {input}: error at line {line} of a {lines}-line file: {error}"
                    );
                }
                assert!(!error.to_string().is_empty());
                counters.add("rejected", 1);
            }
        }
        self.text.len() as u64
    }
}
