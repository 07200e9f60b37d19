//! Light plots for the per-mission drill-down of an experiment report: uncertainty and
//! online position error against travelled distance, one line per strategy of one mission,
//! SVG only and thinned to at most a given number of points per line (a mission with 1 m
//! keyframes has thousands), so that hundreds of them stay small.

use super::{colour, distance_chart, draw_legend, draw_line, register_font, Draw, DrawResult};
use crate::{Error, Result};
use mission_data::{KeyframeRecord, MissionResult};
use plotters::coord::Shift;
use plotters::prelude::*;

/// What a drill-down plot shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// D-opt of the current pose's covariance.
    Uncertainty,
    /// Online position error, metres.
    OnlineError,
}

impl Quantity {
    fn of(self, k: &KeyframeRecord) -> f64 {
        match self {
            Quantity::Uncertainty => k.uncertainty_dopt,
            Quantity::OnlineError => k.online_error_m,
        }
    }
}

/// Every `step`-th keyframe, the last one always kept, and every local maximum of a thinned
/// window kept so that peaks survive: within each window of `step` keyframes, the first and
/// the largest value.
pub fn thin(ks: &[KeyframeRecord], q: Quantity, max_points: usize) -> Vec<(f64, f64)> {
    let half = (max_points / 2).max(1);
    let step = ks.len().div_ceil(half).max(1);
    let mut out = Vec::with_capacity(2 * half + 1);
    for w in ks.chunks(step) {
        let first = &w[0];
        out.push((first.travelled_m, q.of(first)));
        if let Some(peak) = w[1..]
            .iter()
            .max_by(|a, b| q.of(a).total_cmp(&q.of(b)))
            .filter(|p| q.of(p) > q.of(first))
        {
            out.push((peak.travelled_m, q.of(peak)));
        }
    }
    if let Some(last) = ks.last() {
        if out.last().map(|p| p.0) != Some(last.travelled_m) {
            out.push((last.travelled_m, q.of(last)));
        }
    }
    out
}

struct DrillPlot<'a> {
    results: &'a [&'a MissionResult],
    quantity: Quantity,
    max_points: usize,
}

impl Draw for DrillPlot<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let rs = self.results;
        let q = self.quantity;
        let ymax = super::nice_max(
            rs.iter()
                .flat_map(|r| r.keyframes.iter())
                .map(|k| q.of(k))
                .fold(0.0, f64::max),
        );
        let (caption, axis) = match q {
            Quantity::Uncertainty => ("Uncertainty of the current pose", "D-opt (x, y, yaw)"),
            Quantity::OnlineError => ("Online position error", "error (m)"),
        };
        let mut chart = distance_chart(
            root,
            rs,
            caption,
            (ymax, 70, axis),
            Some(&|v: &f64| match q {
                Quantity::Uncertainty => format!("{v:.2e}"),
                Quantity::OnlineError => format!("{v:.2}"),
            }),
        )?;
        for (i, r) in rs.iter().enumerate() {
            let label = match q {
                Quantity::Uncertainty => format!(
                    "{} (mean {:.3e}, {} closures)",
                    r.strategy,
                    r.metrics.avg_uncertainty_dopt,
                    r.loop_closures.len()
                ),
                Quantity::OnlineError => format!(
                    "{} (mean {:.2} m, {:.0} m driven)",
                    r.strategy, r.metrics.online_ape.mean, r.metrics.length_m
                ),
            };
            draw_line(
                &mut chart,
                thin(&r.keyframes, q, self.max_points),
                colour(i).stroke_width(2),
                label,
            )?;
        }
        draw_legend(&mut chart)
    }
}

/// The drill-down plot of `quantity` for the missions `results` (one mission per strategy),
/// as an SVG document of 720 × 360 pixels with at most about `max_points` points per line.
pub fn drill_svg(
    results: &[&MissionResult],
    quantity: Quantity,
    max_points: usize,
) -> Result<String> {
    if results.is_empty() {
        return Err(Error::NoMissions);
    }
    register_font();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 360)).into_drawing_area();
        DrillPlot {
            results,
            quantity,
            max_points,
        }
        .draw(&root)
        .map_err(|e| Error::Plot(format!("drill-down ({quantity:?}): {e}")))?;
        root.present()
            .map_err(|e| Error::Plot(format!("drill-down ({quantity:?}): {e}")))?;
    }
    Ok(svg)
}
