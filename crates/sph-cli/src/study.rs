//! `sph study`: one case over a matrix of variants, every run scored against published
//! data, the results as `summary.csv` and `summary.md`.
//!
//! A run that cannot be set up, or that blows up, is a row with its error; the study goes
//! on. Each run writes to `runs/<combination>/` under the study's output folder.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

use sph_io::{Case, Combination, Study};

use crate::CliError;
use crate::run::{RunOptions, Summary};
pub use crate::score::{Curve, Score, rms_relative};
use crate::score::{Scored, plot_specs, reference_table, score_initial, score_run};

/// The figures of a finished run that a study's table keeps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunFigures {
    /// Fluid particles.
    pub particles: usize,
    /// Steps taken.
    pub steps: u64,
    /// Wall-clock seconds of the stepping.
    pub wall_seconds: f64,
    /// Wall-clock nanoseconds per particle and step.
    pub ns_per_particle_step: f64,
}

impl From<&Summary> for RunFigures {
    fn from(s: &Summary) -> Self {
        RunFigures {
            particles: s.particles,
            steps: s.steps,
            wall_seconds: s.wall_seconds,
            ns_per_particle_step: s.ns_per_particle_step,
        }
    }
}

impl StudyRow {
    /// The row of combination `c` before it is run or scored.
    fn unrun(c: &Combination) -> StudyRow {
        StudyRow {
            combination: c.clone(),
            figures: None,
            summary: None,
            scores: Vec::new(),
            curves: Vec::new(),
            error: None,
        }
    }

    /// Keeps the metric's scores and curves, or its error as the row's.
    fn take_scores(&mut self, scored: Result<Scored, CliError>) {
        match scored {
            Ok(scored) => {
                self.scores = scored.scores;
                self.curves = scored.curves;
            }
            Err(e) => self.error = Some(format!("scoring: {e}")),
        }
    }
}

/// What one combination gave.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyRow {
    /// The combination.
    pub combination: Combination,
    /// The run's table figures, if it ran to the end (here, or in the study re-scored).
    pub figures: Option<RunFigures>,
    /// The run's summary, if it ran to the end in this invocation.
    pub summary: Option<Summary>,
    /// The metric's scores (empty if the run failed).
    pub scores: Vec<Score>,
    /// The metric's curves, drawn in the study's plots (empty if the run failed).
    pub curves: Vec<Curve>,
    /// Why the run or its scoring failed.
    pub error: Option<String>,
}

/// What a study gave: its rows and its plots.
#[derive(Clone, Debug, PartialEq)]
pub struct StudyOutcome {
    /// One row per combination, in combination order.
    pub rows: Vec<StudyRow>,
    /// The plot files, relative to the study's output folder.
    pub plots: Vec<PlotFile>,
}

/// Runs every combination of `study` (`jobs` at once, each on its share of the threads
/// of the current rayon pool) into `out`, writes `summary.csv`, `summary.md` and the plots
/// (`plots/*.png`, see [`write_plots`]) there, and returns the rows in combination order
/// with the plot files. `log` is told of each finished run. The thread
/// count changes no result: every run is bit-identical across thread counts.
pub fn run_study(
    study: &Study,
    out: &Path,
    jobs: usize,
    stop: Arc<AtomicBool>,
    log: &(dyn Fn(&StudyRow) + Sync),
) -> Result<StudyOutcome, CliError> {
    std::fs::create_dir_all(out).map_err(|e| CliError::Io(sph_io::Error::file(out, e)))?;
    let combinations = study.combinations();
    let jobs = jobs.clamp(1, combinations.len());
    let per_run = (rayon::current_num_threads() / jobs).max(1);
    let next = AtomicUsize::new(0);
    let rows: Mutex<Vec<Option<StudyRow>>> = Mutex::new(vec![None; combinations.len()]);
    let pool_error: Mutex<Option<String>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| {
                let pool = match rayon::ThreadPoolBuilder::new().num_threads(per_run).build() {
                    Ok(pool) => pool,
                    Err(e) => {
                        *pool_error.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.to_string());
                        return;
                    }
                };
                while !stop.load(Ordering::SeqCst) {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(c) = combinations.get(k) else { break };
                    let dir = out.join("runs").join(c.slug());
                    let row = pool.install(|| run_one(study, c, &dir, stop.clone()));
                    log(&row);
                    rows.lock().unwrap_or_else(|p| p.into_inner())[k] = Some(row);
                }
            });
        }
    });
    if let Some(e) = pool_error.into_inner().unwrap_or_else(|p| p.into_inner()) {
        return Err(CliError::Setup(format!("thread pool: {e}")));
    }
    let rows: Vec<StudyRow> = rows
        .into_inner()
        .unwrap_or_else(|p| p.into_inner())
        .into_iter()
        .flatten()
        .collect();
    write_summary(study, &rows, out)?;
    let plots = write_plots(study, &rows, out)?;
    Ok(StudyOutcome { rows, plots })
}

