//! Every fuzz target runs 10⁴ inputs in the normal test suite, so that the
//! driver cannot rot (the 10⁶-input run is `scripts/fuzz`).

use dimrad_fuzz::{run, Target};

fn fuzz(target: Target) -> dimrad_fuzz::Report {
    let report = run(target, 10_000, 7);
    println!("{report}");
    assert_eq!(report.inputs, 10_000);
    assert!(report.bytes > 0);
    report
}

#[test]
fn cfg_inputs_are_accepted_or_rejected_with_a_location() {
    let counters = fuzz(Target::Cfg).counters;
    assert_eq!(counters.get("accepted") + counters.get("rejected"), 10_000);
    // The mutations leave some files valid and break most.
    assert!(counters.get("accepted") > 100, "{counters:?}");
    assert!(counters.get("rejected") > 1_000, "{counters:?}");
}

#[test]
fn tlv_streams_balance_their_bytes() {
    let counters = fuzz(Target::Tlv).counters;
    assert!(counters.get("frames") > 10_000, "{counters:?}");
    assert!(counters.get("malformed") > 0, "{counters:?}");
}

#[test]
fn dca1000_datagrams_balance_packets_and_frames() {
    let counters = fuzz(Target::Dca1000).counters;
    for name in [
        "lost",
        "duplicates",
        "late",
        "malformed",
        "frames_incomplete",
        "stream_restarts",
    ] {
        assert!(counters.get(name) > 0, "{name}: {counters:?}");
    }
    assert!(counters.get("frames_complete") > 10_000, "{counters:?}");
}

#[test]
fn wt901_streams_balance_their_bytes() {
    let counters = fuzz(Target::Wt901).counters;
    assert!(counters.get("readings") > 50_000, "{counters:?}");
    assert!(counters.get("checksum_errors") > 0, "{counters:?}");
}

#[test]
fn imu_csv_files_yield_samples_and_at_most_one_error() {
    let counters = fuzz(Target::ImuCsv).counters;
    assert!(counters.get("files_accepted") > 1_000, "{counters:?}");
    assert!(counters.get("files_rejected") > 1_000, "{counters:?}");
}

#[test]
fn settings_are_accepted_in_range_or_rejected_naming_a_line() {
    let counters = fuzz(Target::Settings).counters;
    assert!(counters.get("accepted") > 500, "{counters:?}");
    assert!(counters.get("rejected_malformed") > 1_000, "{counters:?}");
    assert!(counters.get("rejected_out_of_range") > 500, "{counters:?}");
}

#[test]
fn model_files_are_rejected_naming_the_file_or_give_finite_outputs() {
    let counters = fuzz(Target::Model).counters;
    assert!(counters.get("accepted") > 500, "{counters:?}");
    assert!(counters.get("rejected") > 1_000, "{counters:?}");
}

#[test]
fn the_same_seed_gives_the_same_counts() {
    assert_eq!(
        run(Target::Dca1000, 500, 3).counters,
        run(Target::Dca1000, 500, 3).counters
    );
}
