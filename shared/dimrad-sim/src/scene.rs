//! The staircase scene: its profile, its corners, its scatterers and what a
//! radar at a given position can see of them.
//!
//! World frame: the sagittal plane with x forward (toward the stairs) and y
//! up, the first riser at x = 0 and the floor at y = 0; points carry a third,
//! lateral coordinate for things beside the walker's plane (side wall,
//! another person). The staircase is an extrusion of its profile, so
//! occlusion is decided in the sagittal plane.
//!
//! ```
//! use dimrad_sim::params::{ScatteringParams, StairParams};
//! use dimrad_sim::scene::{CornerKind, Scene};
//! use rand::SeedableRng;
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
//! let scene = Scene::new(&StairParams::default(), &ScatteringParams::default(), None, &mut rng);
//! let nosing = scene.corners().iter().find(|c| c.kind == CornerKind::Nosing).unwrap();
//! assert_eq!(nosing.position_m, [0.0, 0.16]);
//! // From 45 cm above the floor, 2 m before the stairs, the first nosing is in sight...
//! assert!(scene.line_of_sight([-2.0, 0.45], nosing.position_m));
//! // ...but from below the first tread the second step's corner is not.
//! assert!(!scene.line_of_sight([-2.0, 0.10], [0.30, 0.16]));
//! ```

use rand::Rng;
use rand_distr::{Distribution, Exp1, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::params::{PersonParams, ScatteringParams, StairParams};

/// What a scatterer is; decides its strength and fluctuation class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ScattererKind {
    /// A stair corner (see [`CornerKind`]).
    Corner(CornerKind),
    /// A point of the distributed return of a riser or tread.
    Surface,
    /// Floor clutter and floor objects before the stairs.
    Floor,
    /// The side wall's junction with the floor and the stairs.
    Wall,
    /// A point of a moving person.
    Person,
    /// The mirror image of a corner below the floor (floor-bounce multipath).
    FloorGhost(CornerKind),
}

/// The two corners of every step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CornerKind {
    /// The convex edge at the top of a riser.
    Nosing,
    /// The concave tread–riser junction at the bottom of a riser.
    Concave,
}

/// A stair corner in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Corner {
    /// Nosing or concave.
    pub kind: CornerKind,
    /// The riser it belongs to, 1 = the first.
    pub step: u32,
    /// World (x forward, y up), m.
    pub position_m: [f64; 2],
}

/// A point scatterer: position at t = 0, constant velocity, strength.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scatterer {
    /// What it is.
    pub kind: ScattererKind,
    /// World (x forward, y up, lateral) at t = 0, m.
    pub position_m: [f64; 3],
    /// World velocity, m/s (zero for everything but a person).
    pub velocity_mps: [f64; 3],
    /// Radar cross-section, m² (the material scale included).
    pub rcs_m2: f64,
    /// Fixed reflection phase, rad (random per scatterer; 0 for a person).
    pub phase_rad: f64,
}

impl Scatterer {
    /// Position at time `t_s`, m.
    pub fn position_at(&self, t_s: f64) -> [f64; 3] {
        let [x, y, z] = self.position_m;
        let [vx, vy, vz] = self.velocity_mps;
        [x + vx * t_s, y + vy * t_s, z + vz * t_s]
    }
}

/// How far before the first riser floor objects lie, m: nearest, farthest.
const FLOOR_OBJECT_REACH_M: [f64; 2] = [0.2, 3.5];

/// Distances shorter than this count as "at the endpoint" in the occlusion
/// test, so a point on the profile does not occlude itself, m.
const ENDPOINT_TOLERANCE_M: f64 = 1e-4;

/// The staircase, its surroundings and their scatterers.
#[derive(Debug, Clone)]
pub struct Scene {
    profile: Vec<[f64; 2]>,
    corners: Vec<Corner>,
    scatterers: Vec<Scatterer>,
}

