//! Saving the chain's state (what the DSP worker does on its per-frame
//! thread when asked) allocates nothing, a chain restored from a state
//! takes IMU samples without allocating, and frames run through the chain
//! allocate nothing, with or without the DSP's diagnostic buffers.

use alloc_counter::{allocations_during, CountingAllocator};
use dimrad_core::dca1000::RawCube;
use dimrad_core::imu::ImuSample;
use dimrad_core::radar_config::RadarConfig;
use dimrad_dimensioning::pipeline::Mount;
use dimrad_pipeline::{FramePipeline, PipelineConfig};
use dimrad_sim::params::SimParams;
use dimrad_sim::simulation::{Simulation, DEFAULT_CFG};

#[global_allocator]
static ALLOCATOR: CountingAllocator = CountingAllocator;

fn pipeline() -> FramePipeline {
    let radar = RadarConfig::parse(dimrad_sim::simulation::DEFAULT_CFG, "radar.cfg").unwrap();
    let mount = Mount {
        height_cm: 45.0,
        tilt_rad: (-20f32).to_radians(),
    };
    FramePipeline::new(&radar, &PipelineConfig::default(), mount, None).unwrap()
}

fn sample(k: u32) -> ImuSample {
    let t_s = f64::from(k) * 0.005;
    ImuSample {
        t_s,
        accel_mps2: [3.0, 0.1, 9.2],
        gyro_radps: [0.0, if k % 50 < 20 { 0.01 } else { -1.2 }, 0.0],
    }
}

#[test]
fn saving_the_state_and_continuing_from_it_allocate_nothing() {
    let mut running = pipeline();
    for k in 0..400 {
        running.push_imu(&sample(k));
    }
    let mut buffer = vec![0u8; 256 * 1024];
    let mut written = 0;
    let allocations = allocations_during(|| {
        for _ in 0..20 {
            written = running.save_state(2.0, &mut buffer).unwrap();
        }
    });
    assert_eq!(allocations, 0);
    assert!(written > 0);
    let mut restored = pipeline();
    restored.restore_state(&buffer[..written]).unwrap();
    let allocations = allocations_during(|| {
        for k in 400..2000 {
            restored.push_imu(&sample(k));
        }
    });
    assert_eq!(allocations, 0);
}

#[test]
fn frames_allocate_nothing_with_or_without_the_dsp_diagnostics() {
    let radar = RadarConfig::parse(DEFAULT_CFG, "radar.cfg").unwrap();
    let mount = Mount {
        height_cm: 45.0,
        tilt_rad: (-20f32).to_radians(),
    };
    for diagnostics in [false, true] {
        let mut config = PipelineConfig::default();
        config.dsp.diagnostics = diagnostics;
        let mut pipeline = FramePipeline::new(&radar, &config, mount, None).unwrap();
        // The simulator's frames and samples, made before counting (it
        // allocates as it synthesizes).
        let mut simulation =
            Simulation::new(DEFAULT_CFG, "radar.cfg", &SimParams::default(), 3).unwrap();
        let frames: Vec<_> = (0..13)
            .map(|_| {
                let t_s = simulation.next_frame_t_s().expect("frames left");
                let mut samples = Vec::new();
                while simulation.next_imu_t_s() <= t_s {
                    samples.push(simulation.next_imu_sample());
                }
                let mut cube = simulation.new_cube();
                simulation.next_frame(&mut cube).expect("frames left");
                (t_s, samples, cube)
            })
            .collect();
        let (warm_up, counted) = frames.split_at(3);
        let mut run = |(t_s, samples, cube): &(f64, Vec<ImuSample>, RawCube)| {
            for sample in samples {
                pipeline.push_imu(sample);
            }
            pipeline.process_cube(cube.view(), *t_s).targets.len()
        };
        // Warm-up: the first frames fill the trackers' first entries.
        warm_up.iter().for_each(|frame| {
            run(frame);
        });
        let mut targets = 0;
        let allocations = allocations_during(|| {
            for frame in counted {
                targets += run(frame);
            }
        });
        assert_eq!(allocations, 0, "diagnostics = {diagnostics}");
        assert!(targets > 0, "diagnostics = {diagnostics}");
    }
}
