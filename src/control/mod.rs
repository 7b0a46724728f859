//! Steering: what constant rudder angles do to the drifter, groundwork for feedback. The paper
//! estimates `Θ` so that the drifter can be controlled precisely and names adaptive control as
//! the next step; its model (Gaskell & Tan, DSCC 2020) has no thrust, only drag that the rudders
//! modulate, so in a uniform flow it can be steered only until it moves with the water, and
//! across a sheared flow only by the difference of the flow at its two rudders.
//!
//! # Modules
//!
//! | module | role |
//! |---|---|
//! | [`modes`] | the response to constant rudder angles, classified as rotational, oscillatory or stable by fixed rules, and its cross-stream displacement |
//! | [`closed_loop`] | the [`closed_loop::Controller`] trait, the slew-limited servo, and the loop with the estimator in it |
//! | [`prediction`] | the planning model: the plant at a given `Θ`, the servo, one Runge–Kutta step per sample |
//! | [`shooting`] | direct single shooting over a family of rudder schedules, minimised by PANOC |
//! | [`mpc`] | a nonlinear model-predictive controller for a cross-stream target, on `Θ̂` or `Θ*` |
//! | [`reachable`] | the reachable set across the stream: the extreme displacements open-loop schedules and feedback produce |
//! | [`lateral`] | a rule from the modes map that pushes the drifter to a cross-stream target and holds it |
//!
//! This layer sits on [`crate::identify`] (it integrates the plant with its fixed-step
//! integration and runs its recursive estimators in the loop); nothing below imports it. Each
//! module imports only the ones above it in this table.

pub mod closed_loop;
pub mod lateral;
pub mod modes;
pub mod mpc;
pub mod prediction;
pub mod reachable;
pub mod shooting;
