use super::*;
use proptest::prelude::*;

/// The Table I profile; line numbers: channelCfg 2, adcCfg 3, profileCfg 4,
/// chirpCfg 5 and 6, frameCfg 7.
const BASE: &str = "\
% base
channelCfg 15 3 0
adcCfg 2 1
profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 2
frameCfg 0 1 8 0 100 1 0
";

const FILE: &str = "config/x.cfg";

/// BASE with the line starting with `prefix` replaced by `line` (removed if empty).
fn with(prefix: &str, line: &str) -> String {
    let mut found = false;
    let text: String = BASE
        .lines()
        .filter_map(|l| {
            if !found && l.starts_with(prefix) {
                found = true;
                (!line.is_empty()).then(|| format!("{line}\n"))
            } else {
                Some(format!("{l}\n"))
            }
        })
        .collect();
    assert!(found, "no line starts with {prefix}");
    text
}

fn parse(text: &str) -> Result<RadarConfig, CfgError> {
    RadarConfig::parse(text, FILE)
}

fn error(text: &str) -> CfgError {
    match parse(text) {
        Ok(cfg) => panic!("expected an error, parsed {cfg:?}"),
        Err(e) => e,
    }
}

#[test]
fn base_parses() {
    let cfg = parse(BASE).unwrap();
    assert_eq!(cfg.tx_order(), &[0, 1]);
    assert_eq!(cfg.profile().num_adc_samples, 144);
    assert!(cfg.adcbuf().is_none());
    assert_eq!(*cfg.compensation(), RangeBiasRxPhaseComp::default());
    assert!(cfg.warnings().is_empty());
    assert_eq!(cfg.commands().len(), 6);
    assert_eq!(cfg.commands()[0].line, 2);
}

#[test]
fn wrong_argument_count_names_line_command_and_counts() {
    let e = error(&with(
        "profileCfg",
        "profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0",
    ));
    assert_eq!(
        e.to_string(),
        "config/x.cfg:4: profileCfg: expected 14 arguments, found 13"
    );
    assert_eq!(e.line, Some(4));
    assert_eq!(e.command, "profileCfg");
}

#[test]
fn cfar_takes_eight_or_nine_arguments() {
    let sdk2 = format!("{BASE}cfarCfg -1 0 0 8 4 4 0 5120\n");
    let sdk3 = format!("{BASE}cfarCfg -1 0 2 8 4 3 0 15.0 0\n");
    assert!(parse(&sdk2).is_ok());
    assert!(parse(&sdk3).is_ok());
    let e = error(&format!("{BASE}cfarCfg -1 0 2 8 4 3 0 15.0 0 1\n"));
    assert_eq!(
        e.to_string(),
        "config/x.cfg:8: cfarCfg: expected 8 or 9 arguments, found 10"
    );
}

#[test]
fn gui_monitor_takes_seven_arguments() {
    assert!(parse(&format!("{BASE}guiMonitor -1 1 1 0 0 0 1\n")).is_ok());
    let e = error(&format!("{BASE}guiMonitor -1 1 1 0 0 0\n"));
    assert!(matches!(e.kind, CfgErrorKind::ArgCount { found: 6, .. }));
}

#[test]
fn non_numeric_argument_is_named() {
    let e = error(&with(
        "profileCfg",
        "profileCfg 0 77 1x 5 53 0 0 75 1 144 3000 0 0 30",
    ));
    assert_eq!(
        e.to_string(),
        "config/x.cfg:4: profileCfg: argument 3 (idleTime us) \"1x\" is not a number"
    );
}

#[test]
fn fractional_count_is_not_an_integer() {
    let e = error(&with("frameCfg", "frameCfg 0 1 8.5 0 100 1 0"));
    assert_eq!(
        e.to_string(),
        "config/x.cfg:7: frameCfg: argument 3 (numLoops) \"8.5\" is not a non-negative integer"
    );
}

