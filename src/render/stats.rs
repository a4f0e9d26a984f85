//! Ray counts by kind, gathered per tile and summed: no shared counters on the hot path.

use crate::accel::TraversalStats;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayStats {
    pub primary: u64,
    pub shadow: u64,
    pub reflected: u64,
    pub refracted: u64,
    pub traversal: TraversalStats,
}

impl RayStats {
    pub fn total_rays(&self) -> u64 {
        self.primary + self.shadow + self.reflected + self.refracted
    }
}

impl std::ops::AddAssign for RayStats {
    fn add_assign(&mut self, o: Self) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflected += o.reflected;
        self.refracted += o.refracted;
        self.traversal += o.traversal;
    }
}
