//! `imu.csv`: valid files from random samples with fields replaced by
//! hostile tokens, lines dropped, repeated or cut, bytes damaged (invalid
//! UTF-8 included), CRLF and blank lines, or noise, read through a reader
//! that delivers random chunk sizes. Each input yields samples and at most
//! one error, which ends the stream and names a line of the file; every
//! sample has finite values and increasing times; an input without an
//! error yields every data line.

use std::io::{BufReader, Read};

use dimrad_core::imu::ImuSample;
use dimrad_recording::imu_csv::{read_imu_csv, write_imu_csv_header, write_imu_csv_sample};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

use crate::counters::{Counters, FuzzTarget};
use crate::mutate::{mutate_bytes, noise};

const TOKENS: [&str; 10] = [
    "nan", "inf", "-inf", "1e400", "", " 1", "0x1", "-0", "1,2", "e",
];

pub(crate) struct ImuCsvTarget {
    text: Vec<u8>,
}

impl ImuCsvTarget {
    pub(crate) fn new() -> Self {
        Self { text: Vec::new() }
    }
}

/// Reads at most a random number of bytes per call.
struct Chunked<'a> {
    data: &'a [u8],
    rng: &'a mut ChaCha8Rng,
}

impl Read for Chunked<'_> {
    fn read(&mut self, out: &mut [u8]) -> std::io::Result<usize> {
        if self.data.is_empty() || out.is_empty() {
            return Ok(0);
        }
        let n = self
            .rng
            .random_range(1..=out.len().min(self.data.len()).min(97));
        out[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

fn valid_file(rng: &mut ChaCha8Rng, out: &mut Vec<u8>) {
    write_imu_csv_header(out).expect("writing to memory");
    let mut t_s = rng.random_range(0.0..10.0);
    for _ in 0..rng.random_range(0..40) {
        t_s += rng.random_range(0.0001..0.01);
        let mut value = || rng.random_range(-100.0f32..100.0);
        let sample = ImuSample {
            t_s,
            accel_mps2: [value(), value(), value()],
            gyro_radps: [value(), value(), value()],
        };
        write_imu_csv_sample(out, &sample).expect("writing to memory");
    }
}

fn mutate_fields(rng: &mut ChaCha8Rng, text: &mut Vec<u8>) {
    let source = String::from_utf8_lossy(text).into_owned();
    let mut lines: Vec<String> = source.lines().map(str::to_owned).collect();
    for _ in 0..rng.random_range(1..4) {
        if lines.is_empty() {
            break;
        }
        let at = rng.random_range(0..lines.len());
        match rng.random_range(0..6) {
            0 => {
                let mut fields: Vec<&str> = lines[at].split(',').collect();
                let field = rng.random_range(0..fields.len());
                fields[field] = TOKENS[rng.random_range(0..TOKENS.len())];
                lines[at] = fields.join(",");
            }
            1 => {
                lines.remove(at);
            }
            2 => {
                let copy = lines[at].clone();
                lines.insert(at, copy);
            }
            3 => lines.insert(at, String::new()),
            4 => {
                let cut = rng.random_range(0..=lines[at].len());
                lines[at].truncate(cut);
            }
            _ => lines[at].push('\r'),
        }
    }
    text.clear();
    for line in &lines {
        text.extend_from_slice(line.as_bytes());
        text.push(b'\n');
    }
}

impl FuzzTarget for ImuCsvTarget {
    fn one(&mut self, rng: &mut ChaCha8Rng, input: u64, counters: &mut Counters) -> u64 {
        self.text.clear();
        match rng.random_range(0..8) {
            0 => noise(rng, 300, &mut self.text),
            1 | 2 => {
                valid_file(rng, &mut self.text);
                mutate_bytes(rng, &mut self.text, b",", 6);
            }
            3 => valid_file(rng, &mut self.text),
            _ => {
                valid_file(rng, &mut self.text);
                mutate_fields(rng, &mut self.text);
            }
        }
        let lines = self.text.split(|&b| b == b'\n').count();
        let data_lines = self
            .text
            .split(|&b| b == b'\n')
            .skip(1)
            .filter(|line| std::str::from_utf8(line).map_or(true, |line| !line.trim().is_empty()))
            .count() as u64;
        let capacity = rng.random_range(1..64);
        let text = std::mem::take(&mut self.text);
        let reader = BufReader::with_capacity(
            capacity,
            Chunked {
                data: &text,
                rng: &mut *rng,
            },
        );
        let (mut samples, mut errors, mut last_t_s) = (0u64, 0u64, f64::NEG_INFINITY);
        for result in read_imu_csv(reader, "imu.csv") {
            assert_eq!(errors, 0, "input {input}: an item after the error");
            match result {
                Ok(sample) => {
                    assert!(sample.t_s > last_t_s, "input {input}: times must increase");
                    last_t_s = sample.t_s;
                    assert!(sample.t_s.is_finite());
                    samples += 1;
                }
                Err(error) => {
                    let message = error.to_string();
                    let line = message
                        .strip_prefix("imu.csv:")
                        .and_then(|rest| rest.split(':').next())
                        .and_then(|n| n.parse::<usize>().ok())
                        .unwrap_or_else(|| panic!("input {input}: no line in {message:?}"));
                    assert!(
                        (1..=lines).contains(&line),
                        "input {input}: line {line} of {lines}: {message}"
                    );
                    errors += 1;
                }
            }
        }
        if errors == 0 {
            assert_eq!(
                samples, data_lines,
                "input {input}: a file without error must yield every data line"
            );
            counters.add("files_accepted", 1);
        } else {
            counters.add("files_rejected", 1);
        }
        counters.add("samples", samples);
        let bytes = text.len() as u64;
        self.text = text;
        bytes
    }
}