#[test]
fn nan_and_infinity_are_rejected() {
    for bad in ["NaN", "inf", "-infinity", "1e999"] {
        let e = error(&with(
            "profileCfg",
            &format!("profileCfg 0 77 11 5 53 0 0 {bad} 1 144 3000 0 0 30"),
        ));
        assert!(
            matches!(e.kind, CfgErrorKind::NotFinite { index: 8, .. }),
            "{bad}: {e}"
        );
    }
}

#[test]
fn unknown_profile_is_reported_at_the_chirp() {
    let e = error(&with("chirpCfg 1", "chirpCfg 1 1 3 0 0 0 0 2"));
    assert_eq!(e.kind, CfgErrorKind::UnknownProfile { profile_id: 3 });
    assert_eq!(e.line, Some(6));
}

#[test]
fn missing_commands_name_the_file() {
    for command in ["profileCfg", "channelCfg", "frameCfg", "adcCfg"] {
        let e = error(&with(command, ""));
        assert_eq!(e.kind, CfgErrorKind::Missing(command));
        assert_eq!(e.line, None);
        assert!(
            e.to_string()
                .starts_with(&format!("config/x.cfg: {command}: missing")),
            "{e}"
        );
    }
    let no_chirps = with("chirpCfg 0", "").replace("chirpCfg 1 1 0 0 0 0 0 2\n", "");
    assert_eq!(error(&no_chirps).kind, CfgErrorKind::Missing("chirpCfg"));
}

#[test]
fn frame_chirps_must_be_defined() {
    let e = error(&with("frameCfg", "frameCfg 0 2 8 0 100 1 0"));
    assert_eq!(
        e.kind,
        CfgErrorKind::ChirpNotDefined {
            index: 2,
            start: 0,
            end: 2
        }
    );
    assert_eq!(e.line, Some(7));
}

#[test]
fn sampling_window_must_fit_the_ramp() {
    // 6 us + 144 / 3 Msps = 54 us > 53 us.
    let e = error(&with(
        "profileCfg",
        "profileCfg 0 77 11 6 53 0 0 75 1 144 3000 0 0 30",
    ));
    assert!(matches!(e.kind, CfgErrorKind::SamplingWindow { .. }), "{e}");
    assert!(e.to_string().contains("54.000 us"), "{e}");
}

#[test]
fn sweep_must_stay_in_band() {
    for line in [
        "profileCfg 0 75 11 5 53 0 0 75 1 144 3000 0 0 30",
        "profileCfg 0 77 11 5 53 0 0 100 1 144 4000 0 0 30",
    ] {
        let e = error(&with("profileCfg", line));
        assert!(matches!(e.kind, CfgErrorKind::SweepOutOfBand { .. }), "{e}");
    }
}

#[test]
fn receivers_and_transmitters_must_be_enabled() {
    assert_eq!(
        error(&with("channelCfg", "channelCfg 0 3 0")).kind,
        CfgErrorKind::NoRx
    );
    assert_eq!(
        error(&with("channelCfg", "channelCfg 15 0 0")).kind,
        CfgErrorKind::NoTx {
            mask_name: "txChannelEn"
        }
    );
    assert_eq!(
        error(&with("chirpCfg 1", "chirpCfg 1 1 0 0 0 0 0 0")).kind,
        CfgErrorKind::NoTx {
            mask_name: "txEnable"
        }
    );
    let e = error(&with("channelCfg", "channelCfg 15 1 0"));
    assert_eq!(
        e.kind,
        CfgErrorKind::TxNotEnabled {
            chirp_mask: 2,
            channel_mask: 1
        }
    );
    assert_eq!(e.line, Some(6));
}

#[test]
fn one_transmitter_per_chirp() {
    let e = error(&with("chirpCfg 1", "chirpCfg 1 1 0 0 0 0 0 3"));
    assert_eq!(e.kind, CfgErrorKind::MultipleTx { mask: 3 });
}

