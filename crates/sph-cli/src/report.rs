//! The validation report (`sph study SET.toml --report VALIDATION.md`): for each study its
//! setup (the study's `about`), the table of every combination, the goals checked against
//! the scores, the failed runs, and the plots. Every number in it comes from the runs.

use std::path::{Path, PathBuf};

use sph_io::{Goal, Study};

use crate::CliError;
use crate::study::{
    PlotFile, StudyRow, markdown_table, order_caption, order_table, score_cell, summary_table,
};

/// One study's part of a report.
pub struct ReportSection<'a> {
    /// The study.
    pub study: &'a Study,
    /// Its rows, in combination order.
    pub rows: &'a [StudyRow],
    /// Its output folder.
    pub out: PathBuf,
    /// Its plots, relative to `out`.
    pub plots: Vec<PlotFile>,
}

/// How one goal fared over the combinations it applies to.
#[derive(Clone, Debug, PartialEq)]
pub struct GoalOutcome {
    /// The combinations the goal applies to that ran and were scored.
    pub scored: usize,
    /// How many of them meet it.
    pub met: usize,
    /// The best (smallest in absolute value) score and its combination's labels.
    pub best: Option<(f64, Vec<String>)>,
    /// Combinations the goal applies to that failed or gave no value.
    pub unscored: usize,
}

/// Checks `goal` against `rows`: `|score| <= at_most` for each combination whose labels
/// match the goal's `only` filter.
pub fn check_goal(study: &Study, goal: &Goal, rows: &[StudyRow]) -> GoalOutcome {
    let applies = |r: &&StudyRow| {
        goal.only.iter().all(|(axis, label)| {
            study
                .axes
                .iter()
                .position(|a| &a.name == axis)
                .is_some_and(|k| &r.combination.labels[k] == label)
        })
    };
    let mut outcome = GoalOutcome {
        scored: 0,
        met: 0,
        best: None,
        unscored: 0,
    };
    for r in rows.iter().filter(applies) {
        let value = r
            .scores
            .iter()
            .find(|s| s.name == goal.score)
            .map(|s| s.value.abs())
            .filter(|v| v.is_finite());
        let Some(value) = value else {
            outcome.unscored += 1;
            continue;
        };
        outcome.scored += 1;
        if value <= goal.at_most {
            outcome.met += 1;
        }
        if outcome.best.as_ref().is_none_or(|(b, _)| value < *b) {
            outcome.best = Some((value, r.combination.labels.clone()));
        }
    }
    outcome
}

/// The sentence a report gives for one goal.
fn goal_line(goal: &Goal, outcome: &GoalOutcome) -> String {
    let filter = if goal.only.is_empty() {
        String::new()
    } else {
        let f: Vec<String> = goal
            .only
            .iter()
            .map(|(a, l)| format!("{a} = {l}"))
            .collect();
        format!(" at {}", f.join(", "))
    };
    let source = goal
        .source
        .as_ref()
        .map(|s| format!(" ({s})"))
        .unwrap_or_default();
    let head = format!("`|{}| <= {}`{filter}{source}", goal.score, goal.at_most);
    let unscored = if outcome.unscored > 0 {
        format!(
            "; {} combination(s) failed or gave no value",
            outcome.unscored
        )
    } else {
        String::new()
    };
    match &outcome.best {
        None => format!("- {head}: **not scored** (no combination gave a value){unscored}."),
        Some((best, labels)) if outcome.met > 0 => format!(
            "- {head}: met by {} of {}; best {} ({}){unscored}.",
            outcome.met,
            outcome.scored,
            score_cell(*best),
            labels.join(" / ")
        ),
        Some((best, labels)) => format!(
            "- {head}: **missed** by every one of {}; the best, {} ({}), is {} above the bound \
             ({:.0} % over){unscored}.",
            outcome.scored,
            score_cell(*best),
            labels.join(" / "),
            score_cell(best - goal.at_most),
            100.0 * (best - goal.at_most) / goal.at_most
        ),
    }
}

