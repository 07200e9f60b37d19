//! Scatter plots of paired figures (a prediction against a simulated outcome), one panel or a
//! grid of panels, each point with an optional vertical error bar.

use super::{colour, err, render, Draw, DrawResult, Figure, FAMILY};
use crate::{Error, Result};
use plotters::coord::Shift;
use plotters::prelude::*;

/// One panel of a scatter figure.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the panel (e.g. the map and ρ).
    pub title: String,
    /// x-axis description.
    pub x_label: String,
    /// y-axis description.
    pub y_label: String,
    /// Points `(x, y, half-height of the error bar)`; a bar of 0 (or not finite) is not drawn.
    /// Non-finite points are skipped.
    pub points: Vec<(f64, f64, f64)>,
}

/// The range of `v` padded by 6 % (a degenerate range is widened around its value).
fn padded(v: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = v
        .filter(|x| x.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        let d = 0.05 * lo.abs().max(1e-12);
        return (lo - d, hi + d);
    }
    (lo - 0.06 * span, hi + 0.06 * span)
}

/// Tick label: plain for moderate magnitudes, scientific otherwise.
fn tick(v: f64, span: f64) -> String {
    let m = v.abs().max(span);
    if m != 0.0 && !(1e-2..1e4).contains(&m) {
        format!("{v:.2e}")
    } else if span < 0.1 {
        format!("{v:.4}")
    } else if span < 10.0 {
        format!("{v:.2}")
    } else {
        format!("{v:.0}")
    }
}

struct Panels<'a> {
    panels: &'a [Panel],
    columns: usize,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    c: RGBColor,
) -> DrawResult {
    area.fill(&WHITE).map_err(err)?;
    let pts: Vec<(f64, f64, f64)> = p
        .points
        .iter()
        .copied()
        .filter(|(x, y, _)| x.is_finite() && y.is_finite())
        .collect();
    let bar = |e: f64| if e.is_finite() && e > 0.0 { e } else { 0.0 };
    let (x0, x1) = padded(pts.iter().map(|q| q.0));
    let (y0, y1) = padded(pts.iter().flat_map(|q| [q.1 - bar(q.2), q.1 + bar(q.2)]));
    let (xs, ys) = (x1 - x0, y1 - y0);
    let mut chart = ChartBuilder::on(area)
        .caption(&p.title, (FAMILY, 13))
        .margin(8)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(err)?;
    chart
        .configure_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_labels(5)
        .y_labels(6)
        .x_label_formatter(&|v| tick(*v, xs))
        .y_label_formatter(&|v| tick(*v, ys))
        .label_style((FAMILY, 11))
        .axis_desc_style((FAMILY, 12))
        .draw()
        .map_err(err)?;
    chart
        .draw_series(pts.iter().filter(|q| bar(q.2) > 0.0).map(|&(x, y, e)| {
            PathElement::new(vec![(x, y - e), (x, y + e)], c.mix(0.35).stroke_width(1))
        }))
        .map_err(err)?;
    chart
        .draw_series(
            pts.iter()
                .map(|&(x, y, _)| Circle::new((x, y), 3, c.mix(0.8).filled())),
        )
        .map_err(err)?;
    Ok(())
}

impl Draw for Panels<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        root.fill(&WHITE).map_err(err)?;
        let cols = self.columns.max(1);
        let rows = self.panels.len().div_ceil(cols);
        let areas = root.split_evenly((rows, cols));
        for (i, (p, a)) in self.panels.iter().zip(&areas).enumerate() {
            draw_panel(a, p, colour(i))?;
        }
        Ok(())
    }
}

/// A grid of scatter panels, `columns` wide (each panel 340 × 300 pixels).
pub fn scatter_panels(name: &str, title: &str, panels: &[Panel], columns: usize) -> Result<Figure> {
    if panels.is_empty() {
        return Err(Error::Plot(format!(
            "{name}: a scatter figure needs a panel"
        )));
    }
    let cols = columns.clamp(1, panels.len());
    let rows = panels.len().div_ceil(cols);
    let size = (340 * cols as u32, 300 * rows as u32);
    render(
        name,
        title,
        size,
        &Panels {
            panels,
            columns: cols,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn panels_render_as_svg_and_png() {
        let p = Panel {
            title: "map A: ρ = −0.5".into(),
            x_label: "predicted".into(),
            y_label: "simulated".into(),
            points: vec![(1e-4, 2.0, 0.1), (2e-4, 1.5, 0.0), (f64::NAN, 1.0, 0.0)],
        };
        let f = scatter_panels("scatter", "t", &[p.clone(), p.clone(), p], 2).unwrap();
        assert_eq!(f.size, (680, 600));
        assert!(f.svg.contains("<svg") && f.svg.contains("</svg>"));
        assert_eq!(&f.png[..8], b"\x89PNG\r\n\x1a\n");
        assert!(scatter_panels("x", "t", &[], 2).is_err());
        // a single point (degenerate ranges) still draws
        let one = Panel {
            title: String::new(),
            x_label: String::new(),
            y_label: String::new(),
            points: vec![(3.0, 3.0, 0.0)],
        };
        assert!(scatter_panels("one", "t", &[one], 1).is_ok());
    }

    #[test]
    fn ticks_by_magnitude() {
        assert_eq!(tick(0.000123, 0.0001), "1.23e-4");
        assert_eq!(tick(1.5, 2.0), "1.50");
        assert_eq!(tick(0.05, 0.05), "0.0500");
        assert_eq!(tick(1500.0, 200.0), "1500");
    }
}
