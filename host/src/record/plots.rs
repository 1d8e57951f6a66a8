//! Figures of a record (`gantry plot RECORD --out DIR`), as SVG files
//! (plotters, no system font libraries): per robot its joint positions and
//! velocities over time against their limits, the motor efforts of dynamic
//! robots, its minimum distance to the obstacles over time and, for a
//! balance-checked robot, the ZMP's margin in the support polygon; one figure
//! per graph stream (task errors and the like); and an `index.html` that
//! shows them all.

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::recording::{Record, check_samples};
use crate::collision::MeshCache;
use crate::scene::Scene;

/// Colours of successive series.
const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

/// One curve: a name, (t, value) points, and optional ± limits.
struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    limits: Option<(f64, f64)>,
}

/// A file-system-safe version of a name.
fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// Draws `series` into `file` (SVG) with a title and axis labels; limits
/// as dashed lines in the series' colour.
fn figure(file: &Path, title: &str, y_label: &str, series: &[Series]) -> Result<(), String> {
    let fail = |e: String| format!("{}: {e}", file.display());
    let (mut t0, mut t1, mut lo, mut hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in series {
        for &(t, v) in &s.points {
            t0 = t0.min(t);
            t1 = t1.max(t);
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if let Some((a, b)) = s.limits.filter(|(a, b)| a.is_finite() && b.is_finite()) {
            lo = lo.min(a);
            hi = hi.max(b);
        }
    }
    // No span (or no finite values): a unit range around what there is.
    if t0.partial_cmp(&t1) != Some(std::cmp::Ordering::Less) {
        t0 = if t0.is_finite() { t0 } else { 0.0 };
        t1 = t0 + 1.0;
    }
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        let mid = if lo.is_finite() { lo } else { 0.0 };
        (lo, hi) = (mid - 1.0, mid + 1.0);
    }
    let margin = 0.05 * (hi - lo);
    let root = SVGBackend::new(file, (900, 480)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| fail(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, (lo - margin)..(hi + margin))
        .map_err(|e| fail(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(y_label)
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    for (k, s) in series.iter().enumerate() {
        let color = PALETTE[k % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(|e| fail(e.to_string()))?
            .label(s.name.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        if let Some((a, b)) = s.limits {
            for limit in [a, b].into_iter().filter(|l| l.is_finite()) {
                let dashes = (0..40).map(|i| {
                    let (ta, tb) = (
                        t0 + (t1 - t0) * i as f64 / 40.0,
                        t0 + (t1 - t0) * (i as f64 + 0.5) / 40.0,
                    );
                    PathElement::new(
                        vec![(ta, limit), (tb, limit)],
                        color.mix(0.6).stroke_width(1),
                    )
                });
                chart.draw_series(dashes).map_err(|e| fail(e.to_string()))?;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.3))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|e| fail(e.to_string()))?;
    root.present().map_err(|e| fail(e.to_string()))
}

/// The record's samples checked again on the scene: each robot's distance
/// to the nearest obstacle or other robot at every sample (the other robots
/// where the record has them; empty for a robot with nothing to measure
/// to), and each balance check's ZMP margin.
fn checked(record: &Record, scene: &Scene, meshes: &mut MeshCache) -> Result<Checked, String> {
    let mut out = Checked {
        clearances: vec![Vec::new(); scene.robots.len()],
        zmp_margins: vec![Vec::new(); scene.balance_checks.len()],
    };
    check_samples(record, scene, meshes, |k, verifier, distances| {
        let t = record.samples[k].t;
        for (r, distance) in distances.into_iter().enumerate() {
            out.clearances[r].extend(distance.map(|d| (t, d)));
        }
        for (margins, verdict) in out.zmp_margins.iter_mut().zip(&verifier.balance) {
            // Each step's ZMP is found once the step after it is in.
            if let Some(m) = verdict.last_margin
                && margins.last().is_none_or(|l: &(f64, f64)| l.0 < m.0)
            {
                margins.push(m);
            }
        }
    })?;
    Ok(out)
}

/// What the checks of a record's samples measured, over time.
struct Checked {
    /// By robot: the distance to the nearest obstacle or other robot.
    clearances: Vec<Vec<(f64, f64)>>,
    /// By balance check: the ZMP's distance inside the support polygon.
    zmp_margins: Vec<Vec<(f64, f64)>>,
}

/// Writes every figure of `record` (made from `scene`) into `dir`; returns
/// the files written, `index.html` last.
pub fn write_plots(
    record: &Record,
    scene: &Scene,
    dir: &Path,
    meshes: &mut MeshCache,
) -> Result<Vec<PathBuf>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let header = &record.header;
    if header.robots.len() != scene.robots.len() {
        return Err(format!(
            "the record has {} robots, the scene {} has {}: not the scene it was recorded from",
            header.robots.len(),
            scene.file.display(),
            scene.robots.len()
        ));
    }
    let mut written = Vec::new();
    let checked = checked(record, scene, meshes)?;
    let mut clearances = checked.clearances.into_iter();
    for (r, robot) in scene.robots.iter().enumerate() {
        let model = &robot.model;
        let joint_series = |pick: fn(&super::recording::RobotSample) -> &Vec<f64>,
                            limits: &dyn Fn(usize) -> Option<(f64, f64)>|
         -> Vec<Series> {
            model
                .joints
                .iter()
                .enumerate()
                .map(|(j, joint)| Series {
                    name: joint.name.clone(),
                    points: record
                        .samples
                        .iter()
                        .map(|s| (s.t, pick(&s.robots[r]).get(j).copied().unwrap_or(f64::NAN)))
                        .collect(),
                    limits: limits(j),
                })
                .collect()
        };
        let stem = file_stem(&robot.name);
        let finite = |(a, b): (f64, f64)| (a.is_finite() || b.is_finite()).then_some((a, b));
        let plots = [
            (
                "positions",
                "position (rad or m)",
                joint_series(|s| &s.q, &|j| {
                    finite((model.joints[j].limits.lower, model.joints[j].limits.upper))
                }),
            ),
            (
                "velocities",
                "velocity (rad/s or m/s)",
                joint_series(|s| &s.v, &|j| {
                    let v = model.joints[j].limits.velocity;
                    finite((-v, v))
                }),
            ),
        ];
        for (what, unit, series) in plots {
            let file = dir.join(format!("{stem}-{what}.svg"));
            figure(
                &file,
                &format!("{}: joint {what}", robot.name),
                unit,
                &series,
            )?;
            written.push(file);
        }
        let efforts = joint_series(|s| &s.effort, &|j| {
            let e = model.joints[j].limits.effort;
            finite((-e, e))
        });
        if efforts.iter().any(|s| s.points.iter().any(|p| p.1 != 0.0)) {
            let file = dir.join(format!("{stem}-efforts.svg"));
            figure(
                &file,
                &format!("{}: motor efforts", robot.name),
                "effort (N·m or N)",
                &efforts,
            )?;
            written.push(file);
        }
        let points = clearances.next().unwrap_or_default();
        if !points.is_empty() {
            let file = dir.join(format!("{stem}-distance.svg"));
            let series = [Series {
                name: "to the nearest obstacle or other robot".to_owned(),
                points,
                limits: None,
            }];
            figure(
                &file,
                &format!("{}: minimum distance", robot.name),
                "distance (m)",
                &series,
            )?;
            written.push(file);
        }
    }
    for (check, points) in scene.balance_checks.iter().zip(checked.zmp_margins) {
        if points.is_empty() {
            continue;
        }
        let robot = &scene.robots[check.robot].name;
        let file = dir.join(format!("{}-zmp-margin.svg", file_stem(robot)));
        let series = [Series {
            name: "ZMP inside the support polygon (negative: outside)".to_owned(),
            points,
            limits: Some((0.0, f64::NAN)),
        }];
        figure(
            &file,
            &format!("{robot}: ZMP margin"),
            "distance (m)",
            &series,
        )?;
        written.push(file);
    }
    let mut streams: std::collections::BTreeMap<&str, Vec<(f64, f64)>> = Default::default();
    for sample in &record.samples {
        for (name, value) in &sample.graphs {
            streams.entry(name).or_default().push((sample.t, *value));
        }
    }
    for (name, points) in streams {
        let file = dir.join(format!("graph-{}.svg", file_stem(name)));
        let series = [Series {
            name: name.to_owned(),
            points,
            limits: None,
        }];
        figure(&file, name, "value", &series)?;
        written.push(file);
    }
    let index = dir.join("index.html");
    let images: String = written
        .iter()
        .filter_map(|f| f.file_name())
        .map(|f| {
            format!(
                "<figure><img src=\"{0}\" alt=\"{0}\"></figure>\n",
                f.to_string_lossy()
            )
        })
        .collect();
    let page = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{0} — Gantry plots</title>\n\
         <style>body{{font:14px sans-serif;margin:16px}} img{{max-width:100%}} figure{{margin:0 0 12px}}</style>\n\
         </head><body><h1>{0}</h1>\n{images}</body></html>\n",
        scene.file.display()
    );
    std::fs::write(&index, page).map_err(|e| format!("cannot write {}: {e}", index.display()))?;
    written.push(index);
    Ok(written)
}