/// A path from the folder of `from` to `to`, both relative to the working directory (or
/// both absolute), written with `/`.
fn relative_to(from: &Path, to: &Path) -> String {
    let base = match from.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let absolute = |p: &Path| -> PathBuf {
        let p = std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf());
        // `.` and `..` resolved textually, so that `a/./b` and `a/b` compare equal.
        let mut out = PathBuf::new();
        for c in p.components() {
            match c {
                std::path::Component::CurDir => {}
                std::path::Component::ParentDir => {
                    out.pop();
                }
                c => out.push(c),
            }
        }
        out
    };
    let (base, to) = (absolute(base), absolute(to));
    let common = base
        .components()
        .zip(to.components())
        .take_while(|(a, b)| a == b)
        .count();
    let ups = base.components().count() - common;
    let mut parts: Vec<String> = vec!["..".into(); ups];
    parts.extend(
        to.components()
            .skip(common)
            .map(|c| c.as_os_str().to_string_lossy().into_owned()),
    );
    parts.join("/")
}

/// Writes the report to `path`: `title`, `intro`, then one section per study.
pub fn write_report(
    path: &Path,
    title: &str,
    intro: Option<&str>,
    command: &str,
    sections: &[ReportSection<'_>],
) -> Result<(), CliError> {
    let mut md = format!("# {title}\n\n");
    md += &format!(
        "Generated by `{command}`: every number and plot below comes from the runs; nothing \
         is typed by hand. Each study's own files are named in its section.\n\n"
    );
    if let Some(intro) = intro {
        md += intro.trim();
        md += "\n\n";
    }
    md += "## Contents\n\n";
    for s in sections {
        let heading = s.study.heading();
        md += &format!("- [{heading}](#{})\n", anchor(&heading));
    }
    md += "\n";
    for s in sections {
        md += &format!("## {}\n\n", s.study.heading());
        if let Some(about) = &s.study.about {
            md += about.trim();
            md += "\n\n";
        }
        md += &format!(
            "Study `{}`, {} runs; output in `{}` (`summary.csv`, `plots/`).\n\n",
            relative_to(path, &s.study.base_dir.join(file_name_of(s.study))),
            s.rows.len(),
            relative_to(path, &s.out)
        );
        if !s.study.goals.is_empty() {
            md += "### Goals\n\n";
            for goal in &s.study.goals {
                md += &goal_line(goal, &check_goal(s.study, goal, s.rows));
                md += "\n";
            }
            md += "\n";
        }
        let failed: Vec<&StudyRow> = s.rows.iter().filter(|r| r.error.is_some()).collect();
        if !failed.is_empty() {
            md += "### Failed runs\n\n";
            for r in failed {
                md += &format!(
                    "- {}: {}\n",
                    r.combination.labels.join(" / "),
                    r.error.as_deref().unwrap_or_default().replace('\n', " ")
                );
            }
            md += "\n";
        }
        md += "### Every combination\n\n";
        let (header, cells) = summary_table(s.study, s.rows);
        md += &markdown_table(&header, &cells);
        md += "\n";
        if let (Some(orders), Some(caption)) =
            (order_table(s.study, s.rows)?, order_caption(s.study))
        {
            md += &format!("### Observed order\n\n{caption}\n\n");
            md += &markdown_table(&orders.header, &orders.cells);
            md += "\n";
        }
        if !s.plots.is_empty() {
            md += "### Plots\n\n";
            for p in &s.plots {
                md += &format!(
                    "![{}]({})\n\n",
                    p.title,
                    relative_to(path, &s.out.join(&p.path))
                );
            }
        }
    }
    sph_io::write_atomic(path, |w| std::io::Write::write_all(w, md.as_bytes()))
        .map_err(CliError::Io)
}

/// The study file's name, as [`Study::read`] does not keep it: its `source`, else
/// `study.toml`.
fn file_name_of(study: &Study) -> PathBuf {
    study
        .source
        .as_ref()
        .and_then(|p| p.file_name())
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("study.toml"))
}

/// GitHub's heading anchor: lower case, spaces to `-`, other punctuation dropped.
fn anchor(heading: &str) -> String {
    heading
        .to_lowercase()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            c if c.is_alphanumeric() || c == '-' || c == '_' => Some(c),
            _ => None,
        })
        .collect()
}
