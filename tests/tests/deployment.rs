//! Deployment on a prosthesis SoM (docs/deployment.md): the systemd units
//! of `config/systemd/` agree with the workspace's binaries and with the
//! real-time settings of `config/dimrad.toml`, `scripts/install` stages
//! exactly the expected files (and its dry run changes nothing), and
//! `systemd-analyze verify` accepts the installed units where it exists.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use dimrad_runtime::realtime::{CpuSet, RealtimeService, RealtimeSettings};
use dimrad_settings::Settings;
use dimrad_system_tests::{repo_root, workspace_binary};

/// A unit file: its sections in order, each with its `key=value` lines in
/// order (a key may repeat).
#[derive(Debug)]
struct Unit {
    name: String,
    sections: Vec<(String, Vec<(String, String)>)>,
}

impl Unit {
    /// Parses systemd's unit syntax; anything else in the file fails the
    /// test with its line (no continuation lines are used here).
    fn read(path: &Path) -> Self {
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let text = std::fs::read_to_string(path).unwrap();
        let mut sections: Vec<(String, Vec<(String, String)>)> = Vec::new();
        for (number, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') || line.starts_with(';') {
                continue;
            }
            let at = || format!("{name}:{}: {line}", number + 1);
            assert!(!line.ends_with('\\'), "continuation line: {}", at());
            if let Some(section) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
                sections.push((section.to_owned(), Vec::new()));
                continue;
            }
            let (key, value) = line.split_once('=').unwrap_or_else(|| panic!("{}", at()));
            let (_, entries) = sections
                .last_mut()
                .unwrap_or_else(|| panic!("a key before any section: {}", at()));
            entries.push((key.trim().to_owned(), value.trim().to_owned()));
        }
        Self { name, sections }
    }

    fn values(&self, section: &str, key: &str) -> Vec<&str> {
        self.sections
            .iter()
            .filter(|(name, _)| name == section)
            .flat_map(|(_, entries)| entries)
            .filter(|(k, _)| k == key)
            .map(|(_, v)| v.as_str())
            .collect()
    }

    /// The one value of `key` in `[section]`.
    fn one(&self, section: &str, key: &str) -> &str {
        let values = self.values(section, key);
        assert_eq!(
            values.len(),
            1,
            "{}: [{section}] {key} given {} times",
            self.name,
            values.len()
        );
        values[0]
    }

    /// The space-separated words of every `key` line of `[section]`.
    fn words(&self, section: &str, key: &str) -> BTreeSet<&str> {
        self.values(section, key)
            .into_iter()
            .flat_map(str::split_whitespace)
            .collect()
    }
}

fn systemd_dir() -> PathBuf {
    repo_root().join("config/systemd")
}

/// Every `*.service` of `config/systemd/`, by file name.
fn service_units() -> BTreeMap<String, Unit> {
    let mut units = BTreeMap::new();
    for entry in std::fs::read_dir(systemd_dir()).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "service") {
            let unit = Unit::read(&path);
            units.insert(unit.name.clone(), unit);
        }
    }
    units
}

/// The names of every `[[bin]]` of the workspace's packages.
fn workspace_bins() -> BTreeSet<String> {
    let mut bins = BTreeSet::new();
    for group in ["services", "shared"] {
        for entry in std::fs::read_dir(repo_root().join(group)).unwrap() {
            let manifest = entry.unwrap().path().join("Cargo.toml");
            let Ok(text) = std::fs::read_to_string(&manifest) else {
                continue;
            };
            let table: toml::Table = text.parse().unwrap();
            for bin in table
                .get("bin")
                .and_then(toml::Value::as_array)
                .into_iter()
                .flatten()
            {
                bins.insert(bin["name"].as_str().unwrap().to_owned());
            }
        }
    }
    bins
}

fn unit_of(service: RealtimeService) -> String {
    format!("{}.service", service.binary())
}

/// The real-time settings the shipped `config/dimrad.toml` gives `service`.
fn shipped_realtime(service: RealtimeService) -> RealtimeSettings {
    let config = repo_root().join("config/dimrad.toml");
    Settings::read(&config)
        .unwrap()
        .realtime_settings(service)
        .unwrap()
}