/// Validates `study` without running it: every combination's case (with its overrides)
/// and the metric's reference tables; `line` is told one line per combination. The first
/// invalid combination is the error.
pub fn check_study(study: &Study, line: &mut dyn FnMut(&str)) -> Result<(), CliError> {
    for name in study.reference_tables() {
        reference_table(study, name)?;
    }
    for c in study.combinations() {
        let case = Case::read_with(&study.case_path(), &c.set)?;
        let e = case.estimate()?;
        line(&format!(
            "{}: {} fluid particles, {} boundary points",
            c.labels.join(" / "),
            e.fluid_particles,
            e.boundary_points
        ));
    }
    Ok(())
}

fn run_one(study: &Study, c: &Combination, dir: &Path, stop: Arc<AtomicBool>) -> StudyRow {
    if study.metric.needs_no_run() {
        return row_without_run(study, c);
    }
    let mut row = StudyRow::unrun(c);
    let ran = (|| -> Result<(Case, Summary), CliError> {
        let (case, text) = crate::read_case(&study.case_path(), &c.set)?;
        crate::check_memory(&case, false)?;
        crate::run::prepare_output(dir)?;
        let mut sim = crate::driver::build(&case)?;
        let options = RunOptions {
            out_dir: dir.to_path_buf(),
            until: None,
            progress: false,
            stop,
        };
        let summary = crate::run::run(sim.as_mut(), &case, &text, None, &options)?;
        Ok((case, summary))
    })();
    match ran {
        Ok((case, summary)) => {
            row.take_scores(score_run(study, &case, &dir.join("series.csv")));
            row.figures = Some(RunFigures::from(&summary));
            row.summary = Some(summary);
        }
        Err(e) => row.error = Some(e.to_string()),
    }
    row
}

/// The row of combination `c` under a metric that [needs no
/// run](sph_io::Metric::needs_no_run): its simulation built and scored before its first
/// step. No step is taken, so the figures' steps and stepping time are 0 (which also
/// keeps a re-scored summary identical).
fn row_without_run(study: &Study, c: &Combination) -> StudyRow {
    let mut row = StudyRow::unrun(c);
    let scored = (|| -> Result<(RunFigures, Scored), CliError> {
        let (case, _) = crate::read_case(&study.case_path(), &c.set)?;
        crate::check_memory(&case, false)?;
        let sim = crate::driver::build(&case)?;
        let scored = score_initial(study, sim.as_ref())
            .ok_or_else(|| CliError::Setup("the metric scores a run".into()))??;
        let figures = RunFigures {
            particles: sim.fluid_count(),
            steps: 0,
            wall_seconds: 0.0,
            ns_per_particle_step: 0.0,
        };
        Ok((figures, scored))
    })();
    match scored {
        Ok((figures, scored)) => {
            row.figures = Some(figures);
            row.take_scores(Ok(scored));
        }
        Err(e) => row.error = Some(e.to_string()),
    }
    row
}

