//! The analysis crate's error: what went wrong, with the file, field or argument it concerns.

use std::path::{Path, PathBuf};

use drifter::identify::IdentifyError;
use drifter::scenario::ScenarioError;
use drifter::simulate::SimError;
use drifter::sweep::SweepError;
use polars::prelude::PolarsError;
use thiserror::Error;

/// Everything that can stop a command of the pipeline.
#[derive(Debug, Error)]
pub enum Error {
    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file could not be written.
    #[error("cannot write {}: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A table could not be built, read or encoded.
    #[error("table: {0}")]
    Table(#[from] PolarsError),
    /// An invalid scenario.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A sweep that could not be run.
    #[error(transparent)]
    Sweep(#[from] SweepError),
    /// A simulation that could not be completed.
    #[error(transparent)]
    Simulation(#[from] SimError),
    /// A bound, fit, filter or design that could not be computed.
    #[error(transparent)]
    Identify(#[from] IdentifyError),
    /// An error of the scenario, member or case named by `origin` (the cause is kept as the
    /// source).
    #[error("{origin}: {source}")]
    Within {
        /// Scenario, member or case concerned.
        origin: String,
        /// The error.
        source: Box<Error>,
    },
    /// A study file, member or shard that is not what it must be; `origin` names the file or
    /// member.
    #[error("{origin}: {message}")]
    Study {
        /// File, member or shard concerned.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// A data file that lacks what a figure or summary needs.
    #[error("{}: {message}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An estimator that ran to its end without an estimate (a fit that did not converge, a
    /// filter that diverged); `end` is the word of its result file.
    #[error("the {method} estimate did not converge: it ended `{end}`; the result file says so in its first line")]
    NoEstimate {
        /// The estimator.
        method: &'static str,
        /// How it ended.
        end: &'static str,
    },
    /// An estimate that was written but fails its own consistency check: `verdict` is
    /// `inconsistent` (a goodness-of-fit test failed, named in `reason`) or `ambiguous` (a second
    /// minimum fits as well).
    #[error("the estimate is {verdict}: {reason}; the result file says so, and its interval is not a confidence region of the truth")]
    Untrusted {
        /// `inconsistent` or `ambiguous`.
        verdict: &'static str,
        /// The failed test or the competing minimum.
        reason: String,
    },
    /// A bad command-line value or input; the message names it.
    #[error("{0}")]
    Invalid(String),
    /// The same error with the file it came from.
    #[error("{}: {source}", path.display())]
    In {
        /// The file.
        path: PathBuf,
        /// The error.
        source: Box<Error>,
    },
}

/// The crate's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::Study`].
    pub fn study(origin: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Study { origin: origin.into(), message: message.into() }
    }

    /// An [`Error::Data`].
    pub fn data(path: &Path, message: impl Into<String>) -> Error {
        Error::Data { path: path.to_path_buf(), message: message.into() }
    }

    /// An [`Error::Invalid`].
    pub fn invalid(message: impl Into<String>) -> Error {
        Error::Invalid(message.into())
    }

    /// A converter for `map_err`: the error, said of the scenario, member or case `origin`.
    pub fn of<E: Into<Error>>(origin: impl Into<String>) -> impl FnOnce(E) -> Error {
        let origin = origin.into();
        move |e| Error::Within { origin, source: Box::new(e.into()) }
    }

    /// The process exit code of this error: 3 for an inconsistent estimate, 4 for an ambiguous
    /// one, 1 for everything else (2, an invalid command line, is clap's).
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Untrusted { verdict: "inconsistent", .. } => 3,
            Error::Untrusted { .. } => 4,
            Error::Within { source, .. } | Error::In { source, .. } => source.exit_code(),
            _ => 1,
        }
    }

    /// This error, said of `path`.
    pub fn in_file(self, path: &Path) -> Error {
        Error::In { path: path.to_path_buf(), source: Box::new(self) }
    }
}