#[test]
fn every_service_binary_has_a_unit_that_starts_it() {
    let units = service_units();
    let bins = workspace_bins();
    // The services are the workspace's binaries but the dimrad command
    // line and its bench (on the SoM systemd is the supervisor, not
    // `dimrad run`).
    let services: BTreeSet<String> = bins
        .iter()
        .filter(|b| !["dimrad", "dimrad-bench"].contains(&b.as_str()))
        .cloned()
        .collect();
    let with_units: BTreeSet<String> = units
        .keys()
        .map(|name| name.trim_end_matches(".service").to_owned())
        .collect();
    assert_eq!(with_units, services);
    for service in RealtimeService::ALL {
        assert!(bins.contains(service.binary()), "{service} is no [[bin]]");
        let unit = &units[&unit_of(service)];
        let exec = unit.one("Service", "ExecStart");
        let program = exec.split_whitespace().next().unwrap();
        assert_eq!(
            program,
            format!("/usr/local/bin/{}", service.binary()),
            "{}",
            unit.name
        );
        assert!(
            exec.contains(" --config /etc/dimrad/dimrad.toml"),
            "{}: {exec}",
            unit.name
        );
    }
}

#[test]
fn the_units_real_time_settings_agree_with_the_shipped_settings() {
    let units = service_units();
    let mut priorities = std::collections::HashMap::new();
    for service in RealtimeService::ALL {
        let unit = &units[&unit_of(service)];
        let settings = shipped_realtime(service);
        let name = &unit.name;
        assert_eq!(unit.one("Service", "CPUSchedulingPolicy"), "fifo", "{name}");
        // The unit sets the priority; the settings keep it (0) or ask for
        // the same one (which needs no privilege then).
        let priority: u8 = unit
            .one("Service", "CPUSchedulingPriority")
            .parse()
            .unwrap();
        assert!((1..=99).contains(&priority), "{name}: {priority}");
        assert!(
            settings.fifo_priority == 0 || settings.fifo_priority == priority,
            "{name}: CPUSchedulingPriority={priority} against [{}.realtime] fifo_priority = {}",
            service.section(),
            settings.fifo_priority
        );
        priorities.insert(service, priority);
        assert_eq!(
            unit.one("Service", "LimitRTPRIO"),
            priority.to_string(),
            "{name}"
        );
        assert!(settings.lock_memory);
        assert_eq!(unit.one("Service", "LimitMEMLOCK"), "infinity", "{name}");
        // The CPUs: the settings' when they name any, else the unit's own
        // (the board's), which must be a valid list.
        let mut cpus = CpuSet::new();
        for cpu in unit.one("Service", "CPUAffinity").split([' ', ',']) {
            cpus.insert(cpu.parse().unwrap_or_else(|_| panic!("{name}: CPU {cpu}")))
                .unwrap();
        }
        assert!(!cpus.is_empty(), "{name}");
        if !settings.cpus.is_empty() {
            assert_eq!(cpus, settings.cpus, "{name}");
        }
        assert_eq!(unit.one("Service", "RemoveIPC"), "no", "{name}");
        assert_eq!(unit.one("Service", "Restart"), "on-failure", "{name}");
        assert_eq!(unit.one("Service", "User"), "dimrad", "{name}");
        assert_eq!(
            unit.one("Service", "WorkingDirectory"),
            "/usr/local/share/dimrad",
            "{name}"
        );
        assert_eq!(unit.one("Unit", "PartOf"), "dimrad.target", "{name}");
        assert_eq!(unit.one("Install", "WantedBy"), "dimrad.target", "{name}");
    }
    // The order of the priorities (docs/deployment.md): the readers above
    // the controller, above the worker, above the monitor.
    let p = |service| priorities[&service];
    use RealtimeService::*;
    assert_eq!(p(RadarReader), p(ImuReader));
    assert!(p(ImuReader) > p(ProsthesisController), "{priorities:?}");
    assert!(p(ProsthesisController) > p(DspWorker), "{priorities:?}");
    assert!(p(DspWorker) > p(DeadlineMonitor), "{priorities:?}");
}