/// Re-scores the runs of an earlier `sph study` of `study` in `out` without running them:
/// each combination's scores and curves come from its `runs/<combination>/series.csv`
/// with the current metric, its table figures (particles, steps, wall time) and any error
/// from the earlier `summary.csv`. Writes `summary.csv`, `summary.md` and the plots again.
/// A combination whose series is gone (the runs are not committed with the summary)
/// keeps the earlier summary's scores; the plots already drawn are then kept and listed
/// rather than redrawn. A combination missing from the earlier summary is an error.
pub fn rescore_study(study: &Study, out: &Path) -> Result<StudyOutcome, CliError> {
    let path = out.join("summary.csv");
    let text =
        std::fs::read_to_string(&path).map_err(|e| CliError::Io(sph_io::Error::file(&path, e)))?;
    let mut lines = text.lines().map(split_csv_line);
    let header = lines.next().unwrap_or_default();
    let earlier: Vec<Vec<String>> = lines.collect();
    let axes = study.axes.len();
    let column = |name: &str| -> Result<usize, CliError> {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| CliError::Setup(format!("{}: no column `{name}`", path.display())))
    };
    let (particles, steps, wall, ns, error) = (
        column("particles")?,
        column("steps")?,
        column("wall_s")?,
        column("ns_per_particle_step")?,
        column("error")?,
    );
    let mut rows = Vec::new();
    let mut reused = 0;
    for c in study.combinations() {
        let cells = earlier
            .iter()
            .find(|r| r.len() == header.len() && r[..axes] == c.labels[..])
            .ok_or_else(|| {
                CliError::Setup(format!(
                    "{}: no row for {}: run the study first",
                    path.display(),
                    c.labels.join(" / ")
                ))
            })?;
        if study.metric.needs_no_run() {
            // Nothing was run: scoring again costs less than reading the scores back.
            rows.push(row_without_run(study, &c));
            continue;
        }
        let mut row = StudyRow::unrun(&c);
        if !cells[error].is_empty() {
            row.error = Some(cells[error].clone());
            rows.push(row);
            continue;
        }
        let number = |k: usize| -> Result<f64, CliError> {
            cells[k]
                .parse::<f64>()
                .map_err(|e| CliError::Setup(format!("{}: `{}`: {e}", path.display(), cells[k])))
        };
        row.figures = Some(RunFigures {
            particles: number(particles)? as usize,
            steps: number(steps)? as u64,
            wall_seconds: number(wall)?,
            ns_per_particle_step: number(ns)?,
        });
        let (case, _) = crate::read_case(&study.case_path(), &c.set)?;
        let series = out.join("runs").join(c.slug()).join("series.csv");
        if series.is_file() {
            row.take_scores(score_run(study, &case, &series));
        } else {
            // The runs are not kept with the summary (a fresh checkout has only the
            // summary and the plots): its scores stand as they are.
            reused += 1;
            for (k, name) in header.iter().enumerate().take(error).skip(ns + 1) {
                if !cells[k].is_empty() {
                    row.scores.push(Score {
                        name: name.clone(),
                        value: number(k)?,
                    });
                }
            }
        }
        rows.push(row);
    }
    write_summary(study, &rows, out)?;
    let plots = if reused == 0 {
        write_plots(study, &rows, out)?
    } else {
        // Without the series there are no curves to draw: keep the plots drawn from them.
        plot_files(study)?
            .into_iter()
            .filter(|p| out.join(&p.path).is_file())
            .collect()
    };
    Ok(StudyOutcome { rows, plots })
}

