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
//!
//! This layer sits on [`crate::identify`] (it integrates the plant with
//! [`crate::identify::plant_output`]); nothing below imports it.

pub mod modes;
