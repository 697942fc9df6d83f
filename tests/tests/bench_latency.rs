//! `dimrad bench latency` end to end on a few frames (the benchmark itself
//! is not run in CI: docs/latency.md).

use std::process::Command;

use dimrad_system_tests::{repo_path, repo_root, workspace_binary};

#[test]
fn a_short_bench_runs_the_pipeline_and_writes_json_and_png() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("latency.json");
    let png = dir.path().join("latency.png");
    let output = Command::new(workspace_binary("dimrad"))
        .current_dir(repo_root())
        .args(["bench", "latency", "--frames", "50", "--mode", "real-rate"])
        .args(["--config", &repo_path("config/dimrad.toml")])
        .args(["--iceoryx2-config", &repo_path("config/iceoryx2.toml")])
        .arg("--json")
        .arg(&json)
        .arg("--plot")
        .arg(&png)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    let table = String::from_utf8_lossy(&output.stdout);
    assert!(
        table.contains("end_to_end") && table.contains("targets:"),
        "{table}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let mode = &report["modes"][0];
    assert_eq!(mode["mode"], "real_rate");
    assert_eq!(mode["frames_requested"], 50);
    assert!(mode["events_received"].as_u64().unwrap() >= 45, "{mode}");
    let end_to_end = &mode["latency"]["end_to_end"];
    assert!(end_to_end["p50_us"].as_f64().unwrap() > 0.0, "{end_to_end}");
    for stream in [
        "iceoryx2_cube",
        "unix_socket_cube",
        "iceoryx2_imu",
        "iceoryx2_event",
    ] {
        assert_eq!(
            report["reference"][stream]["latency"]["count"], 50,
            "{stream}"
        );
    }
    // The raw hops paced like the pipeline, from its first event on.
    for stream in ["iceoryx2_cube", "iceoryx2_imu", "iceoryx2_event"] {
        assert_eq!(
            mode["paced_reference"][stream]["latency"]["count"], 49,
            "{stream}"
        );
    }
    let ratio = &report["pipeline_over_raw_hops"]["real_rate"];
    assert_eq!(ratio["baseline"], "paced", "{ratio}");
    assert!(ratio["end_to_end_over_raw_hops"]["p50"].as_f64().unwrap() > 0.0);
    let png = std::fs::read(&png).unwrap();
    assert!(png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000);
}