/// The cells of one line of our CSV: `,`-separated, a cell with `,`, `"` or a line break
/// quoted with `"` and its `"` doubled (as [`write_summary`] writes them).
fn split_csv_line(line: &str) -> Vec<String> {
    let mut cells = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                chars.next();
                if let Some(s) = cells.last_mut() {
                    s.push('"');
                }
            }
            ('"', _) => quoted = !quoted,
            (',', false) => cells.push(String::new()),
            (c, _) => {
                if let Some(s) = cells.last_mut() {
                    s.push(c);
                }
            }
        }
    }
    cells
}

/// The summary table of a study: the header (axis names, particles, steps, wall time,
/// ns per particle-step, the scores, the error) and one row of cells per run.
pub fn summary_table(study: &Study, rows: &[StudyRow]) -> (Vec<String>, Vec<Vec<String>>) {
    let mut header: Vec<String> = study.axes.iter().map(|a| a.name.clone()).collect();
    header.extend(
        ["particles", "steps", "wall_s", "ns_per_particle_step"]
            .iter()
            .map(|s| s.to_string()),
    );
    let score_names: Vec<&str> = rows
        .iter()
        .find(|r| !r.scores.is_empty())
        .map(|r| r.scores.iter().map(|s| s.name.as_str()).collect())
        .unwrap_or_default();
    header.extend(score_names.iter().map(|s| s.to_string()));
    header.push("error".into());
    let cells = |r: &StudyRow| -> Vec<String> {
        let mut v = r.combination.labels.clone();
        match &r.figures {
            Some(s) => v.extend([
                s.particles.to_string(),
                s.steps.to_string(),
                format!("{:.2}", s.wall_seconds),
                format!("{:.0}", s.ns_per_particle_step),
            ]),
            None => v.extend(std::iter::repeat_n(String::new(), 4)),
        }
        for name in &score_names {
            v.push(
                r.scores
                    .iter()
                    .find(|s| s.name == *name)
                    .map(|s| score_cell(s.value))
                    .unwrap_or_default(),
            );
        }
        v.push(r.error.clone().unwrap_or_default());
        v
    };
    (header, rows.iter().map(cells).collect())
}

/// The observed orders of a study's [`Convergence`](sph_io::Convergence), as a table: the
/// other axes' labels, the coarse and the fine label of the convergence axis, then one
/// column per score with `p = ln(e_coarse / e_fine) / ln(dx_coarse / dx_fine)`, `dx` each
/// combination's `fluid.dx`. A pair where either run failed, or a score is not positive,
/// has an empty cell. `None` when the study has no `[convergence]`.
pub fn order_table(study: &Study, rows: &[StudyRow]) -> Result<Option<OrderTable>, CliError> {
    let Some(convergence) = &study.convergence else {
        return Ok(None);
    };
    let axis = study
        .axes
        .iter()
        .position(|a| a.name == convergence.axis)
        .ok_or_else(|| CliError::Setup(format!("no axis `{}`", convergence.axis)))?;
    let others = |labels: &[String]| -> Vec<String> {
        labels
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != axis)
            .map(|(_, l)| l.clone())
            .collect()
    };
    let position = |labels: &[String]| {
        study.axes[axis]
            .values
            .iter()
            .position(|v| v.label == labels[axis])
    };
    let spacing = |c: &Combination| -> Result<f64, CliError> {
        Ok(crate::read_case(&study.case_path(), &c.set)?.0.fluid.dx)
    };
    let mut header: Vec<String> = study
        .axes
        .iter()
        .enumerate()
        .filter(|&(k, _)| k != axis)
        .map(|(_, a)| a.name.clone())
        .collect();
    header.push(format!("{} from", convergence.axis));
    header.push("to".into());
    header.extend(convergence.scores.iter().map(|s| format!("order of {s}")));
    if let Some(key) = &convergence.curve {
        header.push(format!("RMS change of {key}"));
    }
    let mut cells = Vec::new();
    for coarse in rows {
        let labels = &coarse.combination.labels;
        let Some(k) = position(labels) else { continue };
        let fine = rows.iter().find(|r| {
            position(&r.combination.labels) == Some(k + 1)
                && others(&r.combination.labels) == others(labels)
        });
        let Some(fine) = fine else { continue };
        let ratio = spacing(&coarse.combination)? / spacing(&fine.combination)?;
        let mut row = others(labels);
        row.push(labels[axis].clone());
        row.push(fine.combination.labels[axis].clone());
        for name in &convergence.scores {
            let value = |r: &StudyRow| {
                r.scores
                    .iter()
                    .find(|s| &s.name == name)
                    .map(|s| s.value.abs())
                    .filter(|v| *v > 0.0 && v.is_finite())
            };
            row.push(match (value(coarse), value(fine)) {
                (Some(a), Some(b)) => format!("{:.2}", (a / b).ln() / ratio.ln()),
                _ => String::new(),
            });
        }
        if let Some(key) = &convergence.curve {
            fn curve<'a>(r: &'a StudyRow, key: &str) -> Option<&'a [(f64, f64)]> {
                r.curves
                    .iter()
                    .find(|c| c.key == key)
                    .map(|c| c.points.as_slice())
            }
            let change = match (curve(coarse, key), curve(fine, key)) {
                (Some(c), Some(f)) => {
                    let [t0, t1] = convergence.window.unwrap_or([f64::MIN, f64::MAX]);
                    let reference: Vec<(f64, f64)> = c
                        .iter()
                        .copied()
                        .filter(|(t, _)| (t0..=t1).contains(t))
                        .collect();
                    let (t, v): (Vec<f64>, Vec<f64>) = f.iter().copied().unzip();
                    rms_relative(&t, &v, &reference, 0.0)
                }
                _ => f64::NAN,
            };
            row.push(if change.is_finite() {
                score_cell(change)
            } else {
                String::new()
            });
        }
        cells.push(row);
    }
    Ok(Some(OrderTable { header, cells }))
}

