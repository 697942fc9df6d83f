//! `dimrad sim`: recordings and datasets that the project's own readers
//! (`dimrad cfg`, `dimrad adc`) accept, with plausible levels and no clipping.

use dimrad_system_tests::dimrad;

#[test]
fn a_simulated_recording_reads_back_with_dimrad_adc() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("approach");
    let sim = dimrad(&[
        "sim",
        "recording",
        "--out",
        out.to_str().unwrap(),
        "--depth-cm",
        "28",
        "--height-cm",
        "17",
        "--seed",
        "5",
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    let cfg = out.join("radar.cfg");
    assert_eq!(dimrad(&["cfg", cfg.to_str().unwrap()]).code, 0);
    let adc = dimrad(&[
        "adc",
        out.join("adc_data.bin").to_str().unwrap(),
        "--cfg",
        cfg.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(adc.code, 0, "{}", adc.stderr);
    let lines = adc.json_lines();
    let summary = &lines.last().unwrap()["summary"];
    let frames = summary["frames"].as_u64().unwrap();
    assert!(
        (25..=60).contains(&frames),
        "an approach of about 4 s at 10 Hz: {frames}"
    );
    assert_eq!(
        summary["clipped_samples"], 0,
        "no clipping at the default SNR"
    );
    assert_eq!(summary["partial_frame_bytes"], 0);
    for rms in summary["mean_rms_per_channel"].as_array().unwrap() {
        let rms = rms.as_f64().unwrap();
        assert!(
            (20.0..5000.0).contains(&rms),
            "mean RMS {rms} counts: above the noise, far below full scale"
        );
    }
    let meta = std::fs::read_to_string(out.join("meta.toml")).unwrap();
    assert!(
        meta.contains("depth_cm = 28.0") && meta.contains("height_cm = 17.0"),
        "{meta}"
    );
}

#[test]
fn a_simulated_test_split_is_a_dataset_of_readable_recordings() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("test-split");
    let sim = dimrad(&[
        "sim",
        "dataset",
        "--out",
        out.to_str().unwrap(),
        "--split",
        "test",
        "--seed",
        "2",
        "--recordings",
        "1",
        "--frames",
        "3",
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    let recordings = dimrad_recording::find_recordings(&out).unwrap();
    assert_eq!(
        recordings.len(),
        40,
        "40 test staircases, one recording each"
    );
    for recording in &recordings {
        let opened = dimrad_recording::Recording::open(recording).unwrap();
        assert!(opened.adc_data.is_some() && opened.imu_csv.is_some());
        assert!(opened.meta.truth.is_some());
    }
}

#[test]
fn a_split_under_other_scattering_keeps_its_approaches_and_changes_only_that() {
    let dir = tempfile::tempdir().unwrap();
    let split = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "sim",
            "dataset",
            "--out",
            out.to_str().unwrap(),
            "--split",
            "validation",
            "--seed",
            "4",
            "--frames",
            "1",
        ];
        args.extend_from_slice(extra);
        let sim = dimrad(&args);
        (out, sim)
    };
    let ghosts = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/sim/no-floor-ghosts.toml"
    );
    let (drawn, sim) = split("drawn", &[]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    let (without, sim) = split("without", &["--scattering", ghosts]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    // sim.toml: every parameter of the approach, one line each.
    let params = |dir: &std::path::Path| -> (Vec<String>, Vec<String>) {
        std::fs::read_to_string(dir.join("sim.toml"))
            .unwrap()
            .lines()
            .map(str::to_string)
            .partition(|line| line.starts_with("floor_reflection = "))
    };
    let recordings = dimrad_recording::find_recordings(&drawn).unwrap();
    assert_eq!(recordings.len(), 40);
    for recording in &recordings {
        let name = recording.file_name().unwrap();
        let (drawn_floor, drawn_rest) = params(recording);
        let (floor, rest) = params(&without.join(name));
        assert_eq!(floor, ["floor_reflection = 0.0"], "{name:?}");
        assert_ne!(drawn_floor, floor, "{name:?}");
        assert_eq!(
            drawn_rest, rest,
            "{name:?}: the same approach but for the floor"
        );
    }

    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "floor_reflectivity = 0.2\n").unwrap();
    let (out, sim) = split("bad", &["--scattering", bad.to_str().unwrap()]);
    assert_eq!(sim.code, dimrad::EXIT_FAILURE);
    assert!(
        sim.stderr.contains("bad.toml") && sim.stderr.contains("floor_reflectivity"),
        "{}",
        sim.stderr
    );
    assert!(!out.exists(), "nothing is written");
}

#[test]
fn a_recording_s_sim_toml_is_valid_toml_and_writes_the_same_recording_again() {
    let dir = tempfile::tempdir().unwrap();
    let first = dir.path().join("first");
    let again = dir.path().join("again");
    // A seed beyond TOML's signed 64-bit integers.
    let seed = (u64::MAX - 12).to_string();
    let sim = dimrad(&[
        "sim",
        "recording",
        "--out",
        first.to_str().unwrap(),
        "--seed",
        &seed,
        "--frames",
        "2",
        "--height-cm",
        "18.5",
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    let provenance = std::fs::read_to_string(first.join("sim.toml")).unwrap();
    let table: toml::Table = toml::from_str(&provenance).expect("sim.toml is valid TOML");
    assert_eq!(table["seed"].as_str(), Some(seed.as_str()));
    let sim = dimrad(&[
        "sim",
        "recording",
        "--out",
        again.to_str().unwrap(),
        "--params",
        first.join("sim.toml").to_str().unwrap(),
    ]);
    assert_eq!(sim.code, 0, "{}", sim.stderr);
    for file in [
        "adc_data.bin",
        "imu.csv",
        "truth.jsonl",
        "meta.toml",
        "sim.toml",
    ] {
        assert!(
            std::fs::read(first.join(file)).unwrap() == std::fs::read(again.join(file)).unwrap(),
            "{file} differs"
        );
    }
    std::fs::write(dir.path().join("bad.toml"), "seed = \"-3\"\n[params]\n").unwrap();
    let bad = dimrad(&[
        "sim",
        "recording",
        "--out",
        dir.path().join("bad").to_str().unwrap(),
        "--params",
        dir.path().join("bad.toml").to_str().unwrap(),
    ]);
    assert_eq!(bad.code, dimrad::EXIT_FAILURE);
    assert!(
        bad.stderr.contains("bad.toml") && bad.stderr.contains("seed"),
        "{}",
        bad.stderr
    );
}
