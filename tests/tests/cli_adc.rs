//! `dimrad adc`: per-frame statistics of a raw capture written with the
//! DCA1000 layout, including clipping and a trailing partial frame.

use dimrad_core::dca1000::{AdcFileWriter, RawCube};
use dimrad_core::radar_config::RadarConfig;
use dimrad_system_tests::{dimrad, repo_path};
use num_complex::Complex;

#[test]
fn levels_clipping_and_a_partial_frame_are_reported() {
    let cfg_path = repo_path("config/iwr1642_dimrad.cfg");
    let config =
        RadarConfig::parse(&std::fs::read_to_string(&cfg_path).unwrap(), &cfg_path).unwrap();
    let layout = config.raw_frame_layout().unwrap();
    let mut cube = RawCube::new(layout);
    let mut writer = AdcFileWriter::new(Vec::new(), layout);
    for frame in 0..3i16 {
        // Virtual channel k carries a constant of magnitude 100·(k + 1) (3-4-5 triangles).
        for loop_index in 0..layout.loops() {
            for k in 0..layout.virtual_channels() {
                let scale = 20 * (k as i16 + 1);
                cube.virtual_channel_mut(loop_index, k)
                    .fill(Complex::new(3 * scale, -4 * scale));
            }
        }
        // Frame 1 has two clipped values in one sample.
        if frame == 1 {
            *cube.sample_mut(0, 0, 0) = Complex::new(i16::MAX, i16::MIN);
        }
        writer.write_frame(&cube).unwrap();
    }
    let mut bytes = writer.into_inner();
    bytes.extend_from_slice(&[0u8; 1000]);
    let dir = tempfile::tempdir().unwrap();
    let adc_path = dir.path().join("adc_data.bin");
    std::fs::write(&adc_path, &bytes).unwrap();

    let out = dimrad(&[
        "adc",
        adc_path.to_str().unwrap(),
        "--cfg",
        &cfg_path,
        "--json",
    ]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let lines = out.json_lines();
    assert_eq!(lines.len(), 4);
    for (index, line) in lines[..3].iter().enumerate() {
        assert_eq!(line["frame"], index);
        assert!((line["t_s"].as_f64().unwrap() - 0.1 * index as f64).abs() < 1e-9);
        let rms = line["rms_per_channel"].as_array().unwrap();
        assert_eq!(rms.len(), 8);
        if index != 1 {
            for (k, value) in rms.iter().enumerate() {
                assert!((value.as_f64().unwrap() - 100.0 * (k + 1) as f64).abs() < 1e-9);
            }
        }
    }
    assert_eq!(lines[0]["clipped_samples"], 0);
    assert_eq!(lines[1]["clipped_samples"], 2);
    let summary = &lines[3]["summary"];
    assert_eq!(summary["frames"], 3);
    assert_eq!(summary["partial_frame_bytes"], 1000);
    assert_eq!(summary["clipped_samples"], 2);
    assert!(
        out.stderr
            .contains("trailing partial frame of 1000 bytes (a frame is 36864) ignored"),
        "{}",
        out.stderr
    );

    let table = dimrad(&["adc", adc_path.to_str().unwrap(), "--cfg", &cfg_path]);
    assert!(
        table
            .stdout
            .contains("3 complete frames (144 samples × 4 RX × 16 chirps), 1 partial"),
        "{}",
        table.stdout
    );
}

#[test]
fn a_capture_without_its_cfg_is_a_usage_error() {
    assert_eq!(dimrad(&["adc", "adc_data.bin"]).code, dimrad::EXIT_USAGE);
}
