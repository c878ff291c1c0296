//! `lmi-core` (work in progress).
