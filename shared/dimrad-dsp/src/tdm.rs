//! The TDM phase step, measured and removed at each detected range bin.
//!
//! The transmitters take turns (time-division MIMO): TX slot s of a loop
//! starts s·T_ch after slot 0. A scene point whose range changes at ṙ —
//! every point, while the radar on the shank moves — turns by 4π·ṙ·T_ch/λ
//! per chirp, so the array positions of slot s carry an extra phase
//! s·4π·ṙ·T_ch/λ that no angle has. Over the 8 positions of two slots that
//! step reads as a tilt of the array's phase: a shift of sin θ by about
//! δ/(5.25π) for a step δ, 0.7° per m/s with the Table I profile (64 µs
//! chirps at 77 GHz). The zero-Doppler slice keeps every point within the
//! Doppler bin (±0.95 m/s), so a walking leg biases every angle.
//!
//! The same motion turns the slow-time phase from loop to loop: the loops
//! of the frame's second half lie L/2 loops (L·N_tx/2 chirps) after those
//! of its first half. At a detected range bin, the phase of
//! Σ late·conj(early) over the array positions is that turn, measured on
//! the bin's own scatterers (unambiguous within the zero-Doppler bin's main
//! lobe). Divided by the chirps between the halves it gives the phase per
//! chirp, and the positions of slot s are rotated back by s times it before
//! the angle FFT. No IMU and no setting: the frame measures its own motion.
//!
//! ```
//! use dimrad_dsp::tdm::TdmPhaseStep;
//! use num_complex::Complex;
//!
//! // 2 slots × 1 receiver, 8 loops: positions 0 (slot 0) and 1 (slot 1).
//! let step = TdmPhaseStep::new(&[0, 1], 1, 8).unwrap();
//! let per_chirp_rad = 0.05f32;
//! // Early loops 0..4, late 4..8: 8 chirps apart.
//! let early = [Complex::from_polar(4.0, 0.0), Complex::from_polar(4.0, 0.3 + per_chirp_rad)];
//! let late = [Complex::from_polar(4.0, 8.0 * per_chirp_rad), Complex::from_polar(4.0, 0.3 + 9.0 * per_chirp_rad)];
//! let slots = step.slot_rotations(|p| early[p], |p| early[p] + late[p]);
//! // Slot 1 is turned back by one chirp's phase.
//! assert!((slots[1].arg() + per_chirp_rad).abs() < 1e-5);
//! assert_eq!(slots[0], Complex::new(1.0, 0.0));
//! ```

use num_complex::Complex;

/// Most TX slots per loop (the IWR1642 has 2 transmitters, others 3).
pub const MAX_SLOTS: usize = 4;

/// What the correction needs of the frame's layout, fixed at start-up.
#[derive(Debug, Clone)]
pub struct TdmPhaseStep {
    /// TX slot of each array position.
    slot_of_position: Box<[usize]>,
    /// Loops summed into the early half (the first ⌊L/2⌋).
    early_loops: usize,
    /// Chirps between the early and late halves' centres, L·N_tx/2.
    chirps_between_halves: f32,
}

impl TdmPhaseStep {
    /// The correction for an array whose `[slot][rx]` lies at array position
    /// `position[slot · rx_channels + rx]`, with `loops` loops per frame
    /// (allocates; start-up). `None` when nothing can be measured or
    /// corrected: a single slot (no step), fewer than 2 loops (no halves)
    /// or more than [`MAX_SLOTS`] slots.
    pub fn new(position: &[usize], rx_channels: usize, loops: usize) -> Option<Self> {
        let slots = position.len() / rx_channels.max(1);
        if !(2..=MAX_SLOTS).contains(&slots) || loops < 2 {
            return None;
        }
        let mut slot_of_position = vec![0; position.len()].into_boxed_slice();
        for (index, &at) in position.iter().enumerate() {
            slot_of_position[at] = index / rx_channels;
        }
        Some(Self {
            slot_of_position,
            early_loops: loops / 2,
            chirps_between_halves: (loops * slots) as f32 / 2.0,
        })
    }

    /// Loops to sum into the early half.
    pub fn early_loops(&self) -> usize {
        self.early_loops
    }

    /// TX slot of array position `position`.
    pub fn slot(&self, position: usize) -> usize {
        self.slot_of_position[position]
    }

    /// The rotation of each TX slot at one range bin, from that bin's early
    /// half `early(p)` and all loops `all(p)` at array position p: slot s
    /// is turned back by s times the phase per chirp that the late half's
    /// turn against the early half shows. With no signal the rotations are
    /// 1.
    pub fn slot_rotations(
        &self,
        early: impl Fn(usize) -> Complex<f32>,
        all: impl Fn(usize) -> Complex<f32>,
    ) -> [Complex<f32>; MAX_SLOTS] {
        let turn: Complex<f32> = (0..self.slot_of_position.len())
            .map(|p| {
                let early = early(p);
                (all(p) - early) * early.conj()
            })
            .sum();
        let per_chirp_rad = if turn.norm_sqr() > 0.0 {
            turn.arg() / self.chirps_between_halves
        } else {
            0.0
        };
        std::array::from_fn(|slot| Complex::from_polar(1.0, -per_chirp_rad * slot as f32))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_slot_or_loop_has_no_step_to_correct() {
        assert!(TdmPhaseStep::new(&[0, 1, 2, 3], 4, 8).is_none());
        assert!(TdmPhaseStep::new(&[0, 1, 2, 3, 4, 5, 6, 7], 4, 1).is_none());
        let step = TdmPhaseStep::new(&[4, 5, 6, 7, 0, 1, 2, 3], 4, 7).unwrap();
        // Slots placed by the position table: slot 0 at positions 4..8.
        assert_eq!(step.slot(4), 0);
        assert_eq!(step.slot(0), 1);
        assert_eq!(step.early_loops(), 3);
    }

    #[test]
    fn silence_leaves_the_slots_unrotated() {
        let step = TdmPhaseStep::new(&[0, 1], 1, 8).unwrap();
        let zero = |_| Complex::new(0.0, 0.0);
        assert_eq!(
            step.slot_rotations(zero, zero),
            [Complex::new(1.0, 0.0); MAX_SLOTS]
        );
    }
}
