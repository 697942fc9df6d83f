//! A staircase seen by the radar, for the allocation test and the bench.

use dimrad_core::geometry::RadarTarget;
use dimrad_dimensioning::network::{
    EnhancementNetwork, Layers, Normalisation, TrainingMetadata, INPUTS,
};

/// Nosings and concave corners of 5 steps (30 × 17 cm) 1.2 m ahead of a
/// radar 44 cm up, as targets at inclination `gamma_rad`, strongest first,
/// with two floor clutter targets.
pub fn stair_targets(gamma_rad: f32) -> Vec<RadarTarget> {
    let mut targets = Vec::new();
    for step in 0..5 {
        let x = 1.2 + 0.3 * step as f32;
        let y = -0.44 + 0.17 * (step + 1) as f32;
        for (dx, dy, power_db) in [(0.0, 0.0, 40.0), (0.0, -0.17, 34.0)] {
            let (x, y) = (x + dx, y + dy);
            targets.push(RadarTarget {
                range_m: x.hypot(y),
                angle_rad: y.atan2(x) - gamma_rad,
                power_db: power_db - 3.0 * step as f32,
                snr_db: 20.0,
            });
        }
    }
    targets.push(RadarTarget {
        range_m: 0.8,
        angle_rad: -0.3,
        power_db: 20.0,
        snr_db: 8.0,
    });
    targets.push(RadarTarget {
        range_m: 0.9,
        angle_rad: -0.2,
        power_db: 19.0,
        snr_db: 7.0,
    });
    targets.sort_by(|a, b| b.power_db.total_cmp(&a.power_db));
    targets
}

/// A network with arbitrary but fixed weights (its accuracy is not the point).
pub fn some_network() -> EnhancementNetwork {
    let mut layers = Layers::zeros();
    for (block, parameters) in layers.parameters_mut().into_iter().enumerate() {
        for (index, value) in parameters.iter_mut().enumerate() {
            *value = ((block * 31 + index * 7) % 13) as f32 / 13.0 - 0.5;
        }
    }
    EnhancementNetwork {
        layers,
        normalisation: Normalisation {
            input_mean: [2.0, -0.3, 2.3, -0.2, 44.0, -0.35],
            input_std: [1.0; INPUTS],
            output_mean: [0.0, 0.0],
            output_std: [1.0, 1.0],
        },
        metadata: TrainingMetadata {
            dataset: "none".to_string(),
            validation: None,
            seed: 0,
            epochs: 0,
            kept_epoch: 0,
            corrected_outputs: [true; 2],
            validation_gain_standard_errors: None,
            batch_size: 1,
            learning_rate: 0.0,
            train_samples: 0,
            validation_samples: 0,
            final_train_loss: 0.0,
            final_validation_loss: None,
        },
    }
}
