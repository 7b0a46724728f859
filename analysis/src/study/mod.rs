//! Declarative parameter studies: a study file (TOML) names a base scenario and the axes that
//! vary; every member of the Cartesian product of the axes runs through the superposition
//! engine on the grid of eqs (22)–(23) for each of the study's cases, and the results form one
//! tidy table (one row per member × case).
//!
//! # Study files
//!
//! ```toml
//! name = "rudder-spacing"
//! base = "paper"            # the `paper` preset of each case, or a scenario TOML file
//! cases = ["parabolic-constant", "parabolic-sinusoidal"]   # default: all four (paper base)
//! grid = 41                 # points per axis of each member's grid (default 41)
//! band = 0.1                # "enter and stay" band for the settling statistics (default 0.1)
//!
//! [[axis]]
//! field = "convention"
//! values = ["rigid-body", "as-printed"]
//!
//! [[axis]]                  # several fields that vary together: an explicit list
//! name = "spacing_m"
//! fields = ["geometry.spacing_m", "rudders.0.area_m2"]
//! values = [[0.4, 0.105], [0.53, 0.105]]
//! ```
//!
//! A field is any scenario key as a dotted path (array entries by index, e.g.
//! `rudders.1.centre_body_m.0`, `estimator.gain_diagonal`, `measurement`), set to the given TOML
//! value; the patched scenario must then parse and validate, and the error names the axis and
//! field if it does not. Pseudo-fields: `grid` (points per axis of the member's grid);
//! `geometry.spacing_m`, `geometry.angle_deg`, `geometry.centre_body_m` (or one of its entries,
//! `geometry.centre_body_m.0|1`), which move the rudder pair ([`RudderPair`]);
//! `input.angle_reference`, which reads the input's angles from another direction
//! ([`AngleReference`]); `label.NAME`,
//! which sets nothing and only names the value in the table (e.g. a placement's name); and
//! `post.finite_time_gate`, which applies the finite-time post-processor
//! ([`drifter::sweep::Basis::finite_time_post_processed`]) with that gate (0: off); and
//! `measurement.seed_stream`, a record index `k` that makes the noise seed the `k`-th of the
//! study's stream for the member's base ([`Field::NoiseStream`]). Axes apply
//! in file order; members are numbered in row-major order over the axes (the last axis varies
//! fastest).
//!
//! An axis may instead draw its values: `design = "sobol"` with `members = N` and one
//! `[[axis.dimension]]` per field (a `range` or `levels`) gives `N` members at the points of a
//! Sobol sequence ([`design`]). A study of more than 4 096 members is checked on 4 096 of them
//! when it is built, and every other member when it runs.
//!
//! # Studies as values
//!
//! A study file is parsed into a [`Study`] whose axes hold typed [`Field`]s: a plain scenario
//! key ([`Field::Path`], checked when the study is built), the grid size, a label, one parameter
//! of the rudder pair ([`RudderPair`]) or the post-processor's gate. Rust callers (the
//! reproduction study, the estimator comparison) build the same values with [`Study::new`],
//! [`Axis::single`] and [`Axis::zipped`]; no text is written and parsed back.
//! [`Study::to_toml`] writes a study as a file (`drifter study export`), and the fingerprint
//! hashes the study's content, so a built study and its file have the same one.
//!
//! The engine (this module) is generic: it knows no particular study. Its parts import one
//! way: `field` → `design` → `spec` → `table` → `run` → `merge`, with `metrics` beside them.
//!
//! # Shards
//!
//! `--shard K/N` runs members `m` with `m mod N = K − 1` and writes a shard file whose header
//! records the study's fingerprint (a hash of the study's content, the base scenarios and the
//! tool version), `K/N` and a checksum of its rows. Merging checks that every shard belongs to
//! the same study and `N`, that each `K` occurs exactly once and that its rows match their
//! checksum. A whole run and a merge build the final table by the same code from shard texts,
//! so the final table is the same bytes whatever `N`; the CSV and Parquet of a run are
//! committed as one unit by a manifest written last (`NAME.manifest`), which the skip logic
//! checks against both files.

pub mod design;
pub mod field;
mod merge;
pub mod metrics;
mod run;
mod spec;
mod table;

pub use design::{Design, Dimension};
pub use field::{AngleReference, Field, PairField, RudderPair};
pub use merge::{
    merge, shard_done, shard_file_name, whole_run_done, write, write_outputs, Outputs,
};
pub use run::{run_pools, run_rows, run_shard, run_summaries, MemberPool};
pub use spec::{paper_bases, Axis, Study, CHECKED_MEMBERS};
pub use table::MemberRow;
