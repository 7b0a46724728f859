//! Unit tests of the scenario: the presets, the domain checks and the TOML round trip.

use super::*;

fn field_of(e: ScenarioError) -> String {
    match e {
        ScenarioError::Invalid { field, .. } => field,
        other => panic!("expected Invalid, got {other}"),
    }
}

/// A name is one printable line: it labels provenance comments and result files.
#[test]
fn a_name_with_a_control_character_is_refused_by_field() {
    for bad in ["two\nlines", "bell\u{7}", "tab\there"] {
        let mut s = Scenario::paper(Case::ParabolicConstant);
        s.name = bad.into();
        assert_eq!(field_of(s.validate().unwrap_err()), "name", "{bad:?}");
    }
    let mut s = Scenario::paper(Case::ParabolicConstant);
    s.name = "café/drifter 2".into();
    s.validate().unwrap();
}

#[test]
fn paper_presets_validate_and_round_trip_through_toml() {
    for case in Case::ALL {
        let s = Scenario::paper(case);
        s.validate().unwrap();
        let back = Scenario::from_toml_str(&s.to_toml_string()).unwrap();
        assert_eq!(back, s, "{case}");
    }
}

#[test]
fn new_input_kinds_round_trip_and_every_input_must_respect_the_rudder_limits() {
    use crate::input::{Piecewise, SumOfSinusoids};
    let mut s = Scenario::paper(Case::UniformSinusoidal);
    s.input = InputConfig::Piecewise(Piecewise {
        segment_s: 5.0,
        slew_s: 0.2,
        angles_rad: vec![vec![1.2, 1.9], vec![1.6, 1.0]],
    });
    s.validate().unwrap();
    assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
    s.rudder_limits_rad = [1.1, 2.0];
    assert_eq!(field_of(s.validate().unwrap_err()), "input.angles_rad[1][1]");
    s.input = InputConfig::SumOfSinusoids(SumOfSinusoids {
        mean_rad: vec![1.5, 1.6],
        amplitude_rad: vec![vec![0.2, 0.1], vec![0.3]],
        angular_frequency_rad_s: vec![vec![1.0, 3.0], vec![0.5]],
        phase_rad: vec![vec![0.0, 1.0], vec![2.0]],
    });
    s.validate().unwrap();
    assert_eq!(Scenario::from_toml_str(&s.to_toml_string()).unwrap(), s);
    if let InputConfig::SumOfSinusoids(q) = &mut s.input {
        q.amplitude_rad[0][1] = 0.35; // 1.5 + 0.2 + 0.35 > 2.0
    }
    assert_eq!(field_of(s.validate().unwrap_err()), "input.amplitude_rad[0]");
    if let InputConfig::SumOfSinusoids(q) = &mut s.input {
        q.phase_rad[1] = vec![];
    }
    assert_eq!(field_of(s.validate().unwrap_err()), "input.phase_rad[1]");
    s.input = InputConfig::Constant(crate::input::Constant::eq26());
    s.rudder_limits_rad = [2.0, 1.0];
    assert_eq!(field_of(s.validate().unwrap_err()), "rudder_limits_rad");
}

#[test]
fn unknown_keys_are_rejected_with_their_name() {
    let mut text = Scenario::paper(Case::ParabolicConstant).to_toml_string();
    text = text.replace("[physical]\n", "[physical]\nadded_mas_kg = 3.0\n");
    let err = Scenario::from_toml_str(&text).unwrap_err();
    assert!(matches!(err, ScenarioError::Parse(_)));
    assert!(err.to_string().contains("added_mas_kg"), "{err}");
}

#[test]
fn invalid_values_name_their_field() {
    let base = Scenario::paper(Case::UniformSinusoidal);
    type Mutation = Box<dyn Fn(&mut Scenario)>;
    let cases: Vec<(Mutation, &str)> = vec![
        (Box::new(|s| s.physical.added_mass_kg = -15.0), "physical.added_mass_kg"),
        (Box::new(|s| s.rudders[1].area_m2 = 0.0), "rudders[1].area_m2"),
        (Box::new(|s| s.physical.drag_coefficient = f64::NAN), "physical.drag_coefficient"),
        (Box::new(|s| s.filter.lambda1 = -1.0), "filter"),
        (Box::new(|s| s.convergence.horizon_s = 0.0), "convergence.horizon_s"),
        (Box::new(|s| s.initial.heading_rad = f64::INFINITY), "initial.heading_rad"),
        (
            Box::new(|s| {
                s.estimator = EstimatorConfig::NormalizedGradient(NormalizedGradient {
                    gain_diagonal: [5e5, 0.0],
                    norm: Default::default(),
                })
            }),
            "estimator.gain_diagonal[1]",
        ),
        (Box::new(|s| s.rudders.truncate(1)), "rudders"),
    ];
    for (mutate, field) in cases {
        let mut s = base.clone();
        mutate(&mut s);
        assert_eq!(field_of(s.validate().unwrap_err()), field);
    }
    let mut s = Scenario::paper(Case::ParabolicConstant);
    if let FlowConfig::Parabolic(f) = &mut s.flow {
        f.width_m = 0.0;
    }
    assert_eq!(field_of(s.validate().unwrap_err()), "flow.width_m");
}

#[test]
fn case_names_parse_back() {
    for c in Case::ALL {
        assert_eq!(c.name().parse::<Case>().unwrap(), c);
    }
    assert!(matches!("parabolic".parse::<Case>(), Err(ScenarioError::UnknownCase(_))));
}