impl Scene {
    /// Builds the scene; `rng` draws the distributed scatterers' phases and
    /// the floor clutter's strengths.
    pub fn new(
        stairs: &StairParams,
        scattering: &ScatteringParams,
        person: Option<&PersonParams>,
        rng: &mut impl Rng,
    ) -> Scene {
        let profile = stair_profile(stairs);
        let corners = stair_corners(&profile, stairs.steps);
        let scale = stairs.material.rcs_scale();
        let mut scatterers = Vec::new();

        for corner in &corners {
            let mean_rcs_m2 = match corner.kind {
                CornerKind::Nosing => scattering.nosing_rcs_m2 * scale.nosing,
                CornerKind::Concave => scattering.corner_rcs_m2 * scale.corner,
            };
            let spread: f64 = StandardNormal.sample(rng);
            let rcs_m2 = mean_rcs_m2 * 10f64.powf(scattering.corner_rcs_spread_db * spread / 10.0);
            let phase_rad = rng.random_range(0.0..std::f64::consts::TAU);
            scatterers.push(point(
                ScattererKind::Corner(corner.kind),
                corner.position_m,
                0.0,
                rcs_m2,
                phase_rad,
            ));
            if scattering.floor_reflection > 0.0 && corner.position_m[1] > ENDPOINT_TOLERANCE_M {
                let [x, y] = corner.position_m;
                let ghost_rcs_m2 = rcs_m2 * scattering.floor_reflection.powi(4);
                scatterers.push(point(
                    ScattererKind::FloorGhost(corner.kind),
                    [x, -y],
                    0.0,
                    ghost_rcs_m2,
                    phase_rad + std::f64::consts::PI,
                ));
            }
        }

        // Distributed returns of risers (vertical segments) and treads: the
        // profile after the floor.
        let [riser_rcs_m2, tread_rcs_m2] = [scattering.riser_rcs_per_m, scattering.tread_rcs_per_m]
            .map(|per_m| per_m * scattering.surface_spacing_m * scale.surface);
        for segment in profile[1..].windows(2) {
            let rcs_m2 = if segment[0][0] == segment[1][0] {
                riser_rcs_m2
            } else {
                tread_rcs_m2
            };
            for position_m in interior_points(segment[0], segment[1], scattering.surface_spacing_m)
            {
                let phase_rad = rng.random_range(0.0..std::f64::consts::TAU);
                scatterers.push(point(
                    ScattererKind::Surface,
                    position_m,
                    0.0,
                    rcs_m2,
                    phase_rad,
                ));
            }
        }

        let floor_rcs_m2 = scattering.floor_rcs_per_m * scattering.floor_spacing_m;
        for position_m in interior_points(profile[0], profile[1], scattering.floor_spacing_m) {
            scatterers.push(floor_point(rng, position_m, floor_rcs_m2));
        }
        // Before the first riser (x = 0; without stairs, the same stretch of floor).
        let objects_from_m = profile[0][0].max(-FLOOR_OBJECT_REACH_M[1]);
        let objects_to_m = -FLOOR_OBJECT_REACH_M[0];
        if objects_from_m < objects_to_m {
            for _ in 0..scattering.floor_objects {
                let x_m = rng.random_range(objects_from_m..objects_to_m);
                scatterers.push(floor_point(rng, [x_m, 0.0], scattering.floor_object_rcs_m2));
            }
        }

        if let Some(offset_m) = stairs.side_wall_offset_m {
            for segment in profile.windows(2) {
                for position_m in interior_points(segment[0], segment[1], scattering.wall_spacing_m)
                {
                    let phase_rad = rng.random_range(0.0..std::f64::consts::TAU);
                    scatterers.push(point(
                        ScattererKind::Wall,
                        position_m,
                        offset_m,
                        scattering.wall_rcs_m2,
                        phase_rad,
                    ));
                }
            }
        }

        if let Some(person) = person {
            for &height_m in &person.heights_m {
                scatterers.push(Scatterer {
                    kind: ScattererKind::Person,
                    position_m: [person.start_x_m, height_m, person.lateral_offset_m],
                    velocity_mps: [person.velocity_mps, 0.0, 0.0],
                    rcs_m2: person.rcs_m2,
                    phase_rad: 0.0,
                });
            }
        }

        Scene {
            profile,
            corners,
            scatterers,
        }
    }