/// The observed orders of a study, as [`order_table`] gives them.
#[derive(Clone, Debug, PartialEq)]
pub struct OrderTable {
    /// The column names.
    pub header: Vec<String>,
    /// One row of cells per pair of successive resolutions.
    pub cells: Vec<Vec<String>>,
}

/// The sentence that introduces a study's observed orders.
pub fn order_caption(study: &Study) -> Option<String> {
    let c = study.convergence.as_ref()?;
    let expected = c
        .expected
        .map(|p| {
            format!(
                " The expected order is {p}; a run whose error has a part that does not \
                 shrink with dx falls below it."
            )
        })
        .unwrap_or_default();
    Some(format!(
        "Observed order between successive values of `{}`: \
         `p = ln(e_coarse / e_fine) / ln(dx_coarse / dx_fine)`, `dx` the run's `fluid.dx`.{expected}",
        c.axis
    ))
}

/// A score as a table cell: six decimals, or three significant digits in scientific
/// notation below 1e-3 (an energy floor of 1e-7 is not `0.000000`).
pub fn score_cell(value: f64) -> String {
    if value != 0.0 && value.abs() < 1e-3 {
        format!("{value:.3e}")
    } else {
        format!("{value:.6}")
    }
}

/// A Markdown table of `header` and `cells`.
pub fn markdown_table(header: &[String], cells: &[Vec<String>]) -> String {
    let cell = |s: &String| s.replace('|', "\\|").replace('\n', " ");
    let mut md = format!(
        "| {} |\n|{}\n",
        header.iter().map(cell).collect::<Vec<_>>().join(" | "),
        "---|".repeat(header.len())
    );
    for row in cells {
        md += &format!(
            "| {} |\n",
            row.iter().map(cell).collect::<Vec<_>>().join(" | ")
        );
    }
    md
}

