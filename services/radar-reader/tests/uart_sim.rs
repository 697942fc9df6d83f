//! The `uart` source end to end on simulated stairs: the simulated IWR1642
//! computes its point clouds from the simulator's cubes through the DSP
//! chain, and the reader's published points contain the staircase's first
//! corners where the simulator's truth puts them.

mod common;

use std::time::Duration;

use common::{receive, shipped_cfg, start_reader, subscribe, unique_ipc};
use dimrad_core::geometry::{chip_point_to_polar, BoardOrientation};
use dimrad_core::tlv::SdkVersion;
use dimrad_devices::iwr1642::{CliReplies, Iwr1642Emulator, Iwr1642Options};
use dimrad_devices::iwr1642_sim::SimulatedPointClouds;
use dimrad_dsp::DspConfig;
use dimrad_ipc::payload::PointCloudFrame;
use dimrad_sim::live::LiveSimSettings;
use dimrad_sim::params::SimParams;
use dimrad_sim::simulation::{FrameTruth, Simulation};

const SEED: u64 = 3;
const FRAMES: usize = 6;

/// The truth of the device's frames 1..=FRAMES (simulation frames 0..).
fn truth(cfg_text: &str, params: &SimParams) -> Vec<FrameTruth> {
    let mut sim = Simulation::new(cfg_text, "cfg", params, SEED).unwrap();
    let mut cube = sim.new_cube();
    (0..FRAMES)
        .map(|_| sim.next_frame(&mut cube).unwrap())
        .collect()
}

fn run(version_word: u32) {
    let cfg_text = std::fs::read_to_string(shipped_cfg()).unwrap();
    let settings = LiveSimSettings {
        seed: SEED,
        ..LiveSimSettings::default()
    };
    let params = settings.apply(SimParams::default());
    let truth = truth(&cfg_text, &params);
    let device_frames = SimulatedPointClouds::new(
        &cfg_text,
        "cfg",
        &params,
        &settings,
        &DspConfig::default(),
        SdkVersion::from_word(version_word),
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let _device = Iwr1642Emulator::start(
        &dir.path().join("cli"),
        &dir.path().join("data"),
        Iwr1642Options {
            reject_command: None,
            replies: CliReplies::Prompt,
            frame_period: Duration::from_millis(100),
            data_baud: 921_600,
            frames: device_frames.into_frame_bytes(),
        },
    )
    .unwrap();
    let ipc = unique_ipc("uart-sim");
    let (_node, mut subscriber) = subscribe::<PointCloudFrame>(&ipc);
    let reader = start_reader(
        &ipc,
        &[
            "--source",
            "uart",
            "--radar-cfg",
            &shipped_cfg(),
            "--cli-port",
            dir.path().join("cli").to_str().unwrap(),
            "--data-port",
            dir.path().join("data").to_str().unwrap(),
        ],
    );
    let mut next = 1;
    let received = receive(&mut subscriber, FRAMES, Duration::from_secs(15), |frame| {
        let number = frame.device_frame_number as usize;
        assert_eq!(number, next, "frames in order, none lost");
        assert_eq!(
            frame.header.frame_index as usize,
            number - 1,
            "the system's index"
        );
        next += 1;
        assert_eq!(frame.sdk_version, version_word);
        let points: Vec<_> = frame
            .points()
            .iter()
            .map(|p| chip_point_to_polar([p.x_m, p.y_m, p.z_m], BoardOrientation::ChipXUp))
            .collect();
        // The first step's nosing and concave corner lie 1.5 cm apart in
        // range, below the profile's 4.2 cm resolution: the chain reports
        // them as one target, which must sit on one of them.
        let first = truth[number - 1]
            .corners
            .iter()
            .filter(|corner| corner.step == 1 && corner.visible);
        let found = first.clone().any(|corner| {
            points.iter().any(|point| {
                (f64::from(point.range_m) - corner.range_m).abs() < 0.05
                    && (f64::from(point.angle_rad.to_degrees()) - corner.angle_deg).abs() < 3.0
            })
        });
        assert!(
            found,
            "frame {number}: first corners {:?} not among the points {points:?}",
            first.map(|c| (c.range_m, c.angle_deg)).collect::<Vec<_>>()
        );
    });
    assert_eq!(received, FRAMES);
    let finished = reader.terminate();
    assert_eq!(finished.code, Some(0), "{}", finished.stderr);
    assert_eq!(finished.summary()["steady_state_allocations"], 0);
}

#[test]
fn sdk3_float_point_clouds_of_simulated_stairs_show_the_first_corners() {
    run(0x0306_0000);
}

#[test]
fn sdk2_q_format_point_clouds_of_simulated_stairs_show_the_first_corners() {
    run(0x0201_0004);
}
