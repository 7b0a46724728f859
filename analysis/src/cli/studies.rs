//! The whole studies: `reproduce`, `estimators`, `identifiability`, `design-study` and
//! `online-study`.

use drifter::identify::EstimatorKind as Kind;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use drifter::scenario::{Case, Scenario};
use drifter::sweep::Grid;
use drifter_analysis::io::tables;
use drifter_analysis::report;
use drifter_analysis::studies::estimators::{self as est, conditioning};
use drifter_analysis::studies::reproduction;
use drifter_analysis::studies::reproduction::search_tables::read_search;
use drifter_analysis::{paths, Error, Result};
use polars::prelude::DataFrame;

use super::output::{check_grid, emit_table, grid_text, one_line, Progress};

/// Where a study writes: the folder of the tables its figures read, its results table and its
/// report.
#[derive(Args)]
pub struct StudyOutputs {
    /// Folder for the tables the figures read.
    #[arg(long)]
    data: PathBuf,
    /// Output CSV of the results table.
    #[arg(long)]
    csv: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
}

impl StudyOutputs {
    /// The results table with its provenance to `--csv` and, the same bytes, to `name` in the
    /// data folder (the copy the figures read).
    fn results(&self, frame: &mut DataFrame, prov: &[String], name: &str) -> Result<()> {
        let bytes = tables::csv_with_provenance(frame, prov)?;
        tables::write(&self.csv, &bytes)?;
        tables::write(&self.data.join(name), &bytes)
    }

    /// A further table in the data folder, with its provenance.
    fn data_table(&self, name: &str, frame: &mut DataFrame, prov: &[String]) -> Result<()> {
        tables::write(&self.data.join(name), &tables::csv_with_provenance(frame, prov)?)
    }

    /// The report.
    fn report(&self, text: &str) -> Result<()> {
        tables::write(&self.report, text.as_bytes())
    }
}

/// The reproduction study: sensitivity scan, calibration, claims, trench; writes the report
/// and the scan table.
#[derive(Args)]
pub struct Reproduce {
    /// Points per axis of every map in the study.
    #[arg(long, default_value_t = 101)]
    grid: usize,
    /// Output CSV of the sensitivity scan.
    #[arg(long)]
    scan_out: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
    /// The joint search's committed summary (results/repro-search, from `make repro-search`):
    /// section 7 of the report and the claims' held-out column. Without it both are left out.
    #[arg(long)]
    search: Option<PathBuf>,
}

