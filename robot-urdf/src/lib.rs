//! `robot-urdf` (work in progress).
