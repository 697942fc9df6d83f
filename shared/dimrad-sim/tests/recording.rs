//! Whole simulations: occlusion end to end, recordings that parse back with
//! the project's own readers, determinism, and a small dataset.

use std::fs;
use std::path::PathBuf;

use dimrad_core::dca1000::{AdcFileReader, RawCube};
use dimrad_core::radar_config::RadarConfig;
use dimrad_recording::imu_csv::read_imu_csv;
use dimrad_recording::Recording;
use dimrad_sim::dataset::{write_dataset, DatasetOptions, Split};
use dimrad_sim::gait::Gait;
use dimrad_sim::params::SimParams;
use dimrad_sim::radar::{AdcSynthesizer, Echo};
use dimrad_sim::recording::write_recording;
use dimrad_sim::scene::{CornerKind, ScattererKind};
use dimrad_sim::simulation::{FrameTruth, Simulation, DEFAULT_CFG};
use num_complex::Complex;
use rand::SeedableRng;

/// A fresh directory under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> TempDir {
        let path = std::env::temp_dir().join(format!("dimrad-sim-{}-{name}", std::process::id()));
        let _ = fs::remove_dir_all(&path);
        TempDir(path)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = fs::remove_dir_all(&self.0);
    }
}

/// Only the concave corners scatter (1 m² each), without fluctuation or
/// noise; the radar stays at `radar_height_m` with the tibia vertical.
fn corners_only(radar_height_m: f64) -> SimParams {
    let mut params = SimParams::default();
    let s = &mut params.scattering;
    s.nosing_rcs_m2 = 0.0;
    s.corner_rcs_m2 = 1.0;
    s.riser_rcs_per_m = 0.0;
    s.tread_rcs_per_m = 0.0;
    s.floor_rcs_per_m = 0.0;
    s.floor_reflection = 0.0;
    s.corner_rcs_spread_db = 0.0;
    s.corner_k_factor = f64::INFINITY;
    params.stairs.side_wall_offset_m = None;
    params.walker.mount_height_m = radar_height_m;
    params.walker.amplitude_scale = 0.0;
    params.walker.foot_clearance_m = 0.0;
    params.walker.start_distance_m = 1.5;
    params.walker.frames = Some(1);
    params.radar.thermal_noise = false;
    params
}

#[test]
fn occluded_corners_contribute_nothing() {
    // 12 cm up, every concave corner above the floor hides behind a nosing.
    let params = corners_only(0.12);
    let mut sim = Simulation::new(DEFAULT_CFG, "default", &params, 1).unwrap();
    let mut simulated = sim.new_cube();
    let truth = sim.next_frame(&mut simulated).unwrap();
    let visible_concave: Vec<_> = truth
        .corners
        .iter()
        .filter(|c| c.visible && c.kind == CornerKind::Concave)
        .map(|c| c.step)
        .collect();
    assert_eq!(visible_concave, [1]);

    // The same frame synthesized from the first concave corner alone.
    let first = sim
        .scene()
        .scatterers()
        .iter()
        .find(|s| s.kind == ScattererKind::Corner(CornerKind::Concave))
        .unwrap();
    let config = RadarConfig::parse(DEFAULT_CFG, "default").unwrap();
    let mut synthesizer = AdcSynthesizer::new(&config, &params.radar).unwrap();
    let mut alone = RawCube::new(synthesizer.layout());
    let echo = Echo {
        position_m: first.position_m,
        velocity_mps: [0.0; 3],
        amplitude: Complex::from_polar(1.0, first.phase_rad),
    };
    let gait = Gait::new(&params.walker).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    synthesizer.synthesize(0.0, &gait, &[echo], &mut rng, &mut alone);
    assert_eq!(simulated, alone);

    // Raised to 45 cm, the hidden corners appear and change the signal.
    let mut raised = Simulation::new(DEFAULT_CFG, "default", &corners_only(0.45), 1).unwrap();
    let mut cube = raised.new_cube();
    let truth = raised.next_frame(&mut cube).unwrap();
    let concave = truth
        .corners
        .iter()
        .filter(|c| c.visible && c.kind == CornerKind::Concave);
    // All but the fourth, which is above the radar, behind the third nosing.
    assert_eq!(concave.count(), 3);
    assert_ne!(cube, alone);
}