fn write_summary(study: &Study, rows: &[StudyRow], out: &Path) -> Result<(), CliError> {
    let (header, cells) = summary_table(study, rows);
    let csv_cell = |s: &String| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_owned()
        }
    };
    let mut csv = header.join(",") + "\n";
    for row in &cells {
        csv += &(row.iter().map(csv_cell).collect::<Vec<_>>().join(",") + "\n");
    }
    let mut md = format!(
        "# Study of {}\n\n{}",
        study.case.display(),
        markdown_table(&header, &cells)
    );
    if let (Some(orders), Some(caption)) = (order_table(study, rows)?, order_caption(study)) {
        md += &format!(
            "\n## Observed order\n\n{caption}\n\n{}",
            markdown_table(&orders.header, &orders.cells)
        );
    }
    write_text(&out.join("summary.csv"), &csv)?;
    write_text(&out.join("summary.md"), &md)
}

fn write_text(path: &Path, text: &str) -> Result<(), CliError> {
    sph_io::write_atomic(path, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map_err(CliError::Io)
}

/// One plot file of a study: its path under the output folder and what it shows.
#[derive(Clone, Debug, PartialEq)]
pub struct PlotFile {
    /// The path, relative to the study's output folder (`plots/<key>[_<group>].png`).
    pub path: PathBuf,
    /// The caption.
    pub title: String,
}

/// Draws the study's plots into `out/plots/`: for each of the metric's plots, the curve of
/// every run over the reference data. With more than one axis, the runs are split by the
/// first axis' value, one file each (`front_delta-SPH.png`), so that a plot stays
/// readable; the legend names the other axes' labels. Returns the files in order.
pub fn write_plots(
    study: &Study,
    rows: &[StudyRow],
    out: &Path,
) -> Result<Vec<PlotFile>, CliError> {
    let specs = plot_specs(study)?;
    let dir = out.join("plots");
    std::fs::create_dir_all(&dir).map_err(|e| CliError::Io(sph_io::Error::file(&dir, e)))?;
    let split = study.axes.len() > 1;
    let mut files = Vec::new();
    for spec in &specs {
        for group in plot_groups(study) {
            let curves: Vec<(String, &[(f64, f64)])> = rows
                .iter()
                .filter(|r| group.is_none_or(|g| r.combination.labels[0] == g))
                .filter_map(|r| {
                    let curve = r.curves.iter().find(|c| c.key == spec.key)?;
                    let labels = if split {
                        &r.combination.labels[1..]
                    } else {
                        &r.combination.labels[..]
                    };
                    Some((labels.join(", "), curve.points.as_slice()))
                })
                .collect();
            let file = plot_file(spec, group);
            crate::plot::write_png(&out.join(&file.path), spec, &file.title, &curves)?;
            files.push(file);
        }
    }
    Ok(files)
}

/// The groups a study's plots are split by: each value of the first axis when there is
/// more than one axis, else one group of every run.
fn plot_groups(study: &Study) -> Vec<Option<&str>> {
    if study.axes.len() > 1 {
        study.axes[0]
            .values
            .iter()
            .map(|v| Some(v.label.as_str()))
            .collect()
    } else {
        vec![None]
    }
}

/// The file and caption of `spec`'s plot of `group`.
fn plot_file(spec: &crate::score::PlotSpec, group: Option<&str>) -> PlotFile {
    let (name, title) = match group {
        Some(g) => (
            format!("{}_{}.png", spec.key, Combination::slug_of(g)),
            format!("{}: {g}", spec.title),
        ),
        None => (format!("{}.png", spec.key), spec.title.clone()),
    };
    PlotFile {
        path: PathBuf::from("plots").join(name),
        title,
    }
}

/// The plot files [`write_plots`] writes for `study`, in order, without drawing them.
pub fn plot_files(study: &Study) -> Result<Vec<PlotFile>, CliError> {
    let specs = plot_specs(study)?;
    Ok(specs
        .iter()
        .flat_map(|spec| {
            plot_groups(study)
                .into_iter()
                .map(move |g| plot_file(spec, g))
        })
        .collect())
}
