//! The settings document as a whole: the shipped file, unknown sections
//! and keys, type errors and range errors, each named with its line.

use super::*;

fn error_of(text: &str) -> String {
    Settings::parse(text, "x.toml").unwrap_err().to_string()
}

#[test]
fn the_shipped_file_states_every_default() {
    let shipped = Settings::parse(DEFAULT_SETTINGS, "config/dimrad.toml").unwrap();
    let defaults = Settings::default();
    // [realtime] and [ipc] are written out; their keys are optional.
    assert_eq!(
        shipped.ipc.resolve(&Default::default()),
        defaults.ipc.resolve(&Default::default())
    );
    for service in RealtimeService::ALL {
        assert_eq!(
            shipped.realtime_settings(service),
            defaults.realtime_settings(service)
        );
    }
    assert_eq!(
        Settings {
            realtime: defaults.realtime,
            ipc: defaults.ipc.clone(),
            ..shipped
        },
        defaults
    );
}

#[test]
fn a_misspelt_section_is_named_with_the_valid_ones() {
    let error = error_of("[dsp]\nmax_targets = 8\n\n[dsq]\nmax_targets = 8\n");
    assert!(
        error.starts_with(
            "x.toml:4: [dsq]: unknown section `dsq`, expected one of `dsp`, `dimensioning`,"
        ),
        "{error}"
    );
    assert!(error.contains("`prosthesis_controller`"), "{error}");
}

#[test]
fn a_misspelt_subsection_is_named_below_its_section() {
    let error = error_of("[radar_reader.uartt]\ncli_baud = 9600\n");
    assert!(
        error.starts_with("x.toml:1: [radar_reader.uartt]: unknown section `uartt`"),
        "{error}"
    );
}

#[test]
fn a_key_error_names_its_own_section_and_line() {
    let error = error_of("[realtime]\nlock_memory = true\n\n[dsp_worker]\nmodel_file = \"x\"\n");
    assert!(
        error.starts_with(
            "x.toml:5: dsp_worker.model_file = \"x\": unknown field `model_file`, expected one of"
        ),
        "{error}"
    );
}

#[test]
fn a_value_of_the_wrong_type_keeps_its_line() {
    let error = error_of("[dimensioning]\n[dimensioning.tracking]\nwindow = \"many\"\n");
    assert!(
        error.starts_with("x.toml:3: dimensioning.tracking.window = \"many\": invalid type"),
        "{error}"
    );
}

#[test]
fn a_wait_strategy_not_offered_is_refused_with_its_line_and_the_ones_offered() {
    let error = error_of("[dsp_worker]\nwait_strategy = \"radar-event\"\n");
    assert!(
        error.starts_with("x.toml:2: dsp_worker.wait_strategy = \"radar-event\": "),
        "{error}"
    );
    assert!(
        error.contains("is not offered") && error.contains("\"event\" or \"time-triggered\""),
        "{error}"
    );
}

#[test]
fn a_toml_syntax_error_keeps_its_line() {
    let error = error_of("[dsp]\nmax_targets = = 3\n");
    assert!(error.starts_with("x.toml:2: "), "{error}");
}

#[test]
fn a_track_window_that_would_exhaust_memory_is_refused_with_its_line() {
    assert_eq!(
        error_of("# tracking\n[dimensioning.tracking]\nwindow = 1000000000\n"),
        "x.toml:3: dimensioning.tracking.window = 1000000000: expected 1 to 10000"
    );
}

#[test]
fn an_imu_history_beyond_memory_is_refused_not_aborted() {
    assert_eq!(
        error_of("[imu_history]\ncapacity = 10000000000\n"),
        "x.toml:2: imu_history.capacity = 10000000000: expected more than 0, at most 100000"
    );
}

#[test]
fn a_cfar_error_is_reported_once_under_its_section() {
    assert_eq!(
        error_of("[dsp.range_cfar]\nos_rank = 1.5\n"),
        "x.toml:2: dsp.range_cfar.os_rank = 1.5: expected 0 to 1"
    );
    assert_eq!(
        error_of("[dsp.range_cfar]\nthreshold_db = nan\n"),
        "x.toml:2: dsp.range_cfar.threshold_db = NaN: expected -100 to 100"
    );
}

