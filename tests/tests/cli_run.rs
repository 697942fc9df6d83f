//! `dimrad run`'s start-up checks, before any process starts, and
//! `dimrad layout`.

use dimrad_system_tests::dimrad;

#[test]
fn a_bad_setting_stops_the_start_up_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dimrad.toml");
    std::fs::write(&path, "[dsp_worker]\nmount_height_cm = -3.0\n").unwrap();
    let config = path.display().to_string();
    let run = dimrad(&["run", "--config", &config, "--model", ""]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr
            .contains(":2: dsp_worker.mount_height_cm = -3: expected more than 0, at most 500"),
        "{}",
        run.stderr
    );
    std::fs::write(&path, "[deadline_monitor.swing]\nend_to_end = 90.0\n").unwrap();
    let run = dimrad(&["run", "--config", &config]);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains("end_to_end"), "{}", run.stderr);
}

#[test]
fn a_bad_realtime_setting_stops_the_start_up_naming_the_section_and_key() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dimrad.toml");
    let config = path.display().to_string();
    for (text, expected) in [
        (
            "[imu_reader.realtime]\nfifo_priority = 120\n",
            ":2: imu_reader.realtime.fifo_priority = 120: expected 1 to 99 (SCHED_FIFO) or 0",
        ),
        (
            "[realtime]\ncpus = [1, 5000]\n",
            ":2: realtime.cpus = [1, 5000]: cpus: CPU 5000 is out of range (CPU numbers go up to 1023)",
        ),
        (
            "[realtime]\nlock_mem = true\n",
            ":2: realtime.lock_mem = true: unknown field `lock_mem`",
        ),
        (
            "[dsp_worker.realtime]\npriority = 70\n",
            ":2: dsp_worker.realtime.priority = 70: unknown field `priority`, expected one of `lock_memory`, `fifo_priority`, `cpus`",
        ),
    ] {
        std::fs::write(&path, text).unwrap();
        let run = dimrad(&["run", "--config", &config, "--model", ""]);
        assert_eq!(run.code, 1, "{text}: {}", run.stderr);
        assert!(run.stderr.contains(expected), "{text}: {}", run.stderr);
    }
}

#[test]
fn a_configured_model_that_is_missing_stops_the_start_up() {
    let run = dimrad(&["run", "--model", "/no/model.json"]);
    assert_eq!(run.code, 1);
    assert!(
        run.stderr.contains("[dsp_worker] model = /no/model.json")
            && run.stderr.contains("model = \"\""),
        "{}",
        run.stderr
    );
}

#[test]
fn the_layout_lists_every_field_of_the_event() {
    let layout = dimrad(&["layout"]);
    assert_eq!(layout.code, 0, "{}", layout.stderr);
    let json = &layout.json_lines()[0];
    assert_eq!(json["type_name"], "dimrad.StairEvent");
    assert_eq!(json["size"], 272);
    assert_eq!(json["layout_version"], 2);
    let fields = json["fields"].as_array().unwrap();
    let covered: u64 = fields.iter().map(|f| f["size"].as_u64().unwrap()).sum();
    assert_eq!(covered, 272);
    for name in [
        "fused.height_cm",
        "staircase.depth_cm",
        "track_status",
        "depth_sigma_cm",
        "height_sigma_cm",
        "distance_sigma_m",
        "radar_fault",
    ] {
        assert!(fields.iter().any(|f| f["name"] == name), "{name}");
    }
}