#[test]
fn the_target_starts_the_system_in_order() {
    let units = service_units();
    let target = Unit::read(&systemd_dir().join("dimrad.target"));
    let system = [
        RealtimeService::DeadlineMonitor,
        RealtimeService::DspWorker,
        RealtimeService::RadarReader,
        RealtimeService::ImuReader,
    ];
    let wanted = target.words("Unit", "Wants");
    let expected: BTreeSet<String> = system.iter().map(|s| unit_of(*s)).collect();
    assert_eq!(
        wanted
            .iter()
            .map(|w| w.to_string())
            .collect::<BTreeSet<_>>(),
        expected
    );
    let after = |service| units[&unit_of(service)].words("Unit", "After");
    assert!(after(RealtimeService::DspWorker).contains("dimrad-deadline-monitor.service"));
    for consumer in [
        RealtimeService::RadarReader,
        RealtimeService::ImuReader,
        RealtimeService::ProsthesisController,
    ] {
        assert!(
            after(consumer).contains("dimrad-dsp-worker.service"),
            "{consumer}"
        );
    }
    // The radar reader's source and the worker's input agree.
    let arg = |service, option: &str| {
        let exec = units[&unit_of(service)]
            .one("Service", "ExecStart")
            .to_owned();
        let words: Vec<&str> = exec.split_whitespace().collect();
        let at = words.iter().position(|w| *w == option).unwrap();
        words[at + 1].to_owned()
    };
    let source = arg(RealtimeService::RadarReader, "--source");
    let input = arg(RealtimeService::DspWorker, "--radar-input");
    let expected_input = match source.as_str() {
        "uart" => "points",
        "dca1000" => "cube",
        other => panic!("a SoM's radar source is uart or dca1000, not {other}"),
    };
    assert_eq!(input, expected_input);
}

#[test]
fn the_bridge_unit_runs_at_normal_priority_and_is_not_started_by_default() {
    let units = service_units();
    let bridge = &units["dimrad-bridge.service"];
    let exec = bridge.one("Service", "ExecStart");
    assert!(
        exec.starts_with("/usr/local/bin/dimrad-bridge --config /etc/dimrad/dimrad.toml"),
        "{exec}"
    );
    assert!(bridge.values("Service", "CPUSchedulingPolicy").is_empty());
    assert!(bridge.values("Service", "CPUSchedulingPriority").is_empty());
    assert_eq!(bridge.one("Unit", "PartOf"), "dimrad.target");
    assert_eq!(bridge.one("Install", "WantedBy"), "dimrad.target");
    assert_eq!(bridge.one("Service", "User"), "dimrad");
    // Enabled by hand only: the target does not want it.
    let target = Unit::read(&systemd_dir().join("dimrad.target"));
    assert!(!target
        .words("Unit", "Wants")
        .iter()
        .any(|unit| unit.contains("bridge")));
    // Its settings keep normal scheduling whatever [realtime] says.
    let settings = Settings::parse("[realtime]\nfifo_priority = 50\n", "x.toml").unwrap();
    let bridge_rt = settings.realtime_settings(RealtimeService::Bridge).unwrap();
    assert_eq!(bridge_rt.fifo_priority, 0);
    assert!(!bridge_rt.lock_memory);
}

fn install(args: &[&str], env: &[(&str, &Path)]) -> std::process::Output {
    let mut command = Command::new(repo_root().join("scripts/install"));
    command.args(args).env_remove("DESTDIR");
    for (key, value) in env {
        command.env(key, value);
    }
    command.output().expect("running scripts/install")
}

fn bin_dir() -> PathBuf {
    workspace_binary("dimrad").parent().unwrap().to_path_buf()
}

