//! The sampled, noisy record an estimator reads: which quantities it holds ([`Measured`]), the
//! samples themselves ([`Record`]), and records simulated from a scenario at its own `Θ*`.
//!
//! A record is the measurement `z_k = H x(t_k) + v_k` of [`crate::measurement`] at times
//! `t_k > 0` after the start: `H` picks the rows of the plant state ([`crate::model::row`]) that
//! [`Measured`] names, and `v_k ~ N(0, R)` with `R` diagonal, the [`Sampled`] standard deviations.

use nalgebra::DMatrix;

use super::error::IdentifyError;
use super::plant::{plant_sensitivities, DrifterPlant};
use super::sensitivity::{
    sensitivities_at, sensitivities_at_fixed_step, states_at_fixed_step, SensitivitySample,
    FIXED_STEP_S, MIN_STEP_S, STEP_ERROR_CHI2,
};
use crate::measurement::Sampled;
use crate::model::row;
use crate::scenario::Scenario;

/// Which measured quantities the record holds (a subset of the sampled measurement).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Measured {
    /// Both position components.
    pub position: bool,
    /// Both velocity components.
    pub velocity: bool,
    /// The heading.
    pub heading: bool,
    /// The turn rate.
    pub turn_rate: bool,
}

impl Measured {
    /// Every quantity of [`Sampled`].
    pub const ALL: Measured =
        Measured { position: true, velocity: true, heading: true, turn_rate: true };

    /// Rows of the plant state that are measured, each with its noise standard deviation.
    pub fn rows(&self, noise: &Sampled) -> Vec<(usize, f64)> {
        let mut rows = Vec::new();
        if self.position {
            let sigma = noise.position_sigma_m;
            rows.extend([(row::POSITION_X, sigma), (row::POSITION_Y, sigma)]);
        }
        if self.velocity {
            let sigma = noise.velocity_sigma_m_s;
            rows.extend([(row::VELOCITY_X, sigma), (row::VELOCITY_Y, sigma)]);
        }
        if self.heading {
            rows.push((row::HEADING, noise.heading_sigma_rad));
        }
        if self.turn_rate {
            rows.push((row::TURN_RATE, noise.angular_velocity_sigma_rad_s));
        }
        rows
    }

    /// [`Measured::rows`], refused if nothing is measured or a measured quantity has zero noise
    /// (its information would be unbounded).
    pub fn checked_rows(&self, noise: &Sampled) -> Result<Vec<(usize, f64)>, IdentifyError> {
        let rows = self.rows(noise);
        if rows.is_empty() {
            return Err(IdentifyError::NothingMeasured);
        }
        if let Some(&(r, _)) = rows.iter().find(|(_, sigma)| *sigma <= 0.0) {
            return Err(IdentifyError::ZeroNoise(quantity_name(r)));
        }
        Ok(rows)
    }

    /// A short name, e.g. `position+velocity`.
    pub fn name(&self) -> String {
        let parts: Vec<&str> = [
            (self.position, "position"),
            (self.velocity, "velocity"),
            (self.heading, "heading"),
            (self.turn_rate, "turn-rate"),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .map(|(_, n)| *n)
        .collect();
        parts.join("+")
    }
}

/// The measured quantity a plant-state row belongs to, in words.
pub fn quantity_name(r: usize) -> &'static str {
    match r {
        row::POSITION_X | row::POSITION_Y => "position",
        row::VELOCITY_X | row::VELOCITY_Y => "velocity",
        row::HEADING => "heading",
        _ => "turn rate",
    }
}

/// A sampled, noisy record of the plant: the measured quantities at times `t_k > 0` after the
/// start (uniform `t_k = k / rate` from [`simulate_record`]; any increasing times otherwise).
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Measured `(p, ṗ, θ, ω)` at each sample (unmeasured entries are ignored).
    pub z: Vec<[f64; 6]>,
    /// Which quantities the record holds.
    pub measured: Measured,
    /// The noise the record was taken with (its rate and standard deviations).
    pub noise: Sampled,
}

impl Record {
    /// The first samples of the record, up to and including `horizon_s`.
    pub fn prefix(&self, horizon_s: f64) -> Record {
        let n = self.t.partition_point(|&t| t <= horizon_s);
        Record { t: self.t[..n].to_vec(), z: self.z[..n].to_vec(), ..*self }
    }

    /// Refused when the record holds no sample, or its times do not increase from 0.
    pub fn check(&self) -> Result<(), IdentifyError> {
        if self.t.is_empty() {
            return Err(IdentifyError::EmptyRecord);
        }
        let mut previous_s = 0.0;
        for &time_s in &self.t {
            if time_s.is_nan() || time_s <= previous_s {
                return Err(IdentifyError::SampleTimes { time_s, previous_s });
            }
            previous_s = time_s;
        }
        Ok(())
    }

    /// The integration step its noise asks for of `scenario`'s model ([`integration_step`]).
    pub fn integration_step(&self, scenario: &Scenario) -> f64 {
        integration_step(scenario, self.measured, &self.noise, &self.t)
    }
}