fn short_recording() -> SimParams {
    let mut params = SimParams::default();
    params.walker.frames = Some(4);
    params.person = Some(Default::default());
    params
}

#[test]
fn a_recording_parses_back_with_plausible_levels() {
    let dir = TempDir::new("parse-back");
    let summary = write_recording(&dir.0, DEFAULT_CFG, &short_recording(), 3).unwrap();
    assert_eq!(
        (summary.frames, summary.imu_samples, summary.clipped_values),
        (4, 80, 0)
    );

    let cfg_text = fs::read_to_string(dir.0.join("radar.cfg")).unwrap();
    assert_eq!(cfg_text, DEFAULT_CFG);
    let config = RadarConfig::parse(&cfg_text, "radar.cfg").unwrap();
    let layout = config.raw_frame_layout().unwrap();
    let adc = fs::read(dir.0.join("adc_data.bin")).unwrap();
    let mut reader = AdcFileReader::new(&adc[..], layout, config.derived().frame_period_s);
    let mut cube = RawCube::new(layout);
    let mut frames = 0;
    while reader.next_frame(&mut cube).unwrap().is_some() {
        frames += 1;
        for k in 0..layout.virtual_channels() {
            let values: Vec<_> = (0..layout.loops())
                .flat_map(|l| cube.virtual_channel(l, k).to_vec())
                .collect();
            let rms = (values
                .iter()
                .map(|v| f64::from(v.re).powi(2) + f64::from(v.im).powi(2))
                .sum::<f64>()
                / values.len() as f64)
                .sqrt();
            // Above the 20-count noise floor, far below full scale.
            assert!(
                (25.0..3000.0).contains(&rms),
                "frame {frames} channel {k}: rms {rms}"
            );
        }
    }
    assert_eq!((frames, reader.trailing_partial_bytes()), (4, 0));

    let truth = fs::read_to_string(dir.0.join("truth.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = truth
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 4);
    assert_eq!(lines[1]["frame"], 1);
    assert_eq!(lines[0]["corners"].as_array().unwrap().len(), 8);
    let gamma_deg = lines[0]["gamma_deg"].as_f64().unwrap();
    assert!((-80.0..10.0).contains(&gamma_deg));

    // The first riser: its distance is the horizontal offset of its face,
    // and its concave corner lies on the floor line, h_r below the radar.
    let frames: Vec<FrameTruth> = truth
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    for frame in &frames {
        let distance_m = frame.distance_to_riser_m.unwrap();
        assert!((distance_m + frame.radar_position_m[0]).abs() < 1e-12);
        let riser = frame.first_riser.unwrap();
        assert_eq!((riser.concave.step, riser.nosing.step), (1, 1));
        assert_eq!(riser.concave.x_m, distance_m);
        assert_eq!(riser.nosing.x_m, distance_m);
        assert!((riser.concave.y_m + frame.radar_height_cm / 100.0).abs() < 1e-12);
        assert!((riser.nosing.y_m - riser.concave.y_m - 0.16).abs() < 1e-12);
        assert!((3.0..4.3).contains(&distance_m), "{distance_m}");
    }
    assert!(frames[3].distance_to_riser_m < frames[0].distance_to_riser_m);

    // The recording reads back through the project's own readers.
    let recording = Recording::open(&dir.0).unwrap();
    let imu_file = fs::File::open(recording.imu_csv.as_ref().unwrap()).unwrap();
    let samples: Vec<_> = read_imu_csv(std::io::BufReader::new(imu_file), "imu.csv")
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(samples.len(), 80);
    assert_eq!(samples[0].t_s, 0.0);
    assert!((samples[1].t_s - 0.005).abs() < 1e-12);

    assert_eq!(recording.meta.mount_height_cm, 45.0);
    assert_eq!(recording.meta.mount_tilt_deg, -20.0);
    let truth = recording.meta.truth.unwrap();
    assert_eq!((truth.depth_cm, truth.height_cm), (30.0, 16.0));
}

fn files(dir: &TempDir) -> Vec<(String, Vec<u8>)> {
    let mut entries: Vec<_> = fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| {
            let e = e.unwrap();
            (
                e.file_name().into_string().unwrap(),
                fs::read(e.path()).unwrap(),
            )
        })
        .collect();
    entries.sort();
    entries
}