/// Every file under `dir`, relative to it.
fn files_under(dir: &Path) -> BTreeSet<String> {
    fn walk(dir: &Path, base: &Path, out: &mut BTreeSet<String>) {
        for entry in std::fs::read_dir(dir).into_iter().flatten() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, base, out);
            } else {
                out.insert(path.strip_prefix(base).unwrap().display().to_string());
            }
        }
    }
    let mut out = BTreeSet::new();
    walk(dir, dir, &mut out);
    out
}

fn expected_files(prefix: &str) -> BTreeSet<String> {
    let mut files = BTreeSet::new();
    for bin in workspace_bins() {
        files.insert(format!("{prefix}/bin/{bin}"));
    }
    for data in [
        "iwr1642_dimrad.cfg",
        "dimrad_model.json",
        "iceoryx2.toml",
        "zenoh-bridge.json5",
    ] {
        files.insert(format!("{prefix}/share/dimrad/config/{data}"));
    }
    files.insert(format!("{prefix}/share/doc/dimrad/deployment.md"));
    files.insert("etc/dimrad/dimrad.toml".into());
    files.insert("etc/sysusers.d/dimrad.conf".into());
    for entry in std::fs::read_dir(systemd_dir()).unwrap() {
        let name = entry.unwrap().file_name().to_string_lossy().into_owned();
        if name.ends_with(".service") || name.ends_with(".target") {
            files.insert(format!("etc/systemd/system/{name}"));
        }
    }
    files
}

