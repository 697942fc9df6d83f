//! Saving the chain's state (what the DSP worker does on its per-frame
//! thread when asked) allocates nothing, and a chain restored from a state
//! takes IMU samples without allocating.

use alloc_counter::{allocations_during, CountingAllocator};
use dimrad_core::imu::ImuSample;
use dimrad_core::radar_config::RadarConfig;
use dimrad_dimensioning::pipeline::Mount;
use dimrad_pipeline::{FramePipeline, PipelineConfig};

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