/// A record of `scenario`'s plant at its own `Θ*`, with the noise of `noise` (seeded by its
/// `seed`), up to `horizon_s`.
pub fn simulate_record(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    horizon_s: f64,
) -> Result<Record, IdentifyError> {
    let i = &scenario.integrator;
    let samples = plant_sensitivities(scenario, noise.period_s(), horizon_s, (i.rtol, i.atol))?;
    Ok(measure(samples.iter().map(|s| (s.t, s)), noise, measured))
}

/// A record of `scenario`'s plant at its own `Θ*` sampled at `times` (ascending, all after
/// the start at `t = 0`), with the noise of `noise` drawn in sample order. With the uniform
/// times of `noise`'s rate it is [`simulate_record`]; dropouts and clock jitter give other times.
pub fn simulate_record_at(
    scenario: &Scenario,
    noise: &Sampled,
    measured: Measured,
    times: &[f64],
) -> Result<Record, IdentifyError> {
    let plant = DrifterPlant::new(scenario)?;
    let i = &scenario.integrator;
    let s0 = DMatrix::zeros(row::COUNT, 2);
    let samples = sensitivities_at(&plant, &plant.initial_state(), &s0, times, i.rtol, i.atol)?;
    Ok(measure(times.iter().copied().zip(&samples), noise, measured))
}

/// The record of the true states `(t, x(t))`, with the noise of `noise` drawn in sample order.
fn measure<'a>(
    truth: impl Iterator<Item = (f64, &'a SensitivitySample)>,
    noise: &Sampled,
    measured: Measured,
) -> Record {
    let mut rng = noise.noise();
    let mut record = Record { t: vec![], z: vec![], measured, noise: *noise };
    for (t, s) in truth {
        let m = rng.measure(&DrifterPlant::state(s.x.as_slice()));
        record.t.push(t);
        record.z.push(m.to_array());
    }
    record
}

/// The plant's output `(p, ṗ, θ, ω)` at `times` (ascending, after the start at `t = 0`), by the
/// same fixed-step integration as the fit's residuals.
pub fn model_output(scenario: &Scenario, times: &[f64]) -> Result<Vec<[f64; 6]>, IdentifyError> {
    let plant = DrifterPlant::new(scenario)?;
    let s0 = DMatrix::zeros(row::COUNT, 2);
    let samples = sensitivities_at_fixed_step(&plant, &plant.initial_state(), &s0, times)?;
    Ok(samples.iter().map(|s| DrifterPlant::state(s.x.as_slice()).to_array()).collect())
}

/// [`model_output`] without the sensitivities (the same fixed-step integration of the plant,
/// a third of the work): for responses that need only the trajectory.
pub fn plant_output(scenario: &Scenario, times: &[f64]) -> Result<Vec<[f64; 6]>, IdentifyError> {
    let plant = DrifterPlant::new(scenario)?;
    let x0 = plant.initial_state();
    let s0 = DMatrix::zeros(row::COUNT, 0);
    let samples = sensitivities_at_fixed_step(&super::plant::PlantOnly(plant), &x0, &s0, times)?;
    Ok(samples.iter().map(|s| DrifterPlant::state(s.x.as_slice()).to_array()).collect())
}

/// The longest integration step, [`FIXED_STEP_S`] halved as often as needed, at which the model's
/// output is as good as exact for records of `measured` with `noise` at `times`: halving it
/// changes the whitened output (each measured row over its σ) by a sum of squares over the
/// samples of at most [`STEP_ERROR_CHI2`] (step doubling: the change estimates the longer step's
/// error). Taken at the scenario's own `Θ` (its rudder areas); never below [`MIN_STEP_S`], and
/// [`FIXED_STEP_S`] where the model cannot be integrated (the fit then says why). At the paper's
/// noise the paper's inputs keep 10 ms (a designed piecewise-constant schedule, whose corners fall
/// inside steps, can ask for less); a thousandth of that noise asks for 1.25–5 ms in three of the
/// four cases.
pub fn integration_step(
    scenario: &Scenario,
    measured: Measured,
    noise: &Sampled,
    times: &[f64],
) -> f64 {
    let Ok(plant) = DrifterPlant::new(scenario) else { return FIXED_STEP_S };
    let rows = measured.rows(noise);
    if rows.is_empty() || rows.iter().any(|&(_, sigma)| sigma <= 0.0) || times.is_empty() {
        return FIXED_STEP_S;
    }
    let x0 = plant.initial_state();
    let run = |h: f64| states_at_fixed_step(&plant, &x0, times, h).ok();
    let Some(mut coarse) = run(FIXED_STEP_S) else { return FIXED_STEP_S };
    let mut step = FIXED_STEP_S;
    while step > MIN_STEP_S {
        let Some(fine) = run(step / 2.0) else { return step };
        let change: f64 = coarse
            .iter()
            .zip(&fine)
            .flat_map(|(a, b)| rows.iter().map(move |&(r, sigma)| ((a[r] - b[r]) / sigma).powi(2)))
            .sum();
        if change <= STEP_ERROR_CHI2 {
            break;
        }
        step /= 2.0;
        coarse = fine;
    }
    step
}
