//! `imu.csv` (conventions §3.4): header `t_s,ax,ay,az,gx,gy,gz`, then one
//! sample per line in seconds, m/s² and rad/s in the sensor frame.

use std::io::{self, BufRead, Write};

use thiserror::Error;

/// The header line of `imu.csv`.
pub const IMU_CSV_HEADER: &str = "t_s,ax,ay,az,gx,gy,gz";

const FIELDS: [&str; 7] = ["t_s", "ax", "ay", "az", "gx", "gy", "gz"];

/// One line of `imu.csv`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CsvSample {
    /// Seconds on the radar frames' clock (0 = start of frame 0).
    pub t_s: f64,
    /// Specific force, m/s².
    pub accel_mps2: [f32; 3],
    /// Angular rate, rad/s.
    pub gyro_radps: [f32; 3],
}

/// Why [`ImuCsvReader`] refused its input.
#[derive(Debug, Error)]
pub enum ImuCsvError {
    /// Reading failed.
    #[error("{file}: reading failed: {error}")]
    Io {
        /// The file's name as given.
        file: String,
        /// The I/O error.
        error: io::Error,
    },
    /// The first line is not the header.
    #[error("{file}:1: header is {found:?}, expected {IMU_CSV_HEADER:?}")]
    BadHeader {
        /// The file's name.
        file: String,
        /// The first line as found.
        found: String,
    },
    /// A line does not have seven fields.
    #[error("{file}:{line}: {found} fields, expected 7 ({IMU_CSV_HEADER})")]
    FieldCount {
        /// The file's name.
        file: String,
        /// 1-based line number.
        line: usize,
        /// Fields found.
        found: usize,
    },
    /// A field is not a finite number.
    #[error("{file}:{line}: field {field} is {value:?}, expected a finite number")]
    BadNumber {
        /// The file's name.
        file: String,
        /// 1-based line number.
        line: usize,
        /// The field's name.
        field: &'static str,
        /// The text found.
        value: String,
    },
    /// Time goes backwards.
    #[error("{file}:{line}: t_s {t_s} is before the previous sample's {previous_t_s}")]
    TimeNotIncreasing {
        /// The file's name.
        file: String,
        /// 1-based line number.
        line: usize,
        /// This line's time.
        t_s: f64,
        /// The previous line's time.
        previous_t_s: f64,
    },
}

/// Reads `imu.csv` one sample at a time; the line buffer is reused, so
/// reading allocates only while the longest line grows it.
#[derive(Debug)]
pub struct ImuCsvReader<R> {
    reader: R,
    file: String,
    line: String,
    line_number: usize,
    previous_t_s: Option<f64>,
}

impl<R: BufRead> ImuCsvReader<R> {
    /// Reads and checks the header; `file` names the input in errors.
    pub fn new(mut reader: R, file: &str) -> Result<Self, ImuCsvError> {
        let mut line = String::with_capacity(128);
        reader
            .read_line(&mut line)
            .map_err(|error| ImuCsvError::Io {
                file: file.to_owned(),
                error,
            })?;
        let header = line
            .trim_end_matches(['\r', '\n'])
            .trim_start_matches('\u{feff}');
        if header.replace(' ', "") != IMU_CSV_HEADER {
            return Err(ImuCsvError::BadHeader {
                file: file.to_owned(),
                found: header.to_owned(),
            });
        }
        Ok(Self {
            reader,
            file: file.to_owned(),
            line,
            line_number: 1,
            previous_t_s: None,
        })
    }

