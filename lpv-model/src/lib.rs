//! `lpv-model` (work in progress).
