//! `dimrad sim device iwr1642|dca1000|wt901`: emulated sensors started from
//! the command line drive `dimrad run --source uart|dca1000` through the
//! real device code, with the settings the command prints.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use dimrad_system_tests::{
    assert_nothing_left, test_ipc, unique_prefix, workspace_binary, SystemRun,
};

/// A running `dimrad sim device ARGS`; killed on drop.
struct Device {
    child: Child,
    /// What it printed up to its settings block.
    printed: String,
}

impl Device {
    /// Starts it and reads its output up to the settings it prints.
    fn start(args: &[&str]) -> Self {
        let mut child = Command::new(workspace_binary("dimrad"))
            .args(["sim", "device"])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("starting dimrad sim device");
        let mut lines = BufReader::new(child.stdout.take().expect("stdout")).lines();
        let mut printed = String::new();
        // The block ends with its `port = ` or `source = ` line.
        for line in lines.by_ref() {
            let line = line.expect("output");
            printed.push_str(&line);
            printed.push('\n');
            if line.starts_with("data_port")
                || line.starts_with("port")
                || line.starts_with("source")
            {
                break;
            }
        }
        Self { child, printed }
    }

    /// The settings lines it printed (from the first `[section]`).
    fn settings(&self) -> &str {
        &self.printed[self.printed.find('[').expect("a settings section")..]
    }
}

impl Drop for Device {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn run_against(name: &str, source: &str, config: &Path) {
    let prefix = unique_prefix(name);
    let mut run = SystemRun::spawn_with_ipc(
        "run",
        config.to_str().unwrap(),
        &test_ipc(&prefix),
        &[
            "--source",
            source,
            "--json",
            "--model",
            "",
            "--duration-s",
            "8",
        ],
    );
    assert_eq!(
        run.wait_exit(Duration::from_secs(60)),
        Some(0),
        "{}",
        run.log()
    );
    let frames: Vec<u64> = run
        .events()
        .iter()
        .map(|event| event["frame"].as_u64().unwrap())
        .collect();
    assert!(frames.len() >= 20, "{frames:?}\n{}", run.log());
    assert!(
        frames.windows(2).all(|pair| pair[1] > pair[0]),
        "{frames:?}"
    );
    assert_nothing_left(&prefix);
}

#[test]
fn an_emulated_iwr1642_and_wt901_from_the_command_line_drive_the_uart_system() {
    let dir = tempfile::tempdir().unwrap();
    let dir_arg = dir.path().to_str().unwrap();
    let radar = Device::start(&["iwr1642", "--dir", dir_arg]);
    let imu = Device::start(&["wt901", "--dir", dir_arg]);
    assert!(
        radar
            .printed
            .contains(&format!("cli_port = \"{dir_arg}/cli\"")),
        "{}",
        radar.printed
    );
    let config = dir.path().join("dimrad.toml");
    std::fs::write(
        &config,
        format!("{}\n{}\n", radar.settings(), imu.settings()),
    )
    .unwrap();
    run_against("dev-uart", "uart", &config);
}

#[test]
fn an_emulated_dca1000_and_wt901_from_the_command_line_drive_the_raw_system() {
    let dir = tempfile::tempdir().unwrap();
    let dir_arg = dir.path().to_str().unwrap();
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .to_string();
    let imu = Device::start(&["wt901", "--dir", dir_arg]);
    let config = dir.path().join("dimrad.toml");
    // The board starts after the reader listens: print its settings first.
    let settings = format!(
        "[radar_reader.dca1000]\nbind = \"{port}\"\nsource = \"127.0.0.1:0\"\n\n{}\n",
        imu.settings()
    );
    std::fs::write(&config, settings).unwrap();
    let board = Device::start(&["dca1000", "--target", &port, "--frames", "200"]);
    assert!(
        board.settings().contains(&format!("bind = \"{port}\"")),
        "{}",
        board.printed
    );
    run_against("dev-dca", "dca1000", &config);
}
