//! `dimrad sim` end to end through the library entry point.

use std::fs;

fn run(args: &[&str]) -> (i32, String, String) {
    let (mut out, mut err) = (Vec::new(), Vec::new());
    let code = dimrad::run(
        std::iter::once("dimrad").chain(args.iter().copied()),
        &mut out,
        &mut err,
    );
    (
        code,
        String::from_utf8(out).unwrap(),
        String::from_utf8(err).unwrap(),
    )
}

#[test]
fn sim_recording_writes_a_recording_and_refuses_to_overwrite_it() {
    let dir = std::env::temp_dir().join(format!("dimrad-sim-cli-{}", std::process::id()));
    let _ = fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let args = [
        "sim",
        "recording",
        "--out",
        out,
        "--frames",
        "2",
        "--depth-cm",
        "28",
        "--material",
        "wood",
        "--seed",
        "4",
    ];
    let (code, stdout, stderr) = run(&args);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("2 frames, 40 IMU samples, 0 clipped"),
        "{stdout}"
    );
    let meta = fs::read_to_string(dir.join("meta.toml")).unwrap();
    assert!(meta.contains("depth_cm = 28.0"), "{meta}");
    for file in [
        "radar.cfg",
        "adc_data.bin",
        "imu.csv",
        "truth.jsonl",
        "sim.toml",
    ] {
        assert!(dir.join(file).is_file(), "{file}");
    }

    let (code, _, stderr) = run(&args);
    assert_eq!(code, dimrad::EXIT_FAILURE);
    assert!(stderr.contains("--force"), "{stderr}");
    let mut forced = args.to_vec();
    forced.push("--force");
    assert_eq!(run(&forced).0, 0);

    let (code, _, stderr) = run(&["sim", "recording", "--out", out, "--material", "glass"]);
    assert_eq!(code, dimrad::EXIT_USAGE, "{stderr}");
    fs::remove_dir_all(&dir).unwrap();
}
