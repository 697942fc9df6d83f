mod common;
use dimrad_dimensioning::pipeline::{Dimensioner, DimensioningConfig, Mount};
#[test]
fn cnt() {
    let gamma_rad = (-24f32).to_radians();
    let targets = common::stair_targets(gamma_rad);
    let mount = Mount {
        height_cm: 44.0,
        tilt_rad: (-20f32).to_radians(),
    };
    let mut d = Dimensioner::new(DimensioningConfig::default(), mount, None);
    d.process(&targets, gamma_rad);
    std::env::set_var("CNT", "1");
    let e = d.process(&targets, gamma_rad);
    eprintln!("{:?}", e.staircase);
}
