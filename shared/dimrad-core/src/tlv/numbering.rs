//! The system's own frame index for a UART stream, from the device's
//! frameNumber (conventions, "UART TLV frames").
//!
//! The TLV header carries no checksum, so one corrupted frameNumber must not
//! move the index: [`FrameNumbering`] gives every accepted frame an index
//! that only goes forward, counts the frames the device's numbers say were
//! lost only when the jump is plausible, and takes any other number (a jump
//! backwards, an absurd jump forward) as a glitch: the frame keeps the next
//! index and is counted in [`NumberingStats::glitches`]. Whichever numbering
//! the following frames continue (the old one: it was a corrupted number;
//! the new one: the device restarted its count) is followed from then on.
//! A repeated number is a duplicate and is dropped.
//!
//! ```
//! use dimrad_core::tlv::{FrameNumbering, Numbered};
//!
//! let mut numbering = FrameNumbering::starting_at(0);
//! let indices: Vec<_> = [14, 15, 5, 16, 18]
//!     .iter()
//!     .map(|&n| numbering.number(n, 10).map(|f: Numbered| f.index))
//!     .collect();
//! assert_eq!(indices, [Some(0), Some(1), Some(2), Some(3), Some(5)]);
//! assert_eq!(numbering.stats().glitches, 1);
//! assert_eq!(numbering.stats().frames_lost, 1);
//! ```

/// The longest gap of a recorded UART capture (which has no arrival times)
/// whose frame numbers count as frames lost; a longer jump is a glitch.
pub const RECORDING_MAX_GAP_S: f64 = 10.0;

/// The `max_jump` of [`FrameNumbering::number`] for a recorded capture of
/// `frame_period_s` per frame: [`RECORDING_MAX_GAP_S`] of frames.
pub fn recording_max_jump(frame_period_s: f64) -> u64 {
    let frames = RECORDING_MAX_GAP_S / frame_period_s;
    if frames.is_finite() && frames >= 1.0 {
        frames as u64
    } else {
        1
    }
}

/// Counters of a [`FrameNumbering`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct NumberingStats {
    /// Frames the device's numbers skipped (a plausible jump forward).
    pub frames_lost: u64,
    /// Frames whose number no plausible jump explains (backwards, or further
    /// ahead than allowed): kept with the next index, not counted as lost.
    pub glitches: u64,
    /// Frames dropped because they repeated the previous frame's number.
    pub duplicates: u64,
}

/// One frame's place in the stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Numbered {
    /// The system's index of the frame.
    pub index: u64,
    /// Frames lost just before this one (0 unless the number jumped).
    pub lost_before: u64,
}

/// Assigns the system's forward-only frame index to the frames of one UART
/// stream (see the module documentation).
#[derive(Debug, Clone)]
pub struct FrameNumbering {
    /// The device number the index follows, and the index it got.
    reference: Option<(u32, u64)>,
    /// The number of the last glitch, and its index: if the next frames
    /// continue it, the device renumbered its frames.
    candidate: Option<(u32, u64)>,
    /// Glitches since the reference: frames that took an index between it
    /// and the next accepted frame (they were not lost).
    glitches_since_reference: u64,
    next_index: u64,
    stats: NumberingStats,
}

impl FrameNumbering {
    /// A numbering whose first frame gets index `first_index`.
    pub fn starting_at(first_index: u64) -> Self {
        Self {
            reference: None,
            candidate: None,
            glitches_since_reference: 0,
            next_index: first_index,
            stats: NumberingStats::default(),
        }
    }

    /// The index the next frame gets if it follows the last one.
    pub fn next_index(&self) -> u64 {
        self.next_index
    }

    /// Counters so far.
    pub fn stats(&self) -> NumberingStats {
        self.stats
    }

    /// A new stream (the device configured again numbers from 1): the next
    /// frame is not compared with the old numbers, and its index lies
    /// `skipped_frames` after the next one (the frame periods the outage took).
    pub fn new_stream(&mut self, skipped_frames: u64) {
        self.reference = None;
        self.candidate = None;
        self.glitches_since_reference = 0;
        self.next_index = self.next_index.saturating_add(skipped_frames);
    }

    /// Moves the next index up to at least `index` (a frame due later than
    /// the numbering alone says); never back.
    pub fn skip_to(&mut self, index: u64) {
        self.next_index = self.next_index.max(index);
    }

