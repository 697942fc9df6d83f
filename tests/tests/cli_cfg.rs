//! `dimrad cfg`: the shipped profile's Table I figures, JSON, and errors that
//! name the file and line.

use dimrad_system_tests::{dimrad, repo_path};

#[test]
fn the_shipped_profile_prints_the_papers_table_i() {
    let out = dimrad(&["cfg", &repo_path("config/iwr1642_dimrad.cfg")]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    for expected in [
        "range resolution      4.17 cm",
        "maximum range         6.0 m",
        "3.8 m/s (paper formula)",
        "virtual antennas      8",
        "angular resolution    12.7°",
        "samples per chirp     144",
        "chirps per frame      16",
        "raw frame             36864 bytes",
    ] {
        assert!(
            out.stdout.contains(expected),
            "missing {expected:?} in\n{}",
            out.stdout
        );
    }
    assert!(
        out.stderr.contains("lowPower (line"),
        "pass-through commands are warned about: {}",
        out.stderr
    );
}

#[test]
fn json_has_the_conventions_keys_in_si_units() {
    let out = dimrad(&["cfg", &repo_path("config/iwr1642_dimrad.cfg"), "--json"]);
    assert_eq!(out.code, 0, "{}", out.stderr);
    let lines = out.json_lines();
    assert_eq!(lines.len(), 1);
    let json = &lines[0];
    let number = |key: &str| {
        json[key]
            .as_f64()
            .unwrap_or_else(|| panic!("{key} missing"))
    };
    assert!((number("sampled_bandwidth_hz") - 3.6e9).abs() < 1e3);
    assert!((number("range_resolution_m") - 0.041_67).abs() < 1e-5);
    assert!((number("max_range_m") - 6.0).abs() < 1e-9);
    assert!((number("chirp_period_s") - 64e-6).abs() < 1e-12);
    assert!((number("velocity_resolution_paper_mps") - 3.80).abs() < 0.01);
    assert!((number("velocity_resolution_tdm_mps") - 1.90).abs() < 0.01);
    assert_eq!(number("virtual_antennas"), 8.0);
    assert!((number("angular_resolution_deg") - 12.75).abs() < 0.01);
    assert_eq!(number("samples_per_chirp"), 144.0);
    assert_eq!(number("loops"), 8.0);
    assert_eq!(number("chirps_per_frame"), 16.0);
    assert!((number("frame_period_s") - 0.1).abs() < 1e-12);
    assert_eq!(number("raw_frame_bytes"), 36_864.0);
}

#[test]
fn a_malformed_cfg_fails_with_file_line_and_command() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.cfg");
    let shipped = std::fs::read_to_string(repo_path("config/iwr1642_dimrad.cfg")).unwrap();
    let line_number = shipped
        .lines()
        .position(|line| line.starts_with("profileCfg"))
        .unwrap()
        + 1;
    let broken = shipped.replace("profileCfg 0 77 11 5 53", "profileCfg 0 77 1x 5 53");
    std::fs::write(&path, broken).unwrap();

    let out = dimrad(&["cfg", path.to_str().unwrap()]);
    assert_eq!(out.code, dimrad::EXIT_FAILURE);
    let expected = format!(
        "{}:{line_number}: profileCfg: argument 3 (idleTime us) \"1x\" is not a number",
        path.display()
    );
    assert!(out.stderr.contains(&expected), "{}", out.stderr);
    assert!(out.stdout.is_empty());
}

#[test]
fn a_profile_for_another_chip_is_rejected_clearly() {
    // A real xWR68xx configuration enables 3 TX, which the xWR16xx lacks.
    let out = dimrad(&[
        "cfg",
        &repo_path("tests/fixtures/tlv/sdk3_6_xwr68xx_3d.cfg"),
    ]);
    assert_eq!(out.code, dimrad::EXIT_FAILURE);
    assert!(
        out.stderr
            .contains(":39: channelCfg: argument 2 (txChannelEn) is 7"),
        "{}",
        out.stderr
    );
}

#[test]
fn a_missing_file_is_named() {
    let out = dimrad(&["cfg", "/nonexistent/radar.cfg"]);
    assert_eq!(out.code, dimrad::EXIT_FAILURE);
    assert!(out
        .stderr
        .contains("cannot read radar configuration /nonexistent/radar.cfg"));
}

#[test]
fn a_bad_command_line_is_a_usage_error_and_help_works() {
    assert_eq!(dimrad(&["cfg"]).code, dimrad::EXIT_USAGE);
    assert_eq!(dimrad(&["frobnicate"]).code, dimrad::EXIT_USAGE);
    let help = dimrad(&["cfg", "--help"]);
    assert_eq!(help.code, 0);
    assert!(help.stdout.contains("--json"));
}