    /// Builds a scene of the given profile (a polyline, solid below it) and
    /// scatterers, without stair corners: for tests and custom geometry.
    pub fn from_parts(profile: Vec<[f64; 2]>, scatterers: Vec<Scatterer>) -> Scene {
        Scene {
            profile,
            corners: Vec::new(),
            scatterers,
        }
    }

    /// The profile polyline: floor, then each riser and tread, then the top
    /// landing; the ground is solid below it.
    pub fn profile(&self) -> &[[f64; 2]] {
        &self.profile
    }

    /// Every nosing and concave corner, ordered by step, nosing after the
    /// concave corner of the same riser.
    pub fn corners(&self) -> &[Corner] {
        &self.corners
    }

    /// All scatterers.
    pub fn scatterers(&self) -> &[Scatterer] {
        &self.scatterers
    }

    /// Whether the straight segment from `from_m` to `to_m` (sagittal plane)
    /// stays clear of the ground, endpoints excepted.
    pub fn line_of_sight(&self, from_m: [f64; 2], to_m: [f64; 2]) -> bool {
        let length_m = distance(from_m, to_m);
        if length_m <= 2.0 * ENDPOINT_TOLERANCE_M {
            return true;
        }
        let tolerance = ENDPOINT_TOLERANCE_M / length_m;
        !self.profile.windows(2).any(|segment| {
            segment_crossing(from_m, to_m, segment[0], segment[1])
                .is_some_and(|s| s > tolerance && s < 1.0 - tolerance)
        })
    }

    /// Whether `scatterer`, at `position_m` (its position at the time of
    /// interest), returns an echo to a radar at `radar_m`. A direct
    /// scatterer needs a line of sight; a floor ghost needs its bounce point
    /// on the floor and a clear path from there to the real corner.
    pub fn is_visible(
        &self,
        radar_m: [f64; 2],
        scatterer: &Scatterer,
        position_m: [f64; 3],
    ) -> bool {
        let target_m = [position_m[0], position_m[1]];
        match scatterer.kind {
            ScattererKind::FloorGhost(_) => {
                let real_m = [target_m[0], -target_m[1]];
                let [xr, yr] = radar_m;
                if yr <= 0.0 {
                    return false;
                }
                let bounce_x_m = xr + (target_m[0] - xr) * yr / (yr + real_m[1]);
                let [floor_start, floor_end] = [self.profile[0], self.profile[1]];
                bounce_x_m > floor_start[0]
                    && bounce_x_m < floor_end[0]
                    && self.line_of_sight(radar_m, [bounce_x_m, 0.0])
                    && self.line_of_sight([bounce_x_m, 0.0], real_m)
            }
            _ => self.line_of_sight(radar_m, target_m),
        }
    }
}

/// A floor scatterer at `position_m`: exponentially distributed RCS of mean
/// `mean_rcs_m2`, random phase.
fn floor_point(rng: &mut impl Rng, position_m: [f64; 2], mean_rcs_m2: f64) -> Scatterer {
    let strength: f64 = Exp1.sample(rng);
    let phase_rad = rng.random_range(0.0..std::f64::consts::TAU);
    point(
        ScattererKind::Floor,
        position_m,
        0.0,
        mean_rcs_m2 * strength,
        phase_rad,
    )
}

fn point(
    kind: ScattererKind,
    xy_m: [f64; 2],
    lateral_m: f64,
    rcs_m2: f64,
    phase_rad: f64,
) -> Scatterer {
    Scatterer {
        kind,
        position_m: [xy_m[0], xy_m[1], lateral_m],
        velocity_mps: [0.0; 3],
        rcs_m2,
        phase_rad,
    }
}

/// How far a scene without steps extends its floor ahead, m: beyond the
/// radar's range.
const FLOOR_ONLY_END_M: f64 = 10.0;