#[test]
fn frame_period_must_hold_the_chirps() {
    // 16 chirps of 64 us need 1.024 ms.
    let e = error(&with("frameCfg", "frameCfg 0 1 8 0 1 1 0"));
    assert!(
        matches!(e.kind, CfgErrorKind::FramePeriodTooShort { chirps: 16, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("1.024 ms"), "{e}");
    assert!(parse(&with("frameCfg", "frameCfg 0 1 8 0 1.024 1 0")).is_ok());
}

#[test]
fn zero_samples_rate_and_loops_are_rejected() {
    let cases = [
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 0 3000 0 0 30",
            10,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 0 0 0 30",
            11,
        ),
        ("frameCfg", "frameCfg 0 1 0 0 100 1 0", 3),
    ];
    for (prefix, line, arg) in cases {
        let e = error(&with(prefix, line));
        assert!(
            matches!(e.kind, CfgErrorKind::InvalidValue { index, .. } if index == arg),
            "{e}"
        );
    }
}

#[test]
fn duplicates_and_overlaps_are_rejected() {
    let e = error(&format!("{BASE}frameCfg 0 1 8 0 100 1 0\n"));
    assert_eq!(e.kind, CfgErrorKind::Duplicate { first_line: 7 });
    let e = error(&format!(
        "{BASE}profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0 30\n"
    ));
    assert_eq!(
        e.kind,
        CfgErrorKind::DuplicateProfile {
            profile_id: 0,
            first_line: 4
        }
    );
    let e = error(&format!("{BASE}chirpCfg 0 1 0 0 0 0 0 1\n"));
    assert_eq!(
        e.kind,
        CfgErrorKind::ChirpOverlap {
            index: 0,
            first_line: 5
        }
    );
}

#[test]
fn reversed_ranges_are_rejected() {
    let e = error(&with("frameCfg", "frameCfg 1 0 8 0 100 1 0"));
    assert_eq!(e.kind, CfgErrorKind::ReversedRange { start: 1, end: 0 });
}

#[test]
fn frame_needs_one_profile() {
    let text = format!(
        "{}profileCfg 1 77 11 5 53 0 0 75 1 144 3000 0 0 30\n",
        with("chirpCfg 1", "chirpCfg 1 1 1 0 0 0 0 2")
    );
    let e = error(&text);
    assert_eq!(e.kind, CfgErrorKind::MixedProfiles { first: 0, other: 1 });
}

#[test]
fn only_frame_mode_is_supported() {
    assert!(parse(&format!("dfeDataOutputMode 1\n{BASE}")).is_ok());
    let e = error(&format!("dfeDataOutputMode 3\n{BASE}"));
    assert!(
        matches!(e.kind, CfgErrorKind::InvalidValue { index: 1, .. }),
        "{e}"
    );
}

#[test]
fn crlf_comments_and_blank_lines() {
    let text = format!("\r\n% comment\r\n   \r\n{}", BASE.replace('\n', "\r\n"));
    let cfg = parse(&text).unwrap();
    assert_eq!(cfg.commands()[0].line, 5);
    assert_eq!(cfg.commands()[0].text, "channelCfg 15 3 0");
    assert!(cfg.commands().iter().all(|c| !c.text.contains('\r')));
    // A last line ending in a bare '\r'.
    assert!(parse(&format!("{BASE}sensorStart\r")).is_ok());
}

#[test]
fn uninterpreted_commands_warn_and_are_kept() {
    let text = format!("{BASE}clutterRemoval -1 0\nfancyNewCmd 1 2\n");
    let cfg = parse(&text).unwrap();
    let warnings = cfg.warnings();
    assert_eq!(warnings.len(), 2);
    assert_eq!(
        (warnings[0].line, warnings[0].command.as_str()),
        (8, "clutterRemoval")
    );
    assert!(warnings[1].message.starts_with("unknown command"));
    assert_eq!(cfg.commands().last().unwrap().text, "fancyNewCmd 1 2");
}

#[test]
fn chirp_variations_warn() {
    let cfg = parse(&with("chirpCfg 1", "chirpCfg 1 1 0 1.5 0 0 0 2")).unwrap();
    assert_eq!(cfg.warnings()[0].command, "chirpCfg");
}

#[test]
fn adcbuf_and_adc_formats_must_agree_or_warn() {
    let agree = parse(&format!("{BASE}adcbufCfg -1 0 0 1 0\n")).unwrap();
    let adcbuf = agree.adcbuf().unwrap();
    assert!(adcbuf.output_complex && !adcbuf.interleaved && !adcbuf.sample_swap);
    assert!(agree.warnings().is_empty());
    let disagree = parse(&format!("{BASE}adcbufCfg -1 1 0 1 0\n")).unwrap();
    assert_eq!(disagree.warnings()[0].command, "adcbufCfg");
}

#[test]
fn real_sampling_halves_range_and_bytes() {
    let complex = parse(BASE).unwrap().derived();
    let real = parse(&with("adcCfg", "adcCfg 2 0")).unwrap().derived();
    assert!((real.max_range_m - complex.max_range_m / 2.0).abs() < 1e-12);
    assert_eq!(real.raw_frame_bytes * 2, complex.raw_frame_bytes);
}

#[test]
fn compensation_is_parsed() {
    let cfg = parse(&format!(
        "{BASE}compRangeBiasAndRxChanPhase 0.05 1 0 0 1 -1 0 0 -1 1 0 0 1 -1 0 0 -0.5\n"
    ))
    .unwrap();
    let comp = cfg.compensation();
    assert_eq!(comp.range_bias_m, 0.05);
    assert_eq!(comp.rx_channel_phase[1], Complex::new(0.0, 1.0));
    assert_eq!(comp.rx_channel_phase[7], Complex::new(0.0, -0.5));
}

#[test]
fn tx_order_follows_the_chirps() {
    let swapped = with("chirpCfg 0", "chirpCfg 0 0 0 0 0 0 0 2");
    let swapped = swapped.replace("chirpCfg 1 1 0 0 0 0 0 2", "chirpCfg 1 1 0 0 0 0 0 1");
    assert_eq!(parse(&swapped).unwrap().tx_order(), &[1, 0]);

    let one_tx = with("frameCfg", "frameCfg 0 0 16 0 100 1 0");
    let cfg = parse(&one_tx).unwrap();
    assert_eq!(cfg.tx_order(), &[0]);
    let derived = cfg.derived();
    assert_eq!(derived.virtual_antennas, 4);
    assert_eq!(derived.chirps_per_frame, 16);
    // One TX: the TDM resolution equals the paper's (up to c/λ).
    assert!(
        (derived.velocity_resolution_tdm_mps - derived.velocity_resolution_paper_mps).abs() < 1e-9
    );
}

proptest! {
    #[test]
    fn arbitrary_text_never_panics(lines in proptest::collection::vec("[ -~]{0,40}", 0..12)) {
        let _ = parse(&lines.join("\n"));
    }

    #[test]
    fn corrupted_base_never_panics(line in 0usize..7, word in 0usize..15, text in "[-0-9a-z.]{0,6}") {
        let corrupted: String = BASE
            .lines()
            .enumerate()
            .map(|(i, l)| {
                let mut words: Vec<&str> = l.split_whitespace().collect();
                if i == line && word < words.len() {
                    words[word] = &text;
                }
                words.join(" ") + "\n"
            })
            .collect();
        let _ = parse(&corrupted);
    }

    #[test]
    fn max_range_is_samples_times_resolution(
        samples in 16u32..=512,
        rate_ksps in 2000u32..=12_500,
        slope in 5.0f64..=100.0,
    ) {
        let window_us = f64::from(samples) * 1000.0 / f64::from(rate_ksps);
        let ramp_us = window_us + 6.0;
        prop_assume!(77.0 + slope * ramp_us / 1000.0 <= BAND_END_GHZ);
        let text = with(
            "profileCfg",
            &format!("profileCfg 0 77 100 5 {ramp_us} 0 0 {slope} 1 {samples} {rate_ksps} 0 0 30"),
        );
        let d = parse(&text).unwrap().derived();
        let expected = f64::from(samples) * d.range_resolution_m;
        prop_assert!((d.max_range_m - expected).abs() < 1e-9 * expected);
        prop_assert!(d.sampled_bandwidth_hz <= d.sweep_end_frequency_hz - d.start_frequency_hz + 1.0);
    }
}

#[test]
fn an_absurd_frame_period_is_refused_naming_the_line_and_the_field() {
    let e = error(&with("frameCfg", "frameCfg 0 1 8 0 1e300 1 0"));
    assert_eq!(
        e.to_string(),
        "config/x.cfg:7: frameCfg: argument 5 (framePeriodicity ms) is 1e300, expected 0.1 to 1342.17728 ms"
    );
}

#[test]
fn every_value_is_held_to_the_devices_limits() {
    // (line prefix, the line with one value just past the device's limit,
    // the argument named)
    let cases = [
        (
            "profileCfg",
            "profileCfg 4 77 11 5 53 0 0 75 1 144 3000 0 0 30",
            1,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 5243 5 53 0 0 75 1 144 3000 0 0 30",
            3,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 41 53 0 0 75 1 144 3000 0 0 30",
            4,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 5243 0 0 75 1 144 3000 0 0 30",
            5,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 31 0 75 1 144 3000 0 0 30",
            6,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 16777216 75 1 144 3000 0 0 30",
            7,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 101 1 144 3000 0 0 30",
            8,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 31 144 3000 0 0 30",
            9,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 1025 3000 0 0 30",
            10,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 12501 0 0 30",
            11,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 1999 0 0 30",
            11,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 3000 4 0 30",
            12,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 4 30",
            13,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0 54",
            14,
        ),
        (
            "profileCfg",
            "profileCfg 0 77 11 5 53 0 0 75 1 144 3000 0 0 256",
            14,
        ),
        ("chirpCfg 0", "chirpCfg 0 0 4 0 0 0 0 1", 3),
        ("chirpCfg 0", "chirpCfg 0 0 0 451 0 0 0 1", 4),
        ("chirpCfg 0", "chirpCfg 0 0 0 0 3042 0 0 1", 5),
        ("chirpCfg 0", "chirpCfg 0 0 0 0 0 41 0 1", 6),
        ("chirpCfg 0", "chirpCfg 0 0 0 0 0 0 -1 1", 7),
        ("frameCfg", "frameCfg 0 1 8 65536 100 1 0", 4),
        ("frameCfg", "frameCfg 0 1 8 0 1342.2 1 0", 5),
        ("frameCfg", "frameCfg 0 1 8 0 0.05 1 0", 5),
        ("frameCfg", "frameCfg 0 1 8 0 100 1 21475", 7),
    ];
    for (prefix, line, arg) in cases {
        let e = error(&with(prefix, line));
        assert!(
            matches!(e.kind, CfgErrorKind::InvalidValue { index, .. } if index == arg),
            "{line}: {e}"
        );
    }
    let e = error(&format!("{BASE}adcbufCfg -1 0 0 1 9\n"));
    assert!(
        matches!(e.kind, CfgErrorKind::InvalidValue { index: 5, .. }),
        "{e}"
    );
    let e = error(&format!("{BASE}adcbufCfg 4 0 0 1 0\n"));
    assert!(
        matches!(e.kind, CfgErrorKind::InvalidValue { index: 1, .. }),
        "{e}"
    );
    let comp = "compRangeBiasAndRxChanPhase 0.0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0";
    assert!(parse(&format!("{BASE}{comp}\n")).is_ok());
    let e = error(&format!("{BASE}{}\n", comp.replacen("0.0 1", "0.0 2", 1)));
    assert!(
        matches!(e.kind, CfgErrorKind::InvalidValue { index: 2, .. }),
        "{e}"
    );
    let e = error(&format!("{BASE}{}\n", comp.replacen("0.0", "11", 1)));
    assert!(
        matches!(e.kind, CfgErrorKind::InvalidValue { index: 1, .. }),
        "{e}"
    );
    // The limits themselves are accepted.
    let edge = "profileCfg 0 76 5242.87 0 53 30 16777215 75 -30 144 3000 3 3 52";
    assert!(
        parse(&with("profileCfg", edge)).is_ok(),
        "{:?}",
        parse(&with("profileCfg", edge))
    );
    assert!(parse(&with(
        "frameCfg",
        "frameCfg 0 1 8 65535 1342.17728 2 21474.83648"
    ))
    .is_ok());
}
