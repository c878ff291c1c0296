//! [`StepFlags`]: the status bits of one control step (the runtime's module
//! docs, "What the runtime cannot handle, flagged" and "Bad data").

/// Status bits of one control step (a small bitflags-like set).
///
/// Bits 0–4 are events, bits `32 + i` say that joint `i`'s torque was
/// saturated (Eq. 29); at most 32 joints are supported.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct StepFlags(u64);

impl StepFlags {
    /// No flag.
    pub const EMPTY: StepFlags = StepFlags(0);
    /// A measurement (or reference) was NaN/∞: the last estimate was held.
    pub const FAULT: StepFlags = StepFlags(1);
    /// Φ was outside the scheduling polytope and was clamped to it.
    pub const PHI_CLAMPED: StepFlags = StepFlags(1 << 1);
    /// Some ψ_i of Eq. (30) was outside `[0, 1]` (or NaN) and was clamped.
    pub const PSI_CLAMPED: StepFlags = StepFlags(1 << 2);
    /// First good step after a fault: the estimator was re-initialised.
    pub const RECOVERED: StepFlags = StepFlags(1 << 3);
    /// (Simulator) a joint hit its position limit during the period.
    pub const HARD_STOP: StepFlags = StepFlags(1 << 4);
    /// The state estimate left the plausibility box and was projected back onto it.
    pub const ESTIMATE_CLAMPED: StepFlags = StepFlags(1 << 5);
    /// (Timed steps, [`step_at`]) the measured period since the last step
    /// differs from Ts by more than [`RuntimeModel::timing_tolerance`]·Ts, or
    /// the timestamp is not finite or not increasing.
    pub const TIMING: StepFlags = StepFlags(1 << 6);
    /// The disturbance estimate τ̂_F is ringing: alternating swings that do
    /// not decay, faster than a quarter second, above 2 % of ū, for three
    /// cycles ([`crate::delay::RingingDetector`]); the sign of a loop whose
    /// delay the design does not know.
    pub const RINGING: StepFlags = StepFlags(1 << 7);
    const SAT_SHIFT: u32 = 32;
    /// Most joints whose saturation bits fit.
    pub const MAX_JOINTS: usize = 32;

    /// The raw bits.
    pub fn bits(self) -> u64 {
        self.0
    }
    /// From raw bits.
    pub fn from_bits(bits: u64) -> StepFlags {
        StepFlags(bits)
    }
    /// Whether every bit of `other` is set.
    pub fn contains(self, other: StepFlags) -> bool {
        self.0 & other.0 == other.0
    }
    /// Sets the bits of `other`.
    pub fn insert(&mut self, other: StepFlags) {
        self.0 |= other.0;
    }
    /// Clears every bit.
    pub fn clear(&mut self) {
        self.0 = 0;
    }
    /// The saturation bit of joint `i`.
    pub fn saturated_joint(i: usize) -> StepFlags {
        if i < Self::MAX_JOINTS {
            StepFlags(1 << (Self::SAT_SHIFT + i as u32))
        } else {
            StepFlags(0)
        }
    }
    /// Whether joint `i` was saturated.
    pub fn saturated(self, i: usize) -> bool {
        i < Self::MAX_JOINTS && self.contains(Self::saturated_joint(i))
    }
    /// Whether any joint was saturated.
    pub fn any_saturated(self) -> bool {
        self.0 >> Self::SAT_SHIFT != 0
    }
    /// Whether a fault was flagged.
    pub fn fault(self) -> bool {
        self.contains(Self::FAULT)
    }
}

#[cfg(test)]
mod tests {
    use super::StepFlags;

    #[test]
    fn flags_are_independent_bits() {
        let mut f = StepFlags::EMPTY;
        assert!(!f.fault() && !f.any_saturated());
        f.insert(StepFlags::FAULT);
        f.insert(StepFlags::saturated_joint(1));
        assert!(f.fault() && f.saturated(1) && !f.saturated(0) && f.any_saturated());
        assert!(!f.contains(StepFlags::PHI_CLAMPED));
        f.insert(StepFlags::saturated_joint(31));
        assert!(f.saturated(31));
        assert_eq!(StepFlags::saturated_joint(32), StepFlags::EMPTY);
        assert_eq!(StepFlags::from_bits(f.bits()), f);
        f.clear();
        assert_eq!(f, StepFlags::EMPTY);
    }
}