#[test]
fn keys_of_every_process_are_range_checked() {
    for (text, key) in [
        ("[dsp]\nangle_fft_size = 3\n", "dsp.angle_fft_size"),
        ("[dsp]\nmax_targets = 0\n", "dsp.max_targets"),
        (
            "[dimensioning]\nmax_targets = 0\n",
            "dimensioning.max_targets",
        ),
        (
            "[dimensioning]\nmin_risers_per_frame = 1\n",
            "dimensioning.min_risers_per_frame",
        ),
        (
            "[dimensioning.tracking]\nwindow = 0\n",
            "dimensioning.tracking.window",
        ),
        (
            "[dimensioning.standards]\ndepth_min_cm = 40.0\n",
            "dimensioning.standards.depth_min_cm",
        ),
        (
            "[imu_filter]\ntime_constant_s = -1\n",
            "imu_filter.time_constant_s",
        ),
        (
            "[imu_filter]\ntime_constant_s = 0\n",
            "imu_filter.time_constant_s",
        ),
        ("[imu_history]\ncapacity = 0\n", "imu_history.capacity"),
        (
            "[dsp_worker]\nimu_timeout_ms = 0\n",
            "dsp_worker.imu_timeout_ms",
        ),
        (
            "[dsp_worker]\nimu_queue_capacity = 0\n",
            "dsp_worker.imu_queue_capacity",
        ),
        ("[sim]\nspeed = 0.0\n", "sim.speed"),
        ("[sim]\ndepth_cm = 1e300\n", "sim.depth_cm"),
        (
            "[radar_reader.uart]\ndata_timeout_ms = 0\n",
            "radar_reader.uart.data_timeout_ms",
        ),
        ("[imu_reader]\nbaud = 0\n", "imu_reader.baud"),
        (
            "[deadline_monitor]\nreport_interval_ms = 0\n",
            "deadline_monitor.report_interval_ms",
        ),
        (
            "[prosthesis_controller.realtime]\nfifo_priority = 100\n",
            "prosthesis_controller.realtime.fifo_priority",
        ),
    ] {
        let error = Settings::parse(text, "x.toml").unwrap_err();
        match &error {
            SettingsError::Invalid { location, setting } => {
                assert_eq!(setting.key, key, "{error}");
                assert_eq!(location.line, Some(2), "{error}");
            }
            other => panic!("{text}: {other}"),
        }
    }
}

#[test]
fn a_default_out_of_range_because_of_another_key_has_no_line() {
    let error = error_of("[dsp_worker]\nimu_timeout_ms = 400\n");
    assert_eq!(
        error,
        "x.toml: dsp_worker.max_frame_hold_ms = 300: expected 400 to 10000"
    );
}

#[test]
fn the_shared_sections_reach_the_readers() {
    let settings = Settings::parse(
        "[sim]\nseed = 9\n[imu_filter]\ntime_constant_s = 0.5\n",
        "x.toml",
    )
    .unwrap();
    assert_eq!(settings.radar_reader.sim.seed, 9);
    assert_eq!(settings.imu_reader.sim.seed, 9);
    assert_eq!(settings.imu_reader.filter.time_constant_s, 0.5);
}

#[test]
fn a_missing_settings_file_is_an_error_naming_it() {
    let error = LoadedSettings::load(Some(Path::new("/nonexistent/typo.toml"))).unwrap_err();
    assert!(matches!(error, SettingsError::Read { .. }));
    assert!(
        error
            .to_string()
            .starts_with("/nonexistent/typo.toml: cannot read the settings file"),
        "{error}"
    );
}

#[test]
fn a_given_settings_file_is_read_whole() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dimrad.toml");
    std::fs::write(&path, "[ipc]\nservice_prefix = \"bench\"\n").unwrap();
    let loaded = LoadedSettings::load(Some(&path)).unwrap();
    assert_eq!(loaded.path(), Some(path.as_path()));
    assert_eq!(loaded.settings.ipc.service_prefix.as_deref(), Some("bench"));
}
