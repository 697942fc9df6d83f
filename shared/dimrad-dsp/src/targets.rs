//! The chain's output: a fixed-capacity list of targets, strongest first.
//!
//! ```
//! use dimrad_core::geometry::RadarTarget;
//! use dimrad_dsp::targets::TargetList;
//!
//! let mut list = TargetList::with_capacity(2);
//! let target = |power_db| RadarTarget { range_m: 1.0, angle_rad: 0.0, power_db, snr_db: 20.0 };
//! list.push(target(40.0));
//! list.push(target(60.0));
//! list.push(target(50.0));
//! let powers: Vec<f32> = list.iter().map(|t| t.power_db).collect();
//! assert_eq!(powers, [60.0, 50.0]);
//! assert_eq!(list.dropped(), 1);
//! ```

pub use dimrad_core::geometry::RadarTarget;

/// Targets of one frame, strongest first, in storage reserved at creation.
#[derive(Debug, Clone, PartialEq)]
pub struct TargetList {
    targets: Vec<RadarTarget>,
    capacity: usize,
    dropped: usize,
}

impl TargetList {
    /// An empty list that holds up to `capacity` targets (allocates; start-up).
    pub fn with_capacity(capacity: usize) -> Self {
        Self {
            targets: Vec::with_capacity(capacity),
            capacity,
            dropped: 0,
        }
    }

    /// Empties the list and resets the dropped count; keeps the storage.
    pub fn clear(&mut self) {
        self.targets.clear();
        self.dropped = 0;
    }

    /// Inserts `target` in order of decreasing power. When the list is full,
    /// the weakest of the list and `target` is dropped and counted.
    pub fn push(&mut self, target: RadarTarget) {
        let at = self
            .targets
            .partition_point(|kept| kept.power_db >= target.power_db);
        if self.targets.len() == self.capacity {
            self.dropped += 1;
            if at == self.capacity {
                return;
            }
            self.targets.pop();
        }
        self.targets.insert(at, target);
    }

    /// The targets, strongest first.
    pub fn as_slice(&self) -> &[RadarTarget] {
        &self.targets
    }

    /// Iterates over the targets, strongest first.
    pub fn iter(&self) -> std::slice::Iter<'_, RadarTarget> {
        self.targets.iter()
    }

    /// Targets in the list.
    pub fn len(&self) -> usize {
        self.targets.len()
    }

    /// Whether the list holds no target.
    pub fn is_empty(&self) -> bool {
        self.targets.is_empty()
    }

    /// Most targets the list holds.
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// Targets detected in the frame that did not fit (the weakest ones).
    pub fn dropped(&self) -> usize {
        self.dropped
    }
}

impl<'a> IntoIterator for &'a TargetList {
    type Item = &'a RadarTarget;
    type IntoIter = std::slice::Iter<'a, RadarTarget>;

    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(power_db: f32) -> RadarTarget {
        RadarTarget {
            range_m: 1.0,
            angle_rad: 0.0,
            power_db,
            snr_db: 0.0,
        }
    }

    #[test]
    fn a_full_list_keeps_the_strongest_and_counts_the_rest() {
        let mut list = TargetList::with_capacity(3);
        for power in [1.0, 5.0, 3.0, 4.0, 0.5, 6.0] {
            list.push(target(power));
        }
        let kept: Vec<f32> = list.iter().map(|t| t.power_db).collect();
        assert_eq!(kept, [6.0, 5.0, 4.0]);
        assert_eq!(list.dropped(), 3);
        assert_eq!(list.capacity(), 3);
        list.clear();
        assert!(list.is_empty());
        assert_eq!(list.dropped(), 0);
    }

    #[test]
    fn a_zero_capacity_list_counts_everything() {
        let mut list = TargetList::with_capacity(0);
        list.push(target(1.0));
        assert_eq!((list.len(), list.dropped()), (0, 1));
    }
}
