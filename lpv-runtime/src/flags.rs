//! [`StepFlags`]: the status bits of one control step (the runtime's module
//! docs, "What the runtime cannot handle, flagged" and "Bad data").

bitflags::bitflags! {
    /// Status bits of one control step.
    ///
    /// Bits 0–7 are events, bits `32 + i` say that joint `i`'s torque was
    /// saturated (Eq. 29; [`StepFlags::saturated_joint`]); at most 32 joints
    /// are supported. The bit values are part of the C ABI
    /// (`include/lpvkit.h`), controller.schema.json and the Python module.
    #[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
    pub struct StepFlags: u64 {
        /// A measurement (or reference) was NaN/∞: the last estimate was held.
        const FAULT = 1;
        /// Φ was outside the scheduling polytope and was clamped to it.
        const PHI_CLAMPED = 1 << 1;
        /// Some ψ_i of Eq. (30) was outside `[0, 1]` (or NaN) and was clamped.
        const PSI_CLAMPED = 1 << 2;
        /// First good step after a fault: the estimator was re-initialised.
        const RECOVERED = 1 << 3;
        /// (Simulator) a joint hit its position limit during the period.
        const HARD_STOP = 1 << 4;
        /// The state estimate left the plausibility box and was projected back onto it.
        const ESTIMATE_CLAMPED = 1 << 5;
        /// (Timed steps, [`step_at`](crate::step_at)) the measured period
        /// since the last step differs from Ts by more than
        /// [`RuntimeModel::timing_tolerance`](crate::RuntimeModel::timing_tolerance)·Ts,
        /// or the timestamp is not finite or not increasing.
        const TIMING = 1 << 6;
        /// The disturbance estimate τ̂_F is ringing: alternating swings that do
        /// not decay, faster than a quarter second, above 2 % of ū, for three
        /// cycles ([`crate::delay::RingingDetector`]); the sign of a loop whose
        /// delay the design does not know.
        const RINGING = 1 << 7;
        // The saturation bits, one per joint (`saturated_joint`).
        const _ = 0xFFFF_FFFF << 32;
    }
}

impl StepFlags {
    /// No flag.
    pub const EMPTY: StepFlags = StepFlags::empty();
    const SAT_SHIFT: u32 = 32;
    /// Most joints whose saturation bits fit.
    pub const MAX_JOINTS: usize = 32;

    /// Clears every bit.
    pub fn clear(&mut self) {
        *self = StepFlags::EMPTY;
    }
    /// The saturation bit of joint `i`.
    pub fn saturated_joint(i: usize) -> StepFlags {
        if i < Self::MAX_JOINTS {
            StepFlags::from_bits_retain(1 << (Self::SAT_SHIFT + i as u32))
        } else {
            StepFlags::EMPTY
        }
    }
    /// Whether joint `i` was saturated.
    pub fn saturated(self, i: usize) -> bool {
        i < Self::MAX_JOINTS && self.contains(Self::saturated_joint(i))
    }
    /// Whether any joint was saturated.
    pub fn any_saturated(self) -> bool {
        self.bits() >> Self::SAT_SHIFT != 0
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
        assert_eq!(StepFlags::from_bits(f.bits()), Some(f));
        assert_eq!(
            StepFlags::from_bits(1 << 8),
            None,
            "bits 8–31 are not defined"
        );
        f.clear();
        assert_eq!(f, StepFlags::EMPTY);
    }
}
