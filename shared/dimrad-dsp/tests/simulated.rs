//! The chain on the simulator's cubes of a whole approach: in the frames
//! taken in stance (where stationary stairs stay in the zero-Doppler bin),
//! the detected targets sit on the staircase's visible corners.

use dimrad_core::radar_config::RadarConfig;
use dimrad_dsp::{DspChain, DspConfig};
use dimrad_sim::params::SimParams;
use dimrad_sim::simulation::{Simulation, DEFAULT_CFG};

#[test]
fn stance_frames_show_the_visible_corners() {
    let radar = RadarConfig::parse(DEFAULT_CFG, "iwr1642_dimrad.cfg").unwrap();
    let mut chain = DspChain::new(&radar, &DspConfig::default()).unwrap();
    let mut simulation =
        Simulation::new(DEFAULT_CFG, "iwr1642_dimrad.cfg", &SimParams::default(), 1).unwrap();
    let mut cube = simulation.new_cube();
    let (mut stance_frames, mut frames_on_a_corner, mut targets_on_corners, mut targets) =
        (0, 0, 0, 0);
    while let Some(truth) = simulation.next_frame(&mut cube) {
        if !truth.stance {
            continue;
        }
        stance_frames += 1;
        let list = chain.process(cube.view(), None);
        let on_a_corner = |range_m: f32, angle_rad: f32| {
            truth.corners.iter().filter(|c| c.visible).any(|corner| {
                (f64::from(range_m) - corner.range_m).abs() < 0.06
                    && (f64::from(angle_rad.to_degrees()) - corner.angle_deg).abs() < 4.0
            })
        };
        let mut any = false;
        for target in list.iter().take(4) {
            targets += 1;
            if on_a_corner(target.range_m, target.angle_rad) {
                targets_on_corners += 1;
                any = true;
            }
        }
        frames_on_a_corner += usize::from(any);
    }
    assert!(stance_frames >= 10, "{stance_frames} stance frames");
    assert!(
        frames_on_a_corner * 10 >= stance_frames * 8,
        "a corner among the 4 strongest targets in {frames_on_a_corner} of {stance_frames} stance frames"
    );
    assert!(
        targets_on_corners * 2 >= targets,
        "{targets_on_corners} of the {targets} strongest targets on corners"
    );
}