#[test]
fn the_same_seed_gives_the_same_bytes() {
    let [a, b, c] = ["seed-a", "seed-b", "seed-c"].map(TempDir::new);
    let mut params = short_recording();
    params.walker.frames = Some(2);
    write_recording(&a.0, DEFAULT_CFG, &params, 11).unwrap();
    write_recording(&b.0, DEFAULT_CFG, &params, 11).unwrap();
    write_recording(&c.0, DEFAULT_CFG, &params, 12).unwrap();
    let (fa, fb, fc) = (files(&a), files(&b), files(&c));
    assert_eq!(fa.len(), 6);
    assert_eq!(fa, fb);
    let adc = |f: &[(String, Vec<u8>)]| {
        f.iter()
            .find(|(n, _)| n == "adc_data.bin")
            .unwrap()
            .1
            .clone()
    };
    assert_ne!(adc(&fa), adc(&fc));
}

#[test]
fn a_dataset_split_is_a_directory_of_recordings_with_a_manifest() {
    let dir = TempDir::new("dataset");
    let options = DatasetOptions {
        recordings_per_staircase: 1,
        frames: Some(1),
        ..DatasetOptions::default()
    };
    let mut calls = 0;
    let summary = write_dataset(
        &dir.0,
        DEFAULT_CFG,
        Split::Test,
        5,
        options,
        &mut |_, total, _| {
            assert_eq!(total, 40);
            calls += 1;
        },
    )
    .unwrap();
    assert_eq!(
        (summary.recordings, summary.frames, summary.clipped_values),
        (40, 40, 0)
    );
    assert_eq!(calls, 41);
    let manifest = fs::read_to_string(dir.0.join("dataset.jsonl")).unwrap();
    for line in manifest.lines() {
        let line: serde_json::Value = serde_json::from_str(line).unwrap();
        let name = line["recording"].as_str().unwrap();
        assert!(name.starts_with("env-test-"), "{name}");
        assert!(line["staircase"]["scattering"]["nosing_k_factor"].is_number());
        assert!(dir.0.join(name).join("adc_data.bin").is_file());
        assert!(dir.0.join(name).join("meta.toml").is_file());
    }
}

#[test]
fn scattering_overrides_replace_only_their_keys_and_are_checked() {
    use dimrad_sim::params::{ScatteringOverrideError, ScatteringParams};
    let drawn = ScatteringParams {
        floor_reflection: 0.6,
        nosing_k_factor: f64::INFINITY,
        ..ScatteringParams::default()
    };
    let table = |text: &str| -> toml::Table { toml::from_str(text).unwrap() };
    let merged = drawn
        .with_overrides(&table("floor_reflection = 0.0"))
        .unwrap();
    assert_eq!(
        merged,
        ScatteringParams {
            floor_reflection: 0.0,
            ..drawn.clone()
        }
    );
    assert_eq!(drawn.with_overrides(&toml::Table::new()).unwrap(), drawn);
    assert!(matches!(
        drawn.with_overrides(&table("floor_reflection = 1.5")),
        Err(ScatteringOverrideError::Invalid(e)) if e.field == "floor_reflection"
    ));
    for wrong in ["floor_reflectivity = 0.2", "floor_reflection = \"none\""] {
        assert!(
            matches!(
                drawn.with_overrides(&table(wrong)),
                Err(ScatteringOverrideError::Table(_))
            ),
            "{wrong}"
        );
    }
}