    /// Numbers the frame with device number `number`; `max_jump` is the
    /// largest forward step of the numbers that counts as frames lost (at
    /// least 1). `None`: a duplicate, to be dropped.
    pub fn number(&mut self, number: u32, max_jump: u64) -> Option<Numbered> {
        let Some((last, last_index)) = self.reference else {
            return Some(self.accept(number, self.next_index, 0));
        };
        let step = u64::from(number.wrapping_sub(last));
        if step == 0 {
            self.stats.duplicates += 1;
            return None;
        }
        if step <= max_jump.max(1) {
            let index = (last_index + step).max(self.next_index);
            return Some(self.accept(number, index, step - 1));
        }
        if let Some((glitch, glitch_index)) = self.candidate {
            let step = u64::from(number.wrapping_sub(glitch));
            if step == 0 {
                self.stats.duplicates += 1;
                return None;
            }
            if step <= max_jump.max(1) {
                // The numbers continue the jump: the device renumbered.
                let index = (glitch_index + step).max(self.next_index);
                return Some(self.accept(number, index, step - 1));
            }
        }
        self.stats.glitches += 1;
        self.glitches_since_reference += 1;
        let index = self.next_index;
        self.candidate = Some((number, index));
        self.next_index = index + 1;
        Some(Numbered {
            index,
            lost_before: 0,
        })
    }

    /// Accepts `number` at `index`; `skipped` numbers lay between it and
    /// the number it follows, of which the glitches since took indices.
    fn accept(&mut self, number: u32, index: u64, skipped: u64) -> Numbered {
        let lost_before = skipped.saturating_sub(self.glitches_since_reference);
        self.stats.frames_lost += lost_before;
        self.reference = Some((number, index));
        self.candidate = None;
        self.glitches_since_reference = 0;
        self.next_index = index + 1;
        Numbered { index, lost_before }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn indices(numbers: &[u32], max_jump: u64) -> (Vec<Option<u64>>, NumberingStats) {
        let mut numbering = FrameNumbering::starting_at(0);
        let indices = numbers
            .iter()
            .map(|&n| numbering.number(n, max_jump).map(|f| f.index))
            .collect();
        (indices, numbering.stats())
    }

    #[test]
    fn a_corrupted_number_is_a_counted_glitch_not_a_loss() {
        let (got, stats) = indices(&[29, 2_147_483_678, 31, 32, 34], 10);
        assert_eq!(got, [Some(0), Some(1), Some(2), Some(3), Some(5)]);
        assert_eq!(stats.glitches, 1);
        // Frame 30 arrived (with a corrupted number); 33 was lost.
        assert_eq!(stats.frames_lost, 1);
    }

    #[test]
    fn a_backward_jump_that_continues_is_followed_as_a_renumbered_stream() {
        let (got, stats) = indices(&[7, 8, 1, 2, 3, 5], 10);
        assert_eq!(got, [Some(0), Some(1), Some(2), Some(3), Some(4), Some(6)]);
        assert_eq!(stats.glitches, 1);
        assert_eq!(stats.frames_lost, 1);
    }

    #[test]
    fn an_all_ones_number_never_moves_the_index_and_duplicates_are_dropped() {
        let (got, stats) = indices(&[1, 2, 3, u32::MAX, 4, 4, 5], 10);
        assert_eq!(
            got,
            [Some(0), Some(1), Some(2), Some(3), Some(4), None, Some(5)]
        );
        assert_eq!(stats.glitches, 1);
        assert_eq!(stats.duplicates, 1);
        assert_eq!(stats.frames_lost, 0);
    }

    #[test]
    fn the_number_wrap_is_consecutive() {
        let (got, stats) = indices(&[u32::MAX - 1, u32::MAX, 0, 1], 10);
        assert_eq!(got, [Some(0), Some(1), Some(2), Some(3)]);
        assert_eq!(stats, NumberingStats::default());
    }

    #[test]
    fn a_new_stream_continues_after_the_skipped_frames() {
        let mut numbering = FrameNumbering::starting_at(40);
        assert_eq!(numbering.number(59, 10).unwrap().index, 40);
        numbering.new_stream(5);
        assert_eq!(numbering.number(1, 10).unwrap().index, 46);
        numbering.skip_to(30);
        assert_eq!(numbering.number(2, 10).unwrap().index, 47);
        assert_eq!(numbering.stats().frames_lost, 0);
    }
}
