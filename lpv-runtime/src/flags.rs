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

    /// The event bits, 0–7: they keep their position in [`StepFlags::c_word`].
    pub const EVENTS: StepFlags = StepFlags::FAULT
        .union(StepFlags::PHI_CLAMPED)
        .union(StepFlags::PSI_CLAMPED)
        .union(StepFlags::RECOVERED)
        .union(StepFlags::HARD_STOP)
        .union(StepFlags::ESTIMATE_CLAMPED)
        .union(StepFlags::TIMING)
        .union(StepFlags::RINGING);
    /// The flag word's bit for "some joint was saturated", of every joint,
    /// including those past the [`StepFlags::C_JOINTS`] with a bit of their
    /// own (`LPVKIT_FLAG_SATURATED`).
    pub const C_SATURATED: u32 = 1 << 15;
    /// The flag word's bit of joint 0's saturation; joint `i` has bit
    /// `C_SATURATED_SHIFT + i` (`LPVKIT_FLAG_SATURATED_SHIFT`).
    pub const C_SATURATED_SHIFT: u32 = 16;
    /// How many joints have a saturation bit of their own in the flag word.
    pub const C_JOINTS: usize = 16;

    /// The 32-bit flag word of the C ABI and the Python module
    /// (`include/lpvkit.h`'s `LPVKIT_FLAG_*`, `lpvkit.FLAG_*`,
    /// docs/deploy.md) for a controller of `n_u` joints: the events in bits
    /// 0–7 as here, [`StepFlags::C_SATURATED`] if any joint was saturated,
    /// and bit `C_SATURATED_SHIFT + i` for joint `i < min(n_u, 16)`.
    pub fn c_word(self, n_u: usize) -> u32 {
        // The event bits are 0–7 (EVENTS): the cast keeps them all.
        let mut out = self.intersection(Self::EVENTS).bits() as u32;
        if self.any_saturated() {
            out |= Self::C_SATURATED;
        }
        for i in 0..n_u.min(Self::C_JOINTS) {
            if self.saturated(i) {
                out |= 1 << (Self::C_SATURATED_SHIFT + i as u32);
            }
        }
        out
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

    #[test]
    fn the_c_word_keeps_the_events_and_packs_the_joints() {
        assert_eq!(StepFlags::EVENTS.bits(), 0xFF, "the events are bits 0–7");
        for bit in 0..8 {
            let f = StepFlags::from_bits_retain(1 << bit);
            assert_eq!(f.c_word(2), 1 << bit, "event bit {bit}");
        }
        let mut f = StepFlags::saturated_joint(1);
        f.insert(StepFlags::FAULT);
        assert_eq!(f.c_word(2), 1 | 1 << 15 | 1 << 17);
        // Joint 1 of a one-joint controller has no bit of its own.
        assert_eq!(f.c_word(1), 1 | 1 << 15);
        // A joint past the 16 with their own bit sets the summary bit only.
        assert_eq!(StepFlags::saturated_joint(20).c_word(24), 1 << 15);
        assert_eq!(StepFlags::saturated_joint(15).c_word(24), 1 << 15 | 1 << 31);
        assert_eq!(StepFlags::EMPTY.c_word(24), 0);
    }
}
