//! Rays traced and work skipped, by kind.

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera rays.
    pub primary: u64,
    /// Shadow (any-hit) rays.
    pub shadow: u64,
    /// Mirror reflection rays.
    pub reflection: u64,
    /// Diffuse bounce rays of global illumination (`--gi path`).
    pub indirect: u64,
    /// Shadow rays not traced because the point was classified fully lit or in umbra.
    pub shadow_skipped: u64,
    /// Reflection rays not traced because Russian roulette ended the path.
    pub reflection_skipped: u64,
    /// Pixel samples not taken because adaptive supersampling had stopped the pixel.
    pub samples_skipped: u64,
    /// Probes of pixel centres traced and then dropped: their pixels were not smooth, and
    /// took the sequence's samples instead (`render::PassPlan::probe`).
    pub probes_dropped: u64,
}

impl RayCounts {
    /// All rays.
    pub fn total(&self) -> u64 {
        self.primary + self.shadow + self.reflection + self.indirect
    }
    /// Adds another count.
    pub fn add(&mut self, o: &RayCounts) {
        self.primary += o.primary;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.indirect += o.indirect;
        self.shadow_skipped += o.shadow_skipped;
        self.reflection_skipped += o.reflection_skipped;
        self.samples_skipped += o.samples_skipped;
        self.probes_dropped += o.probes_dropped;
    }
}
