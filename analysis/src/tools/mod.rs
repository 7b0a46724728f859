//! Computations on one scenario that the commands run and that are not studies (no grid of
//! members, no report): estimation of `Θ` from a recorded or simulated track, and the checks of
//! the two sweep engines against each other. They sit below [`crate::studies`] (the held-out
//! validation suite runs the track path of `drifter estimate` through them) and import only the
//! layers below them.

pub mod engines;
pub mod estimation;
pub mod measured;
pub mod reading;
pub mod rudders;