#[test]
fn the_install_script_stages_every_file_and_its_dry_run_changes_nothing() {
    let bins = bin_dir();
    let bins = bins.to_str().unwrap();

    // A dry run prints every step and writes nothing.
    let dry = tempfile::tempdir().unwrap();
    let root = dry.path().to_str().unwrap();
    let out = install(
        &[
            "--dry-run",
            "--root",
            root,
            "--prefix",
            "/opt/dimrad",
            "--bin-dir",
            bins,
        ],
        &[],
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        files_under(dry.path()).is_empty(),
        "the dry run wrote files"
    );
    assert!(
        stdout.contains(&format!(
            "install -D -m 0755 {bins}/dimrad-dsp-worker {root}/opt/dimrad/bin/dimrad-dsp-worker"
        )),
        "{stdout}"
    );
    assert!(!stdout.contains("systemctl"), "{stdout}");

    // A staged install: exactly the expected files, the units rewritten
    // to the prefix.
    let stage = tempfile::tempdir().unwrap();
    let root = stage.path().to_str().unwrap();
    let out = install(
        &["--root", root, "--prefix", "/opt/dimrad", "--bin-dir", bins],
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(files_under(stage.path()), expected_files("opt/dimrad"));
    let worker = stage.path().join("opt/dimrad/bin/dimrad-dsp-worker");
    assert_eq!(
        std::fs::read(&worker).unwrap(),
        std::fs::read(workspace_binary("dimrad-dsp-worker")).unwrap()
    );
    let unit = Unit::read(
        &stage
            .path()
            .join("etc/systemd/system/dimrad-dsp-worker.service"),
    );
    assert!(unit
        .one("Service", "ExecStart")
        .starts_with("/opt/dimrad/bin/dimrad-dsp-worker "));
    assert_eq!(
        unit.one("Service", "WorkingDirectory"),
        "/opt/dimrad/share/dimrad"
    );
    let shipped = std::fs::read(repo_root().join("config/dimrad.toml")).unwrap();
    let settings = stage.path().join("etc/dimrad/dimrad.toml");
    assert_eq!(std::fs::read(&settings).unwrap(), shipped);

    // Again over edited settings: they are kept, the shipped ones go beside.
    std::fs::write(&settings, "[dsp_worker]\nmount_height_cm = 50.0\n").unwrap();
    let out = install(
        &["--root", root, "--prefix", "/opt/dimrad", "--bin-dir", bins],
        &[],
    );
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("kept "));
    assert_eq!(
        std::fs::read_to_string(&settings).unwrap(),
        "[dsp_worker]\nmount_height_cm = 50.0\n"
    );
    assert_eq!(
        std::fs::read(stage.path().join("etc/dimrad/dimrad.toml.new")).unwrap(),
        shipped
    );

    // DESTDIR stages like --root; the default prefix is /usr/local.
    let destdir = tempfile::tempdir().unwrap();
    let out = install(&["--bin-dir", bins], &[("DESTDIR", destdir.path())]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(files_under(destdir.path()), expected_files("usr/local"));
}

#[test]
fn the_install_script_builds_the_readers_without_their_simulator_unless_asked() {
    let stage = tempfile::tempdir().unwrap();
    let root = stage.path().to_str().unwrap();
    let builds = |extra: &[&str]| -> Vec<String> {
        let mut args = vec!["--dry-run", "--root", root];
        args.extend_from_slice(extra);
        let out = install(&args, &[]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|line| line.starts_with("cargo build"))
            .map(str::to_owned)
            .collect()
    };
    let deployed = builds(&[]);
    assert_eq!(deployed.len(), 2, "{deployed:?}");
    assert!(
        deployed[1].contains("-p radar-reader -p imu-reader --no-default-features")
            && deployed[1].contains("--bin dimrad-radar-reader --bin dimrad-imu-reader"),
        "{deployed:?}"
    );
    assert!(!deployed[0].contains("reader"), "{deployed:?}");
    let with_sim = builds(&["--with-sim"]);
    assert!(
        with_sim[1].contains("-p radar-reader -p imu-reader")
            && !with_sim[1].contains("--no-default-features"),
        "{with_sim:?}"
    );
}

#[test]
fn the_install_script_fails_clearly() {
    let stage = tempfile::tempdir().unwrap();
    let root = stage.path().to_str().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let cases: [(&[&str], i32, &str); 4] = [
        (
            &["--root", root, "--bin-dir", empty.path().to_str().unwrap()],
            1,
            "dimrad not found in ",
        ),
        (
            &["--root", root, "--prefix", "opt"],
            1,
            "--prefix must be an absolute path",
        ),
        (&["--frobnicate"], 2, "unknown option --frobnicate"),
        (&["--root"], 2, "--root needs a value"),
    ];
    for (args, code, message) in cases {
        let out = install(args, &[]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(code), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
    }
    assert!(files_under(stage.path()).is_empty());
    let help = install(&["--help"], &[]);
    assert!(help.status.success());
    assert!(String::from_utf8_lossy(&help.stdout).contains("--dry-run"));
}

#[test]
fn systemd_analyze_verifies_the_installed_units() {
    if Command::new("systemd-analyze")
        .arg("--version")
        .output()
        .is_err()
    {
        eprintln!("skipped: systemd-analyze is not installed on this machine");
        return;
    }
    let stage = tempfile::tempdir().unwrap();
    let root = stage.path().to_str().unwrap();
    let out = install(
        &[
            "--root",
            root,
            "--prefix",
            "/opt/dimrad",
            "--bin-dir",
            bin_dir().to_str().unwrap(),
        ],
        &[],
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // systemd-analyze checks that each ExecStart program exists, on this
    // machine: verify copies whose paths point into the stage.
    let verify = stage.path().join("verify");
    std::fs::create_dir(&verify).unwrap();
    let mut units = Vec::new();
    for entry in std::fs::read_dir(stage.path().join("etc/systemd/system")).unwrap() {
        let path = entry.unwrap().path();
        let text = std::fs::read_to_string(&path)
            .unwrap()
            .replace("/opt/dimrad", &format!("{root}/opt/dimrad"))
            .replace("/etc/dimrad", &format!("{root}/etc/dimrad"));
        let copy = verify.join(path.file_name().unwrap());
        std::fs::write(&copy, text).unwrap();
        units.push(copy);
    }
    let out = Command::new("systemd-analyze")
        .args(["verify", "--man=no"])
        .args(&units)
        .env("SYSTEMD_UNIT_PATH", format!("{}:", verify.display()))
        .output()
        .unwrap();
    let report = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    // It exits 0 on many complaints (unknown keys, bad values): any output fails.
    assert!(
        out.status.success() && report.trim().is_empty(),
        "systemd-analyze verify:\n{report}"
    );
}
