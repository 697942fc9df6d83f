//! The shipped DimRad profile and a real SDK 2.1 visualizer configuration,
//! through the public API.

use dimrad_core::radar_config::RadarConfig;

const SHIPPED: &str = include_str!("../../../config/iwr1642_dimrad.cfg");

/// SDK 2.1 mmWave visualizer, IWR1642, best range resolution, 100 ms frames.
const SDK21_VISUALIZER: &str = "\
sensorStop
flushCfg
dfeDataOutputMode 1
channelCfg 15 3 0
adcCfg 2 1
adcbufCfg -1 0 0 1 0
profileCfg 0 77 429 7 57.14 0 0 70 1 256 5209 0 0 30
chirpCfg 0 0 0 0 0 0 0 1
chirpCfg 1 1 0 0 0 0 0 2
frameCfg 0 1 16 0 100 1 0
lowPower 0 1
guiMonitor -1 1 1 0 0 0 1
cfarCfg -1 0 0 8 4 4 0 5120
cfarCfg -1 1 0 4 2 3 0 5120
peakGrouping -1 1 1 1 1 255
multiObjBeamForming -1 1 0.5
clutterRemoval -1 0
calibDcRangeSig -1 0 -5 8 256
extendedMaxVelocity -1 0
bpmCfg -1 0 0 1
lvdsStreamCfg -1 0 0 0
nearFieldCfg -1 0 0 0
compRangeBiasAndRxChanPhase 0.0 1 0 1 0 1 0 1 0 1 0 1 0 1 0 1 0
measureRangeBiasAndRxChanPhase 0 1.5 0.2
CQRxSatMonitor 0 3 5 123 0
CQSigImgMonitor 0 127 4
analogMonitor 1 1
sensorStart
";

#[test]
fn shipped_profile_reproduces_table_one() {
    let cfg = RadarConfig::parse(SHIPPED, "config/iwr1642_dimrad.cfg").unwrap();
    let d = cfg.derived();
    assert!((d.range_resolution_m * 100.0 - 4.17).abs() < 0.01, "{d:?}");
    assert!((d.max_range_m - 6.0).abs() < 1e-9, "{d:?}");
    assert!((d.sampled_bandwidth_hz - 3.6e9).abs() < 1.0, "{d:?}");
    assert!((d.chirp_period_s - 64e-6).abs() < 1e-12, "{d:?}");
    assert!(
        (d.velocity_resolution_paper_mps - 3.8).abs() < 0.05,
        "{d:?}"
    );
    assert!((d.velocity_resolution_tdm_mps - 1.9).abs() < 0.05, "{d:?}");
    assert_eq!(d.virtual_antennas, 8);
    assert!((d.angular_resolution_deg - 12.75).abs() < 0.01, "{d:?}");
    assert_eq!(d.samples_per_chirp, 144);
    assert_eq!(d.loops, 8);
    assert_eq!(d.chirps_per_frame, 16);
    assert_eq!(d.raw_frame_bytes, 36_864);
    assert!((d.frame_period_s - 0.1).abs() < 1e-12);
    assert!((d.sweep_end_frequency_hz - 80.975e9).abs() < 1e3);
    assert_eq!(cfg.tx_order(), &[0, 1]);
}

#[test]
fn shipped_profile_is_sent_as_written() {
    let cfg = RadarConfig::parse(SHIPPED, "config/iwr1642_dimrad.cfg").unwrap();
    let expected: Vec<(usize, &str)> = SHIPPED
        .lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty() && !l.starts_with('%'))
        .map(|(i, l)| (i + 1, l.trim()))
        .collect();
    let commands: Vec<(usize, &str)> = cfg
        .commands()
        .iter()
        .map(|c| (c.line, c.text.as_str()))
        .collect();
    assert_eq!(commands, expected);
    assert_eq!(commands.first().unwrap().1, "sensorStop");
    assert_eq!(commands.last().unwrap().1, "sensorStart");
    let lvds = cfg
        .commands()
        .iter()
        .find(|c| c.text.starts_with("lvdsStreamCfg"));
    assert_eq!(lvds.unwrap().text, "lvdsStreamCfg -1 0 1 0");
}

#[test]
fn sdk21_visualizer_config_parses_with_warnings() {
    let cfg = RadarConfig::parse(SDK21_VISUALIZER, "sdk21.cfg").unwrap();
    let d = cfg.derived();
    assert_eq!(d.samples_per_chirp, 256);
    assert_eq!(d.loops, 16);
    assert_eq!(d.chirps_per_frame, 32);
    assert_eq!(d.virtual_antennas, 8);
    let warned: Vec<&str> = cfg.warnings().iter().map(|w| w.command.as_str()).collect();
    for command in [
        "lowPower",
        "peakGrouping",
        "clutterRemoval",
        "lvdsStreamCfg",
        "analogMonitor",
    ] {
        assert!(
            warned.contains(&command),
            "no warning for {command}: {warned:?}"
        );
    }
    for command in ["guiMonitor", "cfarCfg", "profileCfg", "sensorStart"] {
        assert!(
            !warned.contains(&command),
            "unexpected warning for {command}"
        );
    }
    assert_eq!(cfg.commands().len(), SDK21_VISUALIZER.lines().count());
}

#[test]
fn derived_json_has_the_conventions_keys() {
    let cfg = RadarConfig::parse(SHIPPED, "config/iwr1642_dimrad.cfg").unwrap();
    let json = serde_json::to_value(cfg.derived()).unwrap();
    for key in [
        "sampled_bandwidth_hz",
        "range_resolution_m",
        "max_range_m",
        "chirp_period_s",
        "velocity_resolution_paper_mps",
        "velocity_resolution_tdm_mps",
        "virtual_antennas",
        "angular_resolution_deg",
        "samples_per_chirp",
        "loops",
        "chirps_per_frame",
        "frame_period_s",
        "raw_frame_bytes",
    ] {
        assert!(
            json.get(key).is_some_and(|v| v.is_number()),
            "missing {key}"
        );
    }
    assert_eq!(json["raw_frame_bytes"], 36_864);
}

#[test]
fn the_shipped_profile_has_the_table_i_raw_frame_layout() {
    let cfg = dimrad_core::radar_config::RadarConfig::parse(
        include_str!("../../../config/iwr1642_dimrad.cfg"),
        "config/iwr1642_dimrad.cfg",
    )
    .unwrap();
    let layout = cfg.raw_frame_layout().unwrap();
    assert_eq!(layout.samples_per_chirp(), 144);
    assert_eq!(layout.rx_channels(), 4);
    assert_eq!(layout.tx_channels(), 2);
    assert_eq!(layout.loops(), 8);
    assert_eq!(layout.frame_bytes() as u64, cfg.derived().raw_frame_bytes);
}
