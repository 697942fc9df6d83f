//! `dimrad dsp RECORDING` end to end on a recording built in a temporary
//! directory: radar.cfg plus an adc_data.bin of hand-built frames.

use std::f64::consts::PI;
use std::path::PathBuf;

use dimrad_core::dca1000::{AdcFileWriter, RawCube};
use dimrad_core::radar_config::RadarConfig;
use num_complex::Complex;

const TABLE_I_CFG: &str = include_str!("../../../config/iwr1642_dimrad.cfg");

/// A fresh, empty directory for one test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dimrad-dsp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// One stationary point at `range_m`, `angle_deg` (conventions §2, c = 3e8
/// as the SDK scales ranges) in uniform noise of ±50 counts, so that the i16
/// rounding does not leave deterministic spurs above a zero noise floor.
fn point_cube(radar: &RadarConfig, range_m: f64, angle_deg: f64) -> RawCube {
    let layout = radar.raw_frame_layout().unwrap();
    let derived = radar.derived();
    let beat_hz = 2.0 * derived.slope_hz_per_s * range_m / 3.0e8;
    let mut cube = RawCube::new(layout);
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut noise = move || {
        // xorshift64: deterministic, no dependency.
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 100.0 - 50.0
    };
    for loop_index in 0..layout.loops() {
        for k in 0..layout.virtual_channels() {
            for (n, sample) in cube
                .virtual_channel_mut(loop_index, k)
                .iter_mut()
                .enumerate()
            {
                let phase = 2.0 * PI * beat_hz * n as f64 / derived.sample_rate_hz
                    + PI * k as f64 * angle_deg.to_radians().sin();
                let value = Complex::from_polar(2000.0, phase) + Complex::new(noise(), noise());
                *sample = Complex::new(value.re.round() as i16, value.im.round() as i16);
            }
        }
    }
    cube
}

/// A recording of `frames` identical frames and `extra_bytes` of a cut-off frame.
fn recording(name: &str, frames: usize, extra_bytes: usize) -> PathBuf {
    let dir = temp_dir(name);
    std::fs::write(dir.join("radar.cfg"), TABLE_I_CFG).unwrap();
    let radar = RadarConfig::parse(TABLE_I_CFG, "radar.cfg").unwrap();
    let cube = point_cube(&radar, 2.0, 10.0);
    let mut writer = AdcFileWriter::new(Vec::new(), cube.layout());
    for _ in 0..frames {
        writer.write_frame(&cube).unwrap();
    }
    let mut bytes = writer.into_inner();
    bytes.extend(std::iter::repeat_n(0u8, extra_bytes));
    std::fs::write(dir.join("adc_data.bin"), bytes).unwrap();
    dir
}

fn dimrad(args: &[&str]) -> (i32, String, String) {
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = dimrad::run(args.iter().copied(), &mut out, &mut err);
    (
        code,
        String::from_utf8(out).unwrap(),
        String::from_utf8(err).unwrap(),
    )
}

#[test]
fn json_lines_carry_each_frames_target_strongest_first() {
    let dir = recording("json", 3, 100);
    let (code, out, err) = dimrad(&["dimrad", "dsp", dir.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|line| serde_json::from_str(line).unwrap())
        .collect();
    assert_eq!(lines.len(), 3);
    assert!(
        out.starts_with(r#"{"frame":0,"targets":[{"range_m":"#),
        "{out}"
    );
    for (index, line) in lines.iter().enumerate() {
        assert_eq!(line["frame"], index);
        let targets = line["targets"].as_array().unwrap();
        let strongest = &targets[0];
        assert!(
            (strongest["range_m"].as_f64().unwrap() - 2.0).abs() < 0.01,
            "{line}"
        );
        assert!(
            (strongest["angle_deg"].as_f64().unwrap() - 10.0).abs() < 1.5,
            "{line}"
        );
        assert!(strongest["snr_db"].as_f64().unwrap() > 20.0, "{line}");
        let powers: Vec<f64> = targets
            .iter()
            .map(|t| t["power_db"].as_f64().unwrap())
            .collect();
        assert!(
            powers.windows(2).all(|pair| pair[0] >= pair[1]),
            "{powers:?}"
        );
    }
    assert!(err.contains("trailing partial frame of 100 bytes"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn the_table_is_readable_and_a_settings_file_is_honoured() {
    let dir = recording("table", 1, 0);
    let (code, out, err) = dimrad(&["dimrad", "dsp", dir.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("frame 0 at 0.000 s: "), "{out}");
    assert!(out.contains("range  2.000 m"), "{out}");
    assert!(err.is_empty(), "{err}");

    // A minimum range beyond the target hides it.
    let settings = dir.join("dimrad.toml");
    std::fs::write(&settings, "[dsp]\nmin_range_m = 3.0\n").unwrap();
    let (code, out, _) = dimrad(&[
        "dimrad",
        "dsp",
        dir.to_str().unwrap(),
        "--json",
        "--config",
        settings.to_str().unwrap(),
    ]);
    assert_eq!(code, 0);
    assert_eq!(out.trim(), r#"{"frame":0,"targets":[]}"#);
    std::fs::remove_dir_all(dir).unwrap();
}

#[test]
fn errors_name_the_file() {
    let dir = temp_dir("errors");
    let (code, _, err) = dimrad(&["dimrad", "dsp", dir.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("radar.cfg"), "{err}");

    std::fs::write(dir.join("radar.cfg"), TABLE_I_CFG).unwrap();
    let (code, _, err) = dimrad(&["dimrad", "dsp", dir.to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(err.contains("adc_data.bin"), "{err}");

    let settings = dir.join("bad.toml");
    std::fs::write(&settings, "[dsp]\nangle_fft_size = 4\n").unwrap();
    std::fs::write(dir.join("adc_data.bin"), []).unwrap();
    let (code, _, err) = dimrad(&[
        "dimrad",
        "dsp",
        dir.to_str().unwrap(),
        "--config",
        settings.to_str().unwrap(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("angle_fft_size is 4"), "{err}");
    std::fs::remove_dir_all(dir).unwrap();
}