    /// The next sample; `Ok(None)` at the end. Blank lines are skipped.
    pub fn next_sample(&mut self) -> Result<Option<CsvSample>, ImuCsvError> {
        loop {
            self.line.clear();
            let read = self
                .reader
                .read_line(&mut self.line)
                .map_err(|error| ImuCsvError::Io {
                    file: self.file.clone(),
                    error,
                })?;
            if read == 0 {
                return Ok(None);
            }
            self.line_number += 1;
            if !self.line.trim().is_empty() {
                break;
            }
        }
        let mut values = [0f64; 7];
        let mut count = 0;
        for (index, text) in self
            .line
            .trim_end_matches(['\r', '\n'])
            .split(',')
            .enumerate()
        {
            count += 1;
            if index >= values.len() {
                continue;
            }
            let text = text.trim();
            values[index] = text
                .parse::<f64>()
                .ok()
                .filter(|value| value.is_finite())
                .ok_or_else(|| ImuCsvError::BadNumber {
                    file: self.file.clone(),
                    line: self.line_number,
                    field: FIELDS[index],
                    value: text.to_owned(),
                })?;
        }
        if count != values.len() {
            return Err(ImuCsvError::FieldCount {
                file: self.file.clone(),
                line: self.line_number,
                found: count,
            });
        }
        let t_s = values[0];
        if let Some(previous_t_s) = self.previous_t_s.filter(|&previous| t_s < previous) {
            return Err(ImuCsvError::TimeNotIncreasing {
                file: self.file.clone(),
                line: self.line_number,
                t_s,
                previous_t_s,
            });
        }
        self.previous_t_s = Some(t_s);
        Ok(Some(CsvSample {
            t_s,
            accel_mps2: [values[1] as f32, values[2] as f32, values[3] as f32],
            gyro_radps: [values[4] as f32, values[5] as f32, values[6] as f32],
        }))
    }
}

/// Writes the header line.
pub fn write_imu_csv_header(out: &mut impl Write) -> io::Result<()> {
    writeln!(out, "{IMU_CSV_HEADER}")
}

/// Writes one sample line.
pub fn write_imu_csv_row(out: &mut impl Write, sample: &CsvSample) -> io::Result<()> {
    let [ax, ay, az] = sample.accel_mps2;
    let [gx, gy, gz] = sample.gyro_radps;
    writeln!(out, "{},{ax},{ay},{az},{gx},{gy},{gz}", sample.t_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn read_all(text: &str) -> Result<Vec<CsvSample>, ImuCsvError> {
        let mut reader = ImuCsvReader::new(text.as_bytes(), "imu.csv")?;
        let mut samples = Vec::new();
        while let Some(sample) = reader.next_sample()? {
            samples.push(sample);
        }
        Ok(samples)
    }

    #[test]
    fn written_samples_read_back() {
        let mut out = Vec::new();
        write_imu_csv_header(&mut out).unwrap();
        let sample = CsvSample {
            t_s: 0.005,
            accel_mps2: [-3.35, 0.0, 9.22],
            gyro_radps: [0.0, -0.5, 0.0],
        };
        write_imu_csv_row(&mut out, &sample).unwrap();
        out.extend_from_slice(b"\n");
        assert_eq!(
            read_all(std::str::from_utf8(&out).unwrap()).unwrap(),
            [sample]
        );
    }

    #[test]
    fn errors_name_the_line_and_field() {
        let header = "t_s,ax,ay,az\n";
        assert_eq!(
            read_all(header).unwrap_err().to_string(),
            "imu.csv:1: header is \"t_s,ax,ay,az\", expected \"t_s,ax,ay,az,gx,gy,gz\""
        );
        let text = "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0,0\n0.1,0,0,9.8,0,x,0\n";
        assert_eq!(
            read_all(text).unwrap_err().to_string(),
            "imu.csv:3: field gy is \"x\", expected a finite number"
        );
        let text = "t_s,ax,ay,az,gx,gy,gz\n0,0,0,9.8,0,0\n";
        assert_eq!(
            read_all(text).unwrap_err().to_string(),
            "imu.csv:2: 6 fields, expected 7 (t_s,ax,ay,az,gx,gy,gz)"
        );
        let text = "t_s,ax,ay,az,gx,gy,gz\n1,0,0,9.8,0,0,0\n0.5,0,0,9.8,0,0,0\n";
        assert!(matches!(
            read_all(text).unwrap_err(),
            ImuCsvError::TimeNotIncreasing { line: 3, .. }
        ));
    }
}