/// Floor from `floor_start_m` to the first riser, then riser, tread, riser,
/// ..., and the top landing; without steps, the floor on to
/// [`FLOOR_ONLY_END_M`].
fn stair_profile(stairs: &StairParams) -> Vec<[f64; 2]> {
    if stairs.steps == 0 {
        return vec![[stairs.floor_start_m, 0.0], [FLOOR_ONLY_END_M, 0.0]];
    }
    let mut profile = vec![[stairs.floor_start_m, 0.0], [0.0, 0.0]];
    let (mut x_m, mut y_m) = (0.0, 0.0);
    for step in 1..=stairs.steps {
        let (depth_m, height_m) = if step == 1 {
            (
                stairs.depth_m + stairs.first_step_depth_delta_m,
                stairs.height_m + stairs.first_step_height_delta_m,
            )
        } else {
            (stairs.depth_m, stairs.height_m)
        };
        y_m += height_m;
        profile.push([x_m, y_m]);
        x_m += if step == stairs.steps {
            stairs.landing_depth_m.max(stairs.depth_m)
        } else {
            depth_m
        };
        profile.push([x_m, y_m]);
    }
    profile
}

/// Profile vertices 1, 2, 3, ... alternate: bottom of riser 1 (concave), top
/// of riser 1 (nosing), bottom of riser 2, ...
fn stair_corners(profile: &[[f64; 2]], steps: u32) -> Vec<Corner> {
    (1..=steps)
        .flat_map(|step| {
            let bottom = profile[2 * step as usize - 1];
            let top = profile[2 * step as usize];
            [
                Corner {
                    kind: CornerKind::Concave,
                    step,
                    position_m: bottom,
                },
                Corner {
                    kind: CornerKind::Nosing,
                    step,
                    position_m: top,
                },
            ]
        })
        .collect()
}

/// Points every `spacing_m` along the segment, endpoints excluded (the
/// corners are scatterers of their own).
fn interior_points(a: [f64; 2], b: [f64; 2], spacing_m: f64) -> Vec<[f64; 2]> {
    let length_m = distance(a, b);
    let count = (length_m / spacing_m).round() as usize;
    (1..count)
        .map(|i| {
            let s = i as f64 / count as f64;
            [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]
        })
        .collect()
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (b[0] - a[0]).hypot(b[1] - a[1])
}

