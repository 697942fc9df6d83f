//! A reader built without the cargo feature `sim`: asking for the
//! simulator is an error that names the feature (the test runs in that
//! build only: `cargo test -p radar-reader --no-default-features`).
#![cfg(not(feature = "sim"))]

use std::time::Duration;

use dimrad_devices::harness::{unique_ipc, ServiceProcess};

#[test]
fn the_sim_source_is_refused_naming_the_feature() {
    let mut reader = ServiceProcess::start(
        env!("CARGO_BIN_EXE_dimrad-radar-reader"),
        &unique_ipc("radar-no-sim"),
        &["--source", "sim"],
    );
    let finished = reader.wait_exit(Duration::from_secs(20));
    assert_ne!(finished.code, Some(0), "{}", finished.stderr);
    assert!(
        finished
            .stderr
            .contains("built without its simulator (cargo feature `sim`"),
        "{}",
        finished.stderr
    );
}
