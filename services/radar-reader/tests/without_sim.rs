//! A reader built without the cargo feature `sim`: asking for the
//! simulator is an error that names the feature (the test runs in that
//! build only: `cargo test -p radar-reader --no-default-features`).
#![cfg(not(feature = "sim"))]

use dimrad_devices::harness::{assert_refused_at_start, unique_ipc};

#[test]
fn the_sim_source_is_refused_naming_the_feature() {
    assert_refused_at_start(
        env!("CARGO_BIN_EXE_dimrad-radar-reader"),
        &unique_ipc("radar-no-sim"),
        &["--source", "sim"],
        "built without its simulator (cargo feature `sim`",
    );
}
