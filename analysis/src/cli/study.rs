//! `drifter study`: run, merge and plan declarative studies.

use std::path::PathBuf;
use std::time::Instant;

use clap::Subcommand;
use drifter_analysis::study::{self, Outputs, Study};
use drifter_analysis::{Error, Result};

use drifter_analysis::io::tables;

use super::output::{
    check_memory, refuse_overwriting_inputs, study_memory, Progress, DEFAULT_MAX_MEMORY_GB,
};

/// What to do with a study file.
#[derive(Subcommand)]
pub enum Action {
    /// Run every member of a study (or one shard) through the superposition engine; writes
    /// OUT_DIR/NAME.csv and OUT_DIR/NAME.parquet, or with --shard the shard file
    /// OUT_DIR/shards/NAME.shard-K-of-N.csv. A finished output is skipped unless --force.
    Run {
        /// The study file (TOML).
        study: PathBuf,
        /// Output folder.
        #[arg(long)]
        out_dir: PathBuf,
        /// Run only shard K of N (1 ≤ K ≤ N): members m with m mod N = K − 1.
        #[arg(long, value_name = "K/N")]
        shard: Option<String>,
        /// Re-run even if the output is already there and belongs to this study.
        #[arg(long)]
        force: bool,
        /// Refuse to start if the run's memory estimate exceeds this many GiB.
        #[arg(long, default_value_t = DEFAULT_MAX_MEMORY_GB)]
        max_memory_gb: f64,
    },
    /// Merge shard files into OUT_DIR/NAME.csv and OUT_DIR/NAME.parquet; refuses missing,
    /// duplicate or foreign shards.
    Merge {
        /// The study file the shards were run from.
        study: PathBuf,
        /// Output folder.
        #[arg(long)]
        out_dir: PathBuf,
        /// The shard files.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
    },
    /// Write a built-in study of `make all` (repro-sensitivity, repro-calibration,
    /// estimators-noise) as a study file, to run it with `study run` or on a cluster.
    Export {
        /// The built-in study's name.
        name: String,
        /// Output TOML file (`-` for standard output).
        #[arg(long)]
        out: PathBuf,
    },
    /// Draw the standard figures of a study's table (OUT_DIR/NAME.csv, from `study run` or
    /// `study merge`): each metric against each varied axis, per case, into OUT_DIR/plots/.
    Plot {
        /// The study file.
        study: PathBuf,
        /// The folder of the study's outputs.
        #[arg(long)]
        out_dir: PathBuf,
    },
    /// Print the number of members and rows, and each shard's members for --shards N.
    Plan {
        /// The study file.
        study: PathBuf,
        /// Show the split into this many shards.
        #[arg(long)]
        shards: Option<usize>,
    },
}

