//! The benchmark history (`benches/history.csv`): instruction counts and criterion medians of
//! every benchmark against the recordings, relative to each benchmark's first recording. Counts
//! of different build profiles are different series (a count is relative to the first one of
//! its own profile), so a line starts afresh where the benchmarks' profile changed.

use std::collections::BTreeMap;
use std::path::Path;

use plotters::prelude::*;

use super::common::{draw_legend, plot_err, FONT};
use super::FigureSpec;
use crate::error::{Error, Result};
use crate::io::bench_history::{read_history, HistoryRow};

/// One benchmark's points: recording index and (value, interval low, interval high), relative
/// to its first recording.
type Series = (String, Vec<(f64, [f64; 3])>);

/// The function part of a benchmark id `group::function::case` (the series are per function,
/// the cases of one function drawn in its colour).
fn function(bench: &str) -> &str {
    bench.split("::").nth(1).unwrap_or(bench)
}

/// The y range of a panel: every ratio and 1, padded by 8 % (at least 0.004), not below 0.
fn y_range(s: &[Series]) -> std::ops::Range<f64> {
    let (lo, hi) = s
        .iter()
        .flat_map(|(_, p)| p.iter().flat_map(|(_, v)| *v))
        .fold((1.0f64, 1.0f64), |(lo, hi), v| (lo.min(v), hi.max(v)));
    let pad = 0.08 * (hi - lo).max(0.05);
    (lo - pad).max(0.0)..hi + pad
}

/// The history as drawn: recordings in file order, the benchmark functions (one colour each),
/// and each benchmark's instruction counts and criterion medians relative to its first.
struct Prepared {
    recordings: Vec<(String, String)>,
    bench_count: usize,
    functions: Vec<String>,
    counts: Vec<Series>,
    times: Vec<Series>,
}

fn prepare(history: &[HistoryRow]) -> Prepared {
    // Recordings in file order, one x position per distinct (commit, date).
    let mut recordings: Vec<(String, String)> = Vec::new();
    for r in history {
        let key = (r.commit.clone(), r.date.clone());
        if recordings.last() != Some(&key) {
            recordings.push(key);
        }
    }
    let index = |r: &HistoryRow| {
        recordings.iter().rposition(|k| k.0 == r.commit && k.1 == r.date).unwrap_or(0) as f64
    };
    // Criterion medians are of the release build whatever the instruction benchmarks' profile;
    // instruction counts are grouped by benchmark and profile.
    let group = |key: &dyn Fn(&HistoryRow) -> String| {
        let mut g: BTreeMap<String, Vec<&HistoryRow>> = BTreeMap::new();
        for r in history {
            g.entry(key(r)).or_default().push(r);
        }
        g
    };
    let benches = group(&|r| r.bench.clone());
    let profiled = group(&|r| format!("{}::{}", r.bench, r.profile));
    let functions: Vec<String> = {
        let mut f: Vec<String> = benches.keys().map(|b| function(b).to_string()).collect();
        f.dedup();
        f
    };
    let ratios = |groups: &BTreeMap<String, Vec<&HistoryRow>>,
                  pick: &dyn Fn(&HistoryRow) -> Option<[f64; 3]>| {
        let mut series = Vec::new();
        for (bench, rows) in groups {
            let Some(first) = rows.iter().find_map(|r| pick(r)) else { continue };
            let pts: Vec<(f64, [f64; 3])> = rows
                .iter()
                .filter_map(|r| pick(r).map(|v| (index(r), v.map(|x| x / first[0]))))
                .collect();
            series.push((bench.clone(), pts));
        }
        series
    };
    let counts = ratios(&profiled, &|r| Some([r.instructions as f64; 3]));
    let times = ratios(&benches, &|r| r.criterion_ns);
    Prepared { recordings, bench_count: benches.len(), functions, counts, times }
}

/// Draws the two panels: instructions, and criterion medians with their 95 % intervals.
pub fn draw(spec: &FigureSpec, data: &Path, out: &Path) -> Result<()> {
    let path = data.join(&spec.inputs[0]);
    let history = read_history(&path)?;
    if history.is_empty() {
        return Err(Error::data(&path, "the history has no rows to draw"));
    }
    let Prepared { recordings, bench_count, functions, counts, times } = prepare(&history);
    let colour = |bench: &str| {
        let k = functions.iter().position(|f| f == function(bench)).unwrap_or(0);
        Palette99::pick(k).to_rgba()
    };
    let n = recordings.len() as f64;
    let root = SVGBackend::new(out, (1200, 560)).into_drawing_area();
    root.fill(&WHITE).map_err(plot_err)?;
    let (title, body) = root.split_vertically(40);
    title
        .draw_text(
            &format!(
                "Benchmark history · {} benchmarks over {} recordings (benches/history.csv)",
                bench_count,
                recordings.len()
            ),
            &(FONT, 20).into_font().style(FontStyle::Bold).into_text_style(&title),
            (15, 10),
        )
        .map_err(plot_err)?;
    let panels = body.split_evenly((1, 2));
    let labels: Vec<String> = recordings.iter().map(|(c, d)| format!("{c} {d}")).collect();
    for (p, (area, series, y_desc, heading)) in [
        (
            &panels[0],
            &counts,
            "instructions / first recording (–)",
            "instructions (callgrind, deterministic; one line per build profile)",
        ),
        (
            &panels[1],
            &times,
            "criterion median / first recording (–)",
            "wall clock (criterion median, 95 % interval)",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        let mut chart = ChartBuilder::on(area)
            .caption(heading, (FONT, 16))
            .margin(15)
            .x_label_area_size(55)
            .y_label_area_size(70)
            .build_cartesian_2d(-0.5..(n - 0.5).max(0.5), y_range(series))
            .map_err(plot_err)?;
        chart
            .configure_mesh()
            .x_labels(recordings.len().max(1))
            .x_label_formatter(&|x| {
                let k = x.round();
                if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < labels.len() {
                    labels[k as usize].clone()
                } else {
                    String::new()
                }
            })
            .x_desc("recording (commit, date)")
            .y_desc(y_desc)
            .label_style((FONT, 12))
            .axis_desc_style((FONT, 14))
            .draw()
            .map_err(plot_err)?;
        let mut labelled = std::collections::BTreeSet::new();
        for (bench, pts) in series {
            let c = colour(bench);
            let s = chart
                .draw_series(LineSeries::new(
                    pts.iter().map(|(x, v)| (*x, v[0])),
                    c.stroke_width(2),
                ))
                .map_err(plot_err)?;
            if p == 0 && labelled.insert(function(bench)) {
                s.label(function(bench)).legend(move |(a, b)| {
                    PathElement::new(vec![(a, b), (a + 20, b)], c.stroke_width(2))
                });
            }
            chart
                .draw_series(pts.iter().map(|(x, v)| Circle::new((*x, v[0]), 3, c.filled())))
                .map_err(plot_err)?;
            if p == 1 {
                chart
                    .draw_series(pts.iter().map(|(x, v)| {
                        PathElement::new(vec![(*x, v[1]), (*x, v[2])], c.stroke_width(1))
                    }))
                    .map_err(plot_err)?;
            }
        }
        if p == 0 {
            draw_legend(&mut chart, SeriesLabelPosition::LowerLeft)?;
        }
    }
    root.present().map_err(plot_err)
}