/// Where segment a→b crosses segment p→q, as the fraction s along a→b;
/// `None` when they do not cross or are parallel.
fn segment_crossing(a: [f64; 2], b: [f64; 2], p: [f64; 2], q: [f64; 2]) -> Option<f64> {
    let d = [b[0] - a[0], b[1] - a[1]];
    let e = [q[0] - p[0], q[1] - p[1]];
    let denominator = d[0] * e[1] - d[1] * e[0];
    if denominator.abs() < 1e-15 {
        return None;
    }
    let w = [p[0] - a[0], p[1] - a[1]];
    let s = (w[0] * e[1] - w[1] * e[0]) / denominator;
    let u = (w[0] * d[1] - w[1] * d[0]) / denominator;
    ((0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&u)).then_some(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn scene(stairs: &StairParams) -> Scene {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        Scene::new(stairs, &ScatteringParams::default(), None, &mut rng)
    }

    #[test]
    fn consecutive_corners_are_one_step_apart() {
        let stairs = StairParams {
            depth_m: 0.28,
            height_m: 0.17,
            first_step_height_delta_m: 0.01,
            ..StairParams::default()
        };
        let scene = scene(&stairs);
        let nosings: Vec<_> = scene
            .corners()
            .iter()
            .filter(|c| c.kind == CornerKind::Nosing)
            .collect();
        assert_eq!(nosings.len(), 4);
        assert!((nosings[0].position_m[1] - 0.18).abs() < 1e-12);
        let [x1, y1] = nosings[1].position_m;
        let [x2, y2] = nosings[2].position_m;
        assert!((x2 - x1 - 0.28).abs() < 1e-12 && (y2 - y1 - 0.17).abs() < 1e-12);
    }

    #[test]
    fn a_nosing_hides_the_concave_corner_behind_it_from_a_low_radar() {
        let scene = scene(&StairParams::default());
        // Step 2's concave corner sits at tread 1 height (0.16 m) behind the first nosing.
        let corner = [0.30, 0.16];
        assert!(scene.line_of_sight([-1.0, 0.45], corner));
        assert!(!scene.line_of_sight([-1.0, 0.12], corner));
        // The floor hides nothing above it; points below the floor are never seen.
        assert!(scene.line_of_sight([-1.0, 0.45], [-0.5, 0.0]));
        assert!(!scene.line_of_sight([-1.0, 0.45], [-0.5, -0.2]));
    }

    #[test]
    fn a_riser_face_returns_only_above_the_sight_line_over_the_nosing_below() {
        // Default stairs (d 0.30, h 0.16): riser 4 stands at x = 0.90 from
        // y = 0.48 to 0.64, and nosing 3 is at (0.60, 0.48). A radar 0.40 m
        // up and 0.30 m before the first riser is below tread 3 (3h > h_r):
        // it sees riser 4 above the line through nosing 3, not its concave
        // corner and not the face below that line.
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let scattering = ScatteringParams {
            surface_spacing_m: 0.01,
            ..ScatteringParams::default()
        };
        let scene = Scene::new(&StairParams::default(), &scattering, None, &mut rng);
        let radar_m = [-0.30, 0.40];
        let riser_4: Vec<_> = scene
            .scatterers()
            .iter()
            .filter(|s| s.kind == ScattererKind::Surface && (s.position_m[0] - 0.90).abs() < 1e-12)
            .map(|s| [s.position_m[0], s.position_m[1]])
            .collect();
        assert_eq!(riser_4.len(), 15, "{riser_4:?}");
        let sight_line_y_m = 0.48 + (0.48 - 0.40) / (0.60 + 0.30) * 0.30;
        for &point_m in &riser_4 {
            assert_eq!(
                scene.line_of_sight(radar_m, point_m),
                point_m[1] > sight_line_y_m,
                "{point_m:?}"
            );
        }
        assert!(riser_4.iter().filter(|p| p[1] < sight_line_y_m).count() >= 2);
        assert!(!scene.line_of_sight(radar_m, [0.90, 0.48]));
        assert!(scene.line_of_sight(radar_m, [0.90, 0.64]));
    }

    #[test]
    fn floor_objects_lie_before_the_stairs_and_risers_and_treads_have_their_own_strengths() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let scattering = ScatteringParams {
            floor_objects: 3,
            floor_object_rcs_m2: 10.0,
            floor_rcs_per_m: 0.0,
            riser_rcs_per_m: 0.05,
            tread_rcs_per_m: 0.01,
            corner_rcs_spread_db: 0.0,
            ..ScatteringParams::default()
        };
        let scene = Scene::new(&StairParams::default(), &scattering, None, &mut rng);
        let objects: Vec<_> = scene
            .scatterers()
            .iter()
            .filter(|s| s.kind == ScattererKind::Floor && s.rcs_m2 > 0.0)
            .collect();
        assert_eq!(objects.len(), 3);
        for object in objects {
            let [x, y, _] = object.position_m;
            assert!((-3.5..-0.2).contains(&x) && y == 0.0, "{object:?}");
        }
        for surface in scene
            .scatterers()
            .iter()
            .filter(|s| s.kind == ScattererKind::Surface)
        {
            let on_a_riser = scene
                .corners()
                .iter()
                .any(|c| (c.position_m[0] - surface.position_m[0]).abs() < 1e-12);
            let per_m = if on_a_riser { 0.05 } else { 0.01 };
            assert!((surface.rcs_m2 - per_m * 0.03).abs() < 1e-15, "{surface:?}");
        }
        let nosing = scene
            .scatterers()
            .iter()
            .find(|s| s.kind == ScattererKind::Corner(CornerKind::Nosing))
            .unwrap();
        assert_eq!(nosing.rcs_m2, 0.05, "no spread: the class mean");
    }

    #[test]
    fn a_floor_ghost_needs_its_bounce_point_on_the_floor() {
        let scene = scene(&StairParams::default());
        let ghost = scene
            .scatterers()
            .iter()
            .find(|s| s.kind == ScattererKind::FloorGhost(CornerKind::Nosing))
            .unwrap();
        assert!(scene.is_visible([-2.0, 0.45], ghost, ghost.position_m));
        // Right at the riser, the bounce toward step 2's nosing would fall on
        // the first tread (x ≥ 0), which is not floor: no ghost.
        assert!(!scene.is_visible([-0.01, 0.45], ghost, [0.3, -0.32, 0.0]));
    }
}