fn parse_shard(text: &str) -> Result<(usize, usize)> {
    let bad = || Error::invalid(format!("--shard must be K/N with 1 ≤ K ≤ N, got `{text}`"));
    let (k, n) = text.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (k.parse().map_err(|_| bad())?, n.parse().map_err(|_| bad())?);
    if n == 0 || k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

/// Runs the command.
pub fn exec(action: Action) -> Result<()> {
    match action {
        Action::Plan { study, shards } => plan(&Study::load(&study)?, shards),
        Action::Plot { study, out_dir } => {
            let st = Study::load(&study)?;
            let out = Outputs::new(&st, &out_dir);
            let table = drifter_analysis::io::data::read_study_table(&out.csv)?;
            let axes: Vec<String> = st
                .axes
                .iter()
                .filter(|a| a.values.len() > 1)
                .flat_map(|a| {
                    a.fields.iter().map(move |f| {
                        if a.fields.len() == 1 {
                            a.name.clone()
                        } else {
                            format!("{}.{}", a.name, f.text())
                        }
                    })
                })
                .collect();
            drifter_analysis::figures::register_fonts();
            let dir = out_dir.join("plots");
            std::fs::create_dir_all(&dir)
                .map_err(|source| Error::Write { path: dir.clone(), source })?;
            let files =
                drifter_analysis::figures::study_plot::draw_all(&table, &st.name, &axes, &dir)?;
            super::output::one_line(&format!(
                "{}: {} figures in {}",
                st.name,
                files.len(),
                dir.display()
            ));
            Ok(())
        }
        Action::Export { name, out } => {
            let st = drifter_analysis::studies::builtin(&name)?;
            let text = format!(
                "# The built-in study `{name}` of `make all`, written by `drifter study export {name}`\n\
                 # (`make study-files`); do not edit: the pipeline builds this study in code, and a test\n\
                 # checks that this file still matches it. Run it with `drifter study run` or on Slurm.\n{}",
                st.to_toml()?
            );
            drifter_analysis::io::tables::write(&out, text.as_bytes())
        }
        Action::Run { study, out_dir, shard, force, max_memory_gb } => {
            run(&Study::load(&study)?, &study, &out_dir, shard.as_deref(), force, max_memory_gb)
        }
        Action::Merge { study, out_dir, shards } => {
            let st = Study::load(&study)?;
            let out = Outputs::new(&st, &out_dir);
            let texts = shards
                .iter()
                .map(|p| {
                    std::fs::read_to_string(p)
                        .map(|t| (p.display().to_string(), t))
                        .map_err(|source| Error::Read { path: p.clone(), source })
                })
                .collect::<Result<Vec<_>>>()?;
            check_outputs(&out, std::iter::once(&study).chain(&shards))?;
            let (csv, parquet) = study::merge(&st, &texts)?;
            study::write_outputs(&st, &out, &csv, &parquet)?;
            eprintln!("{}: merged {} shards into {}", st.name, shards.len(), out.csv.display());
            Ok(())
        }
    }
}

fn plan(st: &Study, shards: Option<usize>) -> Result<()> {
    let mut text = format!(
        "study {}: {} members × {} cases = {} rows (fingerprint {})\n",
        st.name,
        st.members(),
        st.bases.len(),
        st.members() * st.bases.len(),
        st.fingerprint
    );
    // The members' values, one row each (tab-separated, the axes' columns as in the table).
    let mut head = vec!["member".to_string()];
    for a in &st.axes {
        for f in &a.fields {
            head.push(if a.fields.len() == 1 {
                a.name.clone()
            } else {
                format!("{}.{}", a.name, f.text())
            });
        }
    }
    if let Some(n) = shards {
        if n == 0 {
            return Err(Error::invalid("--shards must be at least 1"));
        }
        head.push("shard".into());
    }
    text.push_str(&head.join("\t"));
    text.push('\n');
    for m in 0..st.members() {
        let mut row = vec![m.to_string()];
        for (a, v) in st.axes.iter().zip(st.member_indices(m)) {
            row.extend(a.values[v].iter().map(|x| match x {
                toml::Value::String(t) => t.clone(),
                other => other.to_string(),
            }));
        }
        if let Some(n) = shards {
            row.push(format!("{}/{n}", m % n + 1));
        }
        text.push_str(&row.join("\t"));
        text.push('\n');
    }
    super::output::stdout(&text)
}

/// Refuses outputs that are one of the inputs, and checks that every output can be written.
fn check_outputs<'a>(out: &Outputs, inputs: impl IntoIterator<Item = &'a PathBuf>) -> Result<()> {
    let inputs: Vec<&PathBuf> = inputs.into_iter().collect();
    for o in [&out.csv, &out.parquet, &out.manifest] {
        refuse_overwriting_inputs(o, inputs.iter().copied())?;
        tables::check_writable(o)?;
    }
    Ok(())
}

fn run(
    st: &Study,
    study_file: &PathBuf,
    out_dir: &std::path::Path,
    shard: Option<&str>,
    force: bool,
    max_memory_gb: f64,
) -> Result<()> {
    let out = Outputs::new(st, out_dir);
    let (k, n) = match shard {
        Some(t) => parse_shard(t)?,
        None => (1, 1),
    };
    let shard_path = out.shards.join(study::shard_file_name(st, k, n));
    let done = if shard.is_some() {
        study::shard_done(st, &shard_path, k, n)
    } else {
        study::whole_run_done(st, &out)
    };
    if done && !force {
        eprintln!(
            "{}: already done for this study (fingerprint {}); skipping (--force re-runs it)",
            if shard.is_some() { shard_path.display() } else { out.csv.display() },
            st.fingerprint
        );
        return Ok(());
    }
    let rows = st.shard_members(k, n).len() * st.bases.len();
    if shard.is_some() {
        tables::check_writable(&shard_path)?;
    } else {
        check_outputs(&out, std::iter::once(study_file))?;
    }
    check_memory(&study_memory(st), max_memory_gb)?;
    let bar = Progress::new(rows, "member × case runs", &format!("{} {k}/{n}", st.name));
    let start = Instant::now();
    let text = study::run_shard(st, k, n, &|d, _| bar.set(d))?;
    bar.finish();
    if shard.is_some() {
        study::write(&shard_path, text.as_bytes())?;
    } else {
        let (csv, parquet) = study::merge(st, &[("whole run".into(), text)])?;
        study::write_outputs(st, &out, &csv, &parquet)?;
    }
    eprintln!(
        "{} {k}/{n}: {rows} member × case rows in {:.1} s",
        st.name,
        start.elapsed().as_secs_f64()
    );
    Ok(())
}