/// Runs `reproduce`.
pub fn reproduce(cmd: Reproduce) -> Result<()> {
    check_grid("--grid", cmd.grid, 2)?;
    // Read first, so that a broken summary fails before the study's minutes are spent.
    let search = cmd.search.as_deref().map(read_search).transpose()?;
    let start = Instant::now();
    let bar = Progress::new(reproduction::STAGES.len(), "stages", "reproduction study");
    let study = reproduction::run(&Grid::paper(cmd.grid), &|k| {
        bar.set(k);
        bar.message(reproduction::STAGES[k]);
    })?;
    bar.finish();
    let mut frame = reproduction::scan::sensitivity_frame(&study.scan)?;
    let grid = cmd.grid;
    emit_table(
        &cmd.scan_out,
        &mut frame,
        &Scenario::paper(Case::ParabolicConstant),
        &[("study", format!("sensitivity scan, {grid} x {grid} grid, superposition engine"))],
    )?;
    tables::write(&cmd.report, report::reproduction::report(&study, search.as_ref())?.as_bytes())?;
    let claims = reproduction::claims::judge(&study.preset);
    let held = claims
        .iter()
        .filter(|v| v.finding.status == reproduction::claims::Status::Reproduced)
        .count();
    one_line(&format!(
        "reproduction study: {held} of {} claims reproduced under the paper preset; report {} ({:.1} s)",
        claims.len(),
        cmd.report.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// The estimator comparison: every law on the four paper cases, noise-free maps, gain
/// sensitivity and measurement noise; writes the data tables, the results table and the
/// report.
#[derive(Args)]
pub struct Estimators {
    /// Points per axis of the noise-free maps and the gain sensitivity.
    #[arg(long, default_value_t = 101)]
    grid: usize,
    /// Points per axis of the noisy runs (the Monte Carlo over laws, noise levels and seeds).
    #[arg(long, default_value_t = 21)]
    noise_grid: usize,
    #[command(flatten)]
    out: StudyOutputs,
}

/// Runs `estimators`.
pub fn estimators(cmd: Estimators) -> Result<()> {
    check_grid("--grid", cmd.grid, 2)?;
    check_grid("--noise-grid", cmd.noise_grid, 2)?;
    let bar =
        Progress::new(est::job_count(cmd.noise_grid)?, "law × case runs", "estimator comparison");
    let start = Instant::now();
    let study = est::run(cmd.grid, cmd.noise_grid, &|n| bar.set(n))?;
    bar.finish();
    for (law, case, s, sweep) in &study.maps {
        let mut frame = tables::sweep_frame(sweep)?;
        emit_table(
            &cmd.out.data.join(paths::estimator_map_file(&law.name(), *case)),
            &mut frame,
            s,
            &[
                ("estimator", law.label()),
                ("engine", "superposition".into()),
                ("grid", grid_text(&Grid::paper(cmd.grid))),
            ],
        )?;
    }
    for c in &study.conditioning {
        let mut frame = conditioning::conditioning_frame(c)?;
        emit_table(
            &cmd.out.data.join(paths::conditioning_file(c.case)),
            &mut frame,
            &Scenario::paper(c.case),
            &[("record", "accumulated information of the paper's law's regressor".into())],
        )?;
    }
    let mut frame = est::frame(&study.rows)?;
    let prov = tables::provenance(
        &Scenario::paper(Case::ParabolicConstant),
        &[(
            "study",
            format!(
                "estimator comparison; exact maps {}; noisy runs {}, {} seeds (analysis/studies/estimators-noise.toml)",
                grid_text(&Grid::paper(cmd.grid)),
                grid_text(&Grid::paper(cmd.noise_grid)),
                study.seeds
            ),
        )],
    );
    cmd.out.results(&mut frame, &prov, paths::ESTIMATORS_SUMMARY_FILE)?;
    cmd.out.report(&report::estimators::report(&study)?)?;
    one_line(&format!(
        "estimator comparison: {} laws × 4 cases, {} table rows; report {} ({:.1} s)",
        study.laws.len(),
        study.rows.len(),
        cmd.out.report.display(),
        start.elapsed().as_secs_f64()
    ));
    Ok(())
}

/// The identifiability study (the limit under noise).
#[derive(Args)]
pub struct Identifiability {
    #[command(flatten)]
    out: StudyOutputs,
    /// Cap every seed count of the study at this many records (the committed study: 200 per
    /// case at the default noise, 10 at the other levels, 50 with the start unknown, 20 per
    /// regression; unset, those).
    #[arg(long)]
    seeds: Option<u64>,
    /// Points per side of the regression comparison's maps (the committed study: 101).
    #[arg(long, default_value_t = drifter_analysis::studies::identifiability::Size::FULL.grid)]
    grid: usize,
}

/// Runs `identifiability`.
pub fn identifiability(cmd: Identifiability) -> Result<()> {
    use drifter_analysis::studies::identifiability as ident;
    if let Some(n) = cmd.seeds.filter(|&n| n < 2) {
        return Err(Error::invalid(format!("--seeds: {n} (at least 2, for an interval)")));
    }
    if cmd.grid < 2 {
        return Err(Error::invalid(format!("--grid: {} (at least 2 points per side)", cmd.grid)));
    }
    let size = ident::Size::capped(cmd.seeds.unwrap_or(u64::MAX), cmd.grid);
    let bar = Progress::new(ident::job_count(&size), "jobs", "identifiability Monte Carlo");
    let start = Instant::now();
    let study = ident::run(&size, &|done, _| bar.set(done))?;
    bar.finish();
    let mut frame = ident::results_frame(&study)?;
    let prov = tables::provenance(
        &Scenario::paper(Case::ParabolicConstant),
        &[(
            "study",
            format!(
                "identifiability: Cramér–Rao bound and Monte Carlo ({} seeds per case at the default noise, {} at 0.001–0.1 ×)",
                size.default_seeds,
                size.other_seeds
            ),
        )],
    );
    cmd.out.results(&mut frame, &prov, paths::IDENTIFIABILITY_FILE)?;
    let mut ellipses = ident::ellipses_frame(&study)?;
    cmd.out.data_table(paths::IDENTIFIABILITY_ELLIPSES_FILE, &mut ellipses, &prov)?;
    cmd.out.report(&report::identifiability::report(&study)?)?;
    let summary: Vec<String> = Case::ALL
        .iter()
        .map(|&c| {
            let b = study
                .bounds
                .iter()
                .rfind(|b| b.case == c && b.noise_factor == 1.0)
                .and_then(|b| b.bound.map(|b| b.0));
            let e = study
                .monte_carlo
                .iter()
                .find(|m| {
                    m.case == c
                        && m.noise_factor == 1.0
                        && m.estimator == Kind::Mle.name()
                        && m.time_s == 30.0
                })
                .and_then(|m| m.efficiency());
            format!(
                "{} √tr CRLB {} MLE eff. {}",
                c.name(),
                b.map_or("–".into(), |b| format!("{b:.2e}")),
                e.map_or("–".into(), |e| format!("{e:.2}"))
            )
        })
        .collect();
    one_line(&format!(
        "identifiability at 30 s, default noise: {}; report {} ({:.1} s wall, of which the Monte Carlo of {} records {:.1} s)",
        summary.join("; "),
        cmd.out.report.display(),
        start.elapsed().as_secs_f64(),
        ident::record_count(&size),
        study.monte_carlo_wall_s
    ));
    Ok(())
}

/// The experiment-design study (designed rudder schedules against the paper's inputs).
#[derive(Args)]
pub struct DesignStudy {
    #[command(flatten)]
    out: StudyOutputs,
    /// Monte Carlo records per flow, sensor and input (the committed study: 100).
    #[arg(long, default_value_t = drifter_analysis::studies::design::study::Size::FULL.mc_seeds)]
    seeds: u64,
    /// Nelder–Mead iterations per start (the committed study: 250).
    #[arg(long, default_value_t = drifter_analysis::studies::design::study::Size::FULL.iterations)]
    iterations: u64,
    /// Points per side of the convergence maps under the designed schedules (the committed
    /// study: 101).
    #[arg(long, default_value_t = drifter_analysis::studies::design::study::Size::FULL.grid)]
    grid: usize,
}

/// Runs `design-study`.
pub fn design_study(cmd: DesignStudy) -> Result<()> {
    use drifter_analysis::studies::design::study as ds;
    let size = ds::Size { mc_seeds: cmd.seeds, iterations: cmd.iterations, grid: cmd.grid };
    if size.mc_seeds < 2 {
        return Err(Error::invalid(format!(
            "--seeds: {} (at least 2, for an interval)",
            size.mc_seeds
        )));
    }
    if size.iterations == 0 {
        return Err(Error::invalid("--iterations: 0 (at least 1)"));
    }
    if size.grid < 2 {
        return Err(Error::invalid(format!("--grid: {} (at least 2 points per side)", size.grid)));
    }
    let bar = Progress::new(ds::job_count(&size), "jobs", "experiment design");
    let done = std::sync::atomic::AtomicUsize::new(0);
    let start = Instant::now();
    let study =
        ds::run(&size, &|| bar.set(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1))?;
    bar.finish();
    let prov = tables::provenance(
        &ds::base(Case::ParabolicConstant),
        &[(
            "study",
            format!(
                "experiment design: A-optimal schedules, {} starts of {} Nelder–Mead iterations (seed {}), Monte Carlo of {} seeds",
                ds::STARTS,
                size.iterations,
                ds::SEED,
                size.mc_seeds
            ),
        )],
    );
    let mut frame = ds::results_frame(&study)?;
    cmd.out.results(&mut frame, &prov, paths::DESIGN_FILE)?;
    let mut sched = ds::schedules_frame(&study)?;
    cmd.out.data_table(paths::DESIGN_SCHEDULES_FILE, &mut sched, &prov)?;
    for (flow, s, m) in &study.maps {
        let mut f = tables::sweep_frame(m)?;
        let p = tables::provenance(
            s,
            &[("design", "the paper's law under the designed schedule".into())],
        );
        cmd.out.data_table(&paths::design_map_file(ds::flow_name(*flow)), &mut f, &p)?;
    }
    cmd.out.report(&report::design::report(&study)?)?;
    let full = ds::sensors()[0].name;
    let summary: Vec<String> = ds::FLOWS
        .iter()
        .map(|&f| {
            let d = ds::best_design(&study.rows, f, full, 30.0);
            format!(
                "{} best designed {} √tr CRLB(30 s) {}",
                ds::flow_name(f),
                d.map_or("–", |d| d.input.as_str()),
                d.and_then(|d| d.evaluation.sqrt_trace_crlb)
                    .map_or("–".into(), |b| format!("{b:.2e}"))
            )
        })
        .collect();
    one_line(&format!(
        "design study: {}; report {} ({:.1} s wall: designs {:.1} s, Monte Carlo {:.1} s, maps {:.1} s)",
        summary.join("; "),
        cmd.out.report.display(),
        start.elapsed().as_secs_f64(),
        study.wall_s[0],
        study.wall_s[1],
        study.wall_s[2]
    ));
    Ok(())
}

/// The online-estimation study (every recursive estimator against the bound).
#[derive(Args)]
pub struct OnlineStudy {
    /// Output CSV of the results table.
    #[arg(long)]
    csv: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
    /// Records per case at the default noise.
    #[arg(long, default_value_t = drifter_analysis::studies::online::Size::FULL.default_seeds)]
    default_seeds: u64,
    /// Records per case at 0.001, 0.01 and 0.1 × the default noise.
    #[arg(long, default_value_t = drifter_analysis::studies::online::Size::FULL.other_seeds)]
    other_seeds: u64,
    /// Records per case with the 1-Hz GNSS receiver alone.
    #[arg(long, default_value_t = drifter_analysis::studies::online::Size::FULL.gnss_seeds)]
    gnss_seeds: u64,
    /// Length of the long track compared with the batch MLE, s (0: none).
    #[arg(long, default_value_t = drifter_analysis::studies::online::Size::FULL.long_track_s)]
    long_track_s: f64,
}

/// Runs `online-study`.
pub fn online_study(cmd: OnlineStudy) -> Result<()> {
    use drifter_analysis::studies::online;
    tables::check_table_name(&cmd.csv, "--csv")?;
    if !(cmd.long_track_s >= 0.0 && cmd.long_track_s <= 86_400.0) {
        return Err(drifter_analysis::Error::invalid(format!(
            "--long-track-s: give 0 (none) to 86400 s, got {}",
            cmd.long_track_s
        )));
    }
    let size = online::Size {
        default_seeds: cmd.default_seeds,
        other_seeds: cmd.other_seeds,
        gnss_seeds: cmd.gnss_seeds,
        long_track_s: cmd.long_track_s,
    };
    if online::record_count(size) == 0 {
        return Err(drifter_analysis::Error::invalid(
            "--default-seeds, --other-seeds, --gnss-seeds: at least one must be positive",
        ));
    }
    let bar = Progress::new(online::record_count(size), "records", "online estimation");
    let study = online::run(size, &|done| bar.set(done))?;
    bar.finish();
    let mut frame = online::frame(&study)?;
    let prov = tables::provenance(
        &Scenario::paper(Case::ParabolicConstant),
        &[(
            "study",
            format!(
                "online estimation: {} / {} / {} records per case (default noise / other levels / GNSS alone)",
                size.default_seeds, size.other_seeds, size.gnss_seeds
            ),
        )],
    );
    tables::write(&cmd.csv, &tables::csv_with_provenance(&mut frame, &prov)?)?;
    tables::write(&cmd.report, report::online::report(&study).as_bytes())?;
    let best = report::online::best(&study);
    let worst = report::online::worst_full(&study, best).map_or(f64::NAN, |(e, _)| e);
    let (c, n) = report::online::pooled_coverage(&study, best, 30.0);
    one_line(&format!(
        "online estimation: best {} (worst efficiency from 5 s on {worst:.2}, coverage at 30 s {c} of {n}); report {} ({:.0} s)",
        best.name(),
        cmd.report.display(),
        study.wall_s
    ));
    Ok(())
}

/// The steering study (motion modes under constant rudder angles).
#[derive(Args)]
pub struct ControlStudy {
    /// Output CSV of every response.
    #[arg(long)]
    csv: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
    /// Folder of the figures (control-modes-<flow>.svg).
    #[arg(long)]
    figures: PathBuf,
    /// Points per rudder axis over the rudder limits.
    #[arg(long, default_value_t = 61)]
    points: usize,
}

/// Runs `control-study`.
pub fn control_study(cmd: ControlStudy) -> Result<()> {
    use drifter_analysis::studies::control;
    tables::check_table_name(&cmd.csv, "--csv")?;
    if !(2..=401).contains(&cmd.points) {
        return Err(drifter_analysis::Error::invalid(format!(
            "--points: give 2 to 401 points per axis, got {}",
            cmd.points
        )));
    }
    let bar = Progress::new(control::job_count(cmd.points), "responses", "motion modes");
    let study = control::run(cmd.points, &|done| bar.set(done))?;
    bar.finish();
    let mut frame = control::frame(&study)?;
    let prov = tables::provenance(
        &Scenario::paper(Case::ParabolicConstant),
        &[("study", format!("motion modes, {0} × {0} constant rudder pairs", cmd.points))],
    );
    tables::write(&cmd.csv, &tables::csv_with_provenance(&mut frame, &prov)?)?;
    for (flow, _) in control::FLOWS {
        let path = cmd.figures.join(format!("control-modes-{flow}.svg"));
        tables::draw_atomically(&path, |tmp| {
            drifter_analysis::figures::control_fig::draw(&study, flow, tmp)
        })?;
    }
    tables::write(&cmd.report, report::control::report(&study).as_bytes())?;
    let reach = control::summaries(&study)
        .iter()
        .map(|m| m.most_positive.0.max(-m.most_negative.0))
        .fold(0.0, f64::max);
    one_line(&format!(
        "motion modes: {} responses, largest cross-stream displacement under constant angles {reach:.2} m; report {} ({:.0} s)",
        study.cells.len(),
        cmd.report.display(),
        study.wall_s
    ));
    Ok(())
}

/// The steering study: the reachable set across the stream and lane changes under feedback.
#[derive(Args)]
pub struct SteeringStudy {
    /// Output CSV of every closed-loop run.
    #[arg(long)]
    csv: PathBuf,
    /// Output CSV of the reachable-set runs.
    #[arg(long)]
    envelope_csv: PathBuf,
    /// Output Markdown report.
    #[arg(long)]
    report: PathBuf,
    /// Folder of the figures (control-envelope.svg, control-lanes.svg).
    #[arg(long)]
    figures: PathBuf,
    /// Seeded runs per task and variant at the default noise (the pipeline's 4; 50 for the full run).
    #[arg(long, default_value_t = 4)]
    seeds: u64,
    /// Length of each lane-change record, s.
    #[arg(long, default_value_t = 180.0)]
    horizon: f64,
}

/// Runs `steering-study`.
pub fn steering_study(cmd: SteeringStudy) -> Result<()> {
    use drifter_analysis::studies::steering;
    tables::check_table_name(&cmd.csv, "--csv")?;
    tables::check_table_name(&cmd.envelope_csv, "--envelope-csv")?;
    if !(1..=1000).contains(&cmd.seeds) {
        return Err(drifter_analysis::Error::invalid(format!(
            "--seeds: give 1 to 1000 seeds, got {}",
            cmd.seeds
        )));
    }
    if !(cmd.horizon >= 10.0 && cmd.horizon <= 3600.0) {
        return Err(drifter_analysis::Error::invalid(format!(
            "--horizon: give 10 to 3600 s, got {}",
            cmd.horizon
        )));
    }
    let mut size = steering::Size::pipeline();
    size.seeds = cmd.seeds;
    size.horizon_s = cmd.horizon;
    size.open_loop_horizon_s = size.open_loop_horizon_s.min(cmd.horizon);
    size.horizons_s.retain(|t| *t <= cmd.horizon);
    if !size.horizons_s.contains(&cmd.horizon) {
        size.horizons_s.push(cmd.horizon);
    }
    let bar = Progress::new(steering::job_count(&size), "runs", "steering");
    let study = steering::run_study(&size, &|done| bar.set(done))?;
    bar.finish();
    let prov = tables::provenance(
        &Scenario::paper(Case::ParabolicConstant),
        &[("study", format!("steering: lane changes, {} seeds per variant", size.seeds))],
    );
    let mut frame = steering::frame(&study)?;
    tables::write(&cmd.csv, &tables::csv_with_provenance(&mut frame, &prov)?)?;
    let mut frame = steering::envelope_frame(&study)?;
    tables::write(&cmd.envelope_csv, &tables::csv_with_provenance(&mut frame, &prov)?)?;
    tables::draw_atomically(&cmd.figures.join("control-envelope.svg"), |tmp| {
        drifter_analysis::figures::steering_fig::draw_envelope(&study, tmp)
    })?;
    tables::draw_atomically(&cmd.figures.join("control-lanes.svg"), |tmp| {
        drifter_analysis::figures::steering_fig::draw_lanes(&study, tmp)
    })?;
    tables::write(&cmd.report, report::steering::report(&study).as_bytes())?;
    let t = size.open_loop_horizon_s;
    let ((hi, _), (lo, _)) = steering::envelope_at(&study, "parabolic", 0.0, t);
    one_line(&format!(
        "steering: reachable from the centreline in {t:.0} s {lo:+.2} to {hi:+.2} m; {} closed-loop runs, median {:.0} ms of wall time per second of record; report {} ({:.0} s)",
        study.rows.len(),
        {
            let mut c: Vec<f64> = study.rows.iter().map(|r| r.cost_ms_per_s).collect();
            c.sort_by(f64::total_cmp);
            c.get(c.len() / 2).copied().unwrap_or(f64::NAN)
        },
        cmd.report.display(),
        study.wall_s
    ));
    Ok(())
}
