//! `imu.csv` (conventions §3.4): header `t_s,ax,ay,az,gx,gy,gz`, then one
//! sample per line; read as a stream with errors that name the line.
//!
//! ```
//! use dimrad_core::imu::ImuSample;
//! use dimrad_recording::imu_csv::{read_imu_csv, write_imu_csv_header, write_imu_csv_sample};
//!
//! let sample = ImuSample { t_s: 0.005, accel_mps2: [-3.35, 0.0, 9.22], gyro_radps: [0.0, -0.4, 0.0] };
//! let mut file = Vec::new();
//! write_imu_csv_header(&mut file)?;
//! write_imu_csv_sample(&mut file, &sample)?;
//! let samples: Vec<_> = read_imu_csv(&file[..], "imu.csv").collect::<Result<_, _>>()?;
//! assert_eq!(samples, [sample]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::io::{BufRead, Write};

use dimrad_core::imu::ImuSample;

use crate::error::RecordingError;

/// The header line.
pub const IMU_CSV_HEADER: &str = "t_s,ax,ay,az,gx,gy,gz";

/// Writes the header line.
pub fn write_imu_csv_header(out: &mut impl Write) -> std::io::Result<()> {
    writeln!(out, "{IMU_CSV_HEADER}")
}

/// Writes one sample; values are printed so that they read back bit for bit.
pub fn write_imu_csv_sample(out: &mut impl Write, sample: &ImuSample) -> std::io::Result<()> {
    let [ax, ay, az] = sample.accel_mps2;
    let [gx, gy, gz] = sample.gyro_radps;
    writeln!(out, "{},{ax},{ay},{az},{gx},{gy},{gz}", sample.t_s)
}

/// Reads samples from `input` one line at a time; `source` names the file
/// in errors. Times must increase; the first malformed line ends the
/// stream with an error naming it.
pub fn read_imu_csv<R: BufRead>(input: R, source: &str) -> ImuCsvReader<R> {
    ImuCsvReader {
        input,
        source: source.to_string(),
        line: String::new(),
        line_number: 0,
        last_t_s: None,
        failed: false,
    }
}

/// The iterator [`read_imu_csv`] returns.
#[derive(Debug)]
pub struct ImuCsvReader<R> {
    input: R,
    source: String,
    line: String,
    line_number: usize,
    last_t_s: Option<f64>,
    failed: bool,
}

impl<R: BufRead> ImuCsvReader<R> {
    fn error(&mut self, message: String) -> RecordingError {
        self.failed = true;
        RecordingError::ImuCsv {
            file: self.source.clone(),
            line: self.line_number,
            message,
        }
    }

    fn next_line(&mut self) -> Option<Result<(), RecordingError>> {
        self.line.clear();
        self.line_number += 1;
        match self.input.read_line(&mut self.line) {
            Ok(0) => None,
            Ok(_) => Some(Ok(())),
            Err(error) => Some(Err(self.error(format!("cannot read: {error}")))),
        }
    }

    fn parse_sample(&mut self) -> Result<ImuSample, RecordingError> {
        let text = self.line.trim_end_matches(['\r', '\n']);
        let mut values = [0f64; 7];
        let mut fields = text.split(',');
        for (index, value) in values.iter_mut().enumerate() {
            let name = IMU_CSV_HEADER.split(',').nth(index).unwrap_or("?");
            let field = fields
                .next()
                .ok_or_else(|| format!("expected 7 comma-separated values, found {index}"));
            let field = match field {
                Ok(field) => field.trim(),
                Err(message) => return Err(self.error(message)),
            };
            *value = match field.parse::<f64>() {
                Ok(number) if number.is_finite() => number,
                _ => return Err(self.error(format!("{name}: {field:?} is not a finite number"))),
            };
        }
        if fields.next().is_some() {
            return Err(self.error("expected 7 comma-separated values, found more".to_string()));
        }
        let t_s = values[0];
        if let Some(last_t_s) = self.last_t_s {
            if t_s <= last_t_s {
                return Err(self.error(format!(
                    "t_s {t_s} does not increase (previous sample at {last_t_s})"
                )));
            }
        }
        self.last_t_s = Some(t_s);
        let f = |i: usize| values[i] as f32;
        Ok(ImuSample {
            t_s,
            accel_mps2: [f(1), f(2), f(3)],
            gyro_radps: [f(4), f(5), f(6)],
        })
    }
}

impl<R: BufRead> Iterator for ImuCsvReader<R> {
    type Item = Result<ImuSample, RecordingError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        if self.line_number == 0 {
            if let Err(error) = self.next_line()? {
                return Some(Err(error));
            }
            let header = self.line.trim_end_matches(['\r', '\n']).replace(' ', "");
            if header != IMU_CSV_HEADER {
                let message = format!("expected the header {IMU_CSV_HEADER:?}, found {header:?}");
                return Some(Err(self.error(message)));
            }
        }
        loop {
            if let Err(error) = self.next_line()? {
                return Some(Err(error));
            }
            if !self.line.trim().is_empty() {
                return Some(self.parse_sample());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn read(text: &str) -> Vec<Result<ImuSample, String>> {
        read_imu_csv(text.as_bytes(), "imu.csv")
            .map(|r| r.map_err(|e| e.to_string()))
            .collect()
    }

    #[test]
    fn errors_name_the_line_and_the_field() {
        let text =
            "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.005,0,x,9.8,0,0,0\n0.01,0,0,9.8,0,0,0\n";
        let results = read(text);
        assert_eq!(results.len(), 2, "the stream ends at the first error");
        assert_eq!(
            results[1],
            Err("imu.csv:3: ay: \"x\" is not a finite number".to_string())
        );
        let short = read("t_s,ax,ay,az,gx,gy,gz\n0,1,2\n");
        assert_eq!(
            short[0],
            Err("imu.csv:2: expected 7 comma-separated values, found 3".to_string())
        );
        let backwards = read("t_s,ax,ay,az,gx,gy,gz\n1,0,0,0,0,0,0\n0.5,0,0,0,0,0,0\n");
        assert!(backwards[1]
            .as_ref()
            .unwrap_err()
            .contains("imu.csv:3: t_s 0.5 does not increase"));
        let header = read("time,ax\n");
        assert!(header[0]
            .as_ref()
            .unwrap_err()
            .starts_with("imu.csv:1: expected the header"));
    }

    #[test]
    fn a_truncated_last_line_is_an_error_not_a_sample() {
        let results = read("t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.005,0,0,9.");
        assert_eq!(results.len(), 2);
        assert!(results[1]
            .as_ref()
            .unwrap_err()
            .contains("imu.csv:3: expected 7"));
    }

    proptest! {
        #[test]
        fn samples_roundtrip_bit_for_bit(
            values in prop::collection::vec((any::<[f32; 6]>(), 0.0001f64..1.0), 1..50)
        ) {
            let mut t_s = 0.0;
            let mut file = Vec::new();
            let mut written = Vec::new();
            write_imu_csv_header(&mut file).unwrap();
            for (v, dt) in values {
                if v.iter().any(|x| !x.is_finite()) {
                    continue;
                }
                t_s += dt;
                let sample = ImuSample { t_s, accel_mps2: [v[0], v[1], v[2]], gyro_radps: [v[3], v[4], v[5]] };
                write_imu_csv_sample(&mut file, &sample).unwrap();
                written.push(sample);
            }
            let read_back: Vec<ImuSample> =
                read_imu_csv(&file[..], "imu.csv").collect::<Result<_, _>>().unwrap();
            prop_assert_eq!(read_back, written);
        }
    }
}
