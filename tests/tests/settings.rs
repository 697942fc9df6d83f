//! Every process's settings (docs/running.md, "Settings"; docs/faults.md,
//! "Bad settings and command lines"): a settings file given that does not
//! exist, a misspelt section and an out-of-range key of any section stop
//! every service binary and `dimrad run` at start-up, naming the file, the
//! line and the key; without `--config` and without config/dimrad.toml
//! the built-in defaults are used, and a log line says so.

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use dimrad_system_tests::{dimrad, workspace_binary};

/// Every service binary.
const SERVICES: [&str; 5] = [
    "dimrad-radar-reader",
    "dimrad-imu-reader",
    "dimrad-dsp-worker",
    "dimrad-deadline-monitor",
    "dimrad-prosthesis-controller",
];

/// Runs the binary `name` with `args` in `cwd`; it must exit within 20 s.
fn run_binary(name: &str, args: &[&str], cwd: &Path) -> Output {
    let mut child = Command::new(workspace_binary(name))
        .args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(20);
    while child.try_wait().unwrap().is_none() {
        if Instant::now() >= deadline {
            child.kill().unwrap();
            panic!("{name} {args:?} still runs after 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

#[test]
fn every_service_refuses_a_settings_file_that_does_not_exist() {
    let dir = tempfile::tempdir().unwrap();
    for name in SERVICES {
        let output = run_binary(name, &["--config", "/nonexistent/typo.toml"], dir.path());
        assert!(!output.status.success(), "{name}");
        assert!(
            stderr(&output)
                .contains("/nonexistent/typo.toml: cannot read the settings file: No such file"),
            "{name}: {}",
            stderr(&output)
        );
    }
    let run = dimrad(&["run", "--config", "/nonexistent/typo.toml"]);
    assert_eq!(run.code, 1, "{}", run.stderr);
    assert!(
        run.stderr
            .contains("/nonexistent/typo.toml: cannot read the settings file"),
        "{}",
        run.stderr
    );
}

#[test]
fn every_service_refuses_a_misspelt_section_naming_it_and_the_valid_ones() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dimrad.toml");
    std::fs::write(
        &path,
        "[dsp]\nmax_targets = 16\n\n[dsq]\nmax_targets = 16\n",
    )
    .unwrap();
    let config = path.display().to_string();
    let expected = format!("{config}:4: [dsq]: unknown section `dsq`, expected one of `dsp`, ");
    for name in SERVICES {
        let output = run_binary(name, &["--config", &config], dir.path());
        assert!(!output.status.success(), "{name}");
        assert!(
            stderr(&output).contains(&expected),
            "{name}: {}",
            stderr(&output)
        );
    }
    let run = dimrad(&["run", "--config", &config]);
    assert_eq!(run.code, 1);
    assert!(run.stderr.contains(&expected), "{}", run.stderr);
}

#[test]
fn every_service_checks_every_section_not_only_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dimrad.toml");
    std::fs::write(&path, "[dimensioning.tracking]\nwindow = 1000000000\n").unwrap();
    let config = path.display().to_string();
    let expected =
        format!("{config}:2: dimensioning.tracking.window = 1000000000: expected 1 to 10000");
    for name in SERVICES {
        let output = run_binary(name, &["--config", &config], dir.path());
        assert!(!output.status.success(), "{name}");
        assert!(
            stderr(&output).contains(&expected),
            "{name}: {}",
            stderr(&output)
        );
    }
}

#[test]
fn without_a_settings_file_a_service_says_it_runs_on_the_built_in_defaults() {
    let dir = tempfile::tempdir().unwrap();
    // No config/ here: the built-in defaults; the missing radar profile
    // then ends the worker before it opens anything.
    let output = run_binary(
        "dimrad-dsp-worker",
        &["--radar-cfg", "/nonexistent.cfg", "--model", ""],
        dir.path(),
    );
    assert!(!output.status.success());
    let log = stderr(&output);
    assert_eq!(
        log.matches("running on the built-in default settings")
            .count(),
        1,
        "{log}"
    );
    assert!(log.contains("/nonexistent.cfg"), "{log}");
}

#[test]
fn a_run_refuses_an_absurd_setting_before_anything_starts() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("dimrad.toml");
    let config = path.display().to_string();
    for (text, expected) in [
        (
            "[dimensioning.tracking]\nwindow = 1000000000\n",
            ":2: dimensioning.tracking.window = 1000000000: expected 1 to 10000",
        ),
        (
            "[imu_history]\ncapacity = 10000000000\n",
            ":2: imu_history.capacity = 10000000000: expected more than 0, at most 100000",
        ),
        (
            "[dsp]\nangle_fft_size = 3\n",
            ":2: dsp.angle_fft_size = 3: expected a power of two from 2 to 4096",
        ),
        (
            "[dsp.range_cfar]\nos_rank = 1.5\n",
            ":2: dsp.range_cfar.os_rank = 1.5: expected 0 to 1",
        ),
        (
            "[imu_filter]\ntime_constant_s = -1\n",
            ":2: imu_filter.time_constant_s = -1: expected more than 0, at most 100",
        ),
        (
            "[dsp_worker]\nimu_timeout_ms = 0\n",
            ":2: dsp_worker.imu_timeout_ms = 0: expected 1 to 10000",
        ),
    ] {
        std::fs::write(&path, text).unwrap();
        let started = Instant::now();
        let run = dimrad(&["run", "--config", &config, "--model", ""]);
        assert_eq!(run.code, 1, "{text}: {}", run.stderr);
        assert!(
            run.stderr.contains(&format!("{config}{expected}")),
            "{text}: {}",
            run.stderr
        );
        assert_eq!(run.stderr.matches(expected).count(), 1, "{}", run.stderr);
        assert!(started.elapsed() < Duration::from_secs(5), "{text}");
    }
}

#[test]
fn command_line_numbers_out_of_range_are_usage_errors_naming_the_option() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("r").display().to_string();
    for (args, option) in [
        (
            vec!["tlv", "x.dat", "--max-packet-bytes", "18446744073709551615"],
            "--max-packet-bytes",
        ),
        (
            vec!["sim", "recording", "--out", &out, "--depth-cm", "1e300"],
            "--depth-cm",
        ),
        (
            vec!["sim", "recording", "--out", &out, "--steps", "1000000"],
            "--steps",
        ),
        (
            vec!["sim", "recording", "--out", &out, "--speed-mps", "0"],
            "--speed-mps",
        ),
        (
            vec![
                "sim", "dataset", "--out", &out, "--split", "test", "--frames", "0",
            ],
            "--frames",
        ),
        (vec!["run", "--duration-s", "nan"], "--duration-s"),
        (vec!["run", "--duration-s=-1"], "--duration-s"),
        (
            vec![
                "train",
                "--dataset",
                "d",
                "--out",
                "m.json",
                "--learning-rate",
                "nan",
            ],
            "--learning-rate",
        ),
        (
            vec![
                "train",
                "--dataset",
                "d",
                "--out",
                "m.json",
                "--batch-size",
                "0",
            ],
            "--batch-size",
        ),
        (vec!["monitor", "--duration-s", "inf"], "--duration-s"),
        (
            vec!["record", "--out", &out, "--queue-frames", "0"],
            "--queue-frames",
        ),
        (
            vec!["record", "--out", &out, "--mount-height-cm", "1e39"],
            "--mount-height-cm",
        ),
    ] {
        let run = dimrad(&args);
        assert_eq!(run.code, dimrad::EXIT_USAGE, "{args:?}: {}", run.stderr);
        assert!(
            run.stderr.contains("invalid value") && run.stderr.contains(option),
            "{args:?}: {}",
            run.stderr
        );
    }
    // The bench's own check, through the `dimrad bench` launcher.
    let bench = run_binary("dimrad", &["bench", "latency", "--frames", "1"], dir.path());
    assert_eq!(bench.status.code(), Some(2), "{}", stderr(&bench));
    assert!(
        stderr(&bench).contains("invalid value") && stderr(&bench).contains("--frames"),
        "{}",
        stderr(&bench)
    );
    for (name, args) in [
        ("dimrad-dsp-worker", ["--mount-height-cm", "nan"]),
        ("dimrad-radar-reader", ["--reply-timeout-ms", "0"]),
        ("dimrad-imu-reader", ["--baud", "0"]),
        ("dimrad-deadline-monitor", ["--report-interval-ms", "0"]),
        ("dimrad-prosthesis-controller", ["--duration-s", "nan"]),
    ] {
        let output = run_binary(name, &args, dir.path());
        assert_eq!(output.status.code(), Some(2), "{name}: {}", stderr(&output));
        assert!(
            stderr(&output).contains(args[0]),
            "{name}: {}",
            stderr(&output)
        );
    }
}
