//! `lpv-control` (work in progress).
