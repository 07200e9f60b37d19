//! Figures of the Table 2 decision: a forest plot of per-map paired differences with their
//! confidence intervals and the pooled random-effects diamond ([`forest_plot`]), and a heat
//! map of one figure over the cells of a sensitivity grid ([`heat_map`]). Both take plain
//! numbers (this crate knows no statistics and no experiment), rendered as SVG and PNG like
//! every figure of [`crate::plots`].

use crate::plots::{err, render, Draw, DrawResult, Figure, FAMILY};
use crate::Result;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// One row of a forest plot: an estimate with its interval.
#[derive(Debug, Clone, PartialEq)]
pub struct ForestRow {
    /// Row label (e.g. the map).
    pub label: String,
    /// Point estimate.
    pub mean: f64,
    /// Lower end of the interval.
    pub low: f64,
    /// Upper end of the interval.
    pub high: f64,
    /// Significantly positive (`Some(true)`, green), negative (`Some(false)`, red) or neither
    /// (`None`, blue).
    pub significant: Option<bool>,
}

/// A forest plot: per-study rows and an optional pooled estimate drawn as a diamond.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Forest {
    /// File stem.
    pub name: String,
    /// Caption.
    pub title: String,
    /// Description of the x axis (the effect and its unit).
    pub x_label: String,
    /// The rows, top to bottom.
    pub rows: Vec<ForestRow>,
    /// The pooled estimate (bottom, a diamond).
    pub pooled: Option<ForestRow>,
}

const GREEN: RGBColor = RGBColor(26, 140, 60);
const RED: RGBColor = RGBColor(200, 30, 40);
const BLUE: RGBColor = RGBColor(31, 90, 170);
/// Width of the label column of a forest plot, pixels.
const LABEL_W: u32 = 430;
/// Height of one forest-plot row, pixels.
const ROW_H: u32 = 26;

fn row_colour(s: Option<bool>) -> RGBColor {
    match s {
        Some(true) => GREEN,
        Some(false) => RED,
        None => BLUE,
    }
}

fn interval_text(r: &ForestRow) -> String {
    format!("{}   {:.2} [{:.2}, {:.2}]", r.label, r.mean, r.low, r.high)
}

struct ForestDraw<'a>(&'a Forest);

impl Draw for ForestDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let f = self.0;
        root.fill(&WHITE).map_err(err)?;
        let extra = if f.pooled.is_some() { 2 } else { 0 };
        let total = (f.rows.len() + extra).max(1) as f64;
        let (mut lo, mut hi) = (0.0f64, 0.0f64);
        for r in f.rows.iter().chain(&f.pooled) {
            for v in [r.low, r.high, r.mean] {
                if v.is_finite() {
                    lo = lo.min(v);
                    hi = hi.max(v);
                }
            }
        }
        let pad = 0.06 * (hi - lo).max(1e-9);
        let (left, right) = root.split_horizontally(LABEL_W);
        let mut chart = ChartBuilder::on(&right)
            .caption(&f.title, (FAMILY, 17))
            .margin(10)
            .x_label_area_size(44)
            .y_label_area_size(0)
            .build_cartesian_2d((lo - pad)..(hi + pad), -0.5..(total - 0.5))
            .map_err(err)?;
        chart
            .configure_mesh()
            .disable_y_mesh()
            .disable_y_axis()
            .x_desc(f.x_label.as_str())
            .label_style((FAMILY, 13))
            .axis_desc_style((FAMILY, 14))
            .draw()
            .map_err(err)?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, -0.5), (0.0, total - 0.5)],
                BLACK.mix(0.6).stroke_width(1),
            )))
            .map_err(err)?;
        let label_style = TextStyle::from((FAMILY, 13).into_font())
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        let mut labels: Vec<(String, f64)> = f
            .rows
            .iter()
            .enumerate()
            .map(|(i, r)| (interval_text(r), total - 1.0 - i as f64))
            .collect();
        if let Some(p) = &f.pooled {
            labels.push((interval_text(p), 0.0));
        }
        for (text, y) in labels {
            let (_, py) = chart.backend_coord(&(lo, y));
            left.draw(&Text::new(text, (6, py), label_style.clone()))
                .map_err(err)?;
        }
        for (i, r) in f.rows.iter().enumerate() {
            let y = total - 1.0 - i as f64;
            if !(r.mean.is_finite() && r.low.is_finite() && r.high.is_finite()) {
                continue;
            }
            let c = row_colour(r.significant);
            chart
                .draw_series([
                    PathElement::new(vec![(r.low, y), (r.high, y)], c.stroke_width(2)),
                    PathElement::new(
                        vec![(r.low, y - 0.18), (r.low, y + 0.18)],
                        c.stroke_width(2),
                    ),
                    PathElement::new(
                        vec![(r.high, y - 0.18), (r.high, y + 0.18)],
                        c.stroke_width(2),
                    ),
                ])
                .map_err(err)?;
            chart
                .draw_series(std::iter::once(Circle::new((r.mean, y), 4, c.filled())))
                .map_err(err)?;
        }
        if let Some(p) = &f.pooled {
            if p.mean.is_finite() && p.low.is_finite() && p.high.is_finite() {
                let c = row_colour(p.significant);
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        vec![(p.low, 0.0), (p.mean, 0.35), (p.high, 0.0), (p.mean, -0.35)],
                        c.filled(),
                    )))
                    .map_err(err)?;
            }
        }
        Ok(())
    }
}

/// A forest plot (module docs): one row per study, the pooled diamond at the bottom, a
/// vertical line at zero; green / red marks a significantly positive / negative row.
pub fn forest_plot(f: &Forest) -> Result<Figure> {
    let rows = (f.rows.len() + if f.pooled.is_some() { 2 } else { 0 }).max(1) as u32;
    render(
        &f.name,
        &f.title,
        (1000, 110 + ROW_H * rows),
        &ForestDraw(f),
    )
}

/// A heat map: one value per (row, column) cell, coloured on a diverging scale symmetric
/// about zero (blue above, red below), each cell labelled with its text.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct HeatMap {
    /// File stem.
    pub name: String,
    /// Caption.
    pub title: String,
    /// Column labels, left to right.
    pub columns: Vec<String>,
    /// Row labels, top to bottom.
    pub rows: Vec<String>,
    /// Values, `values[row][column]`; NaN = no value (grey).
    pub values: Vec<Vec<f64>>,
    /// Text in each cell, `labels[row][column]` (missing = the value).
    pub labels: Vec<Vec<String>>,
    /// A line under the map (what the colour means).
    pub legend: String,
}

/// Diverging colour of `t` in [−1, 1]: white at 0, blue towards +1, red towards −1.
fn diverging(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(-1.0, 1.0)
    } else {
        0.0
    };
    let (end, a) = if t >= 0.0 {
        ((33.0, 102.0, 172.0), t)
    } else {
        ((178.0, 24.0, 43.0), -t)
    };
    let mix = |e: f64| (255.0 + (e - 255.0) * a).round() as u8;
    RGBColor(mix(end.0), mix(end.1), mix(end.2))
}

const HEAT_LEFT: i32 = 230;
const HEAT_TOP: i32 = 50;
const HEAT_CELL_W: i32 = 230;
const HEAT_CELL_H: i32 = 54;

struct HeatDraw<'a>(&'a HeatMap);

impl Draw for HeatDraw<'_> {
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult {
        let h = self.0;
        root.fill(&WHITE).map_err(err)?;
        let font = |size: i32, hpos: HPos| {
            TextStyle::from((FAMILY, size).into_font())
                .color(&BLACK)
                .pos(Pos::new(hpos, VPos::Center))
        };
        root.draw(&Text::new(h.title.clone(), (10, 18), font(17, HPos::Left)))
            .map_err(err)?;
        let scale = h
            .values
            .iter()
            .flatten()
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()))
            .max(1e-12);
        for (j, c) in h.columns.iter().enumerate() {
            let x = HEAT_LEFT + j as i32 * HEAT_CELL_W + HEAT_CELL_W / 2;
            root.draw(&Text::new(
                c.clone(),
                (x, HEAT_TOP - 10),
                font(14, HPos::Center),
            ))
            .map_err(err)?;
        }
        for (i, r) in h.rows.iter().enumerate() {
            let y0 = HEAT_TOP + i as i32 * HEAT_CELL_H;
            root.draw(&Text::new(
                r.clone(),
                (8, y0 + HEAT_CELL_H / 2),
                font(14, HPos::Left),
            ))
            .map_err(err)?;
            for j in 0..h.columns.len() {
                let x0 = HEAT_LEFT + j as i32 * HEAT_CELL_W;
                let v = h
                    .values
                    .get(i)
                    .and_then(|row| row.get(j))
                    .copied()
                    .unwrap_or(f64::NAN);
                let fill = if v.is_finite() {
                    diverging(v / scale)
                } else {
                    RGBColor(200, 200, 200)
                };
                root.draw(&Rectangle::new(
                    [(x0, y0), (x0 + HEAT_CELL_W, y0 + HEAT_CELL_H)],
                    fill.filled(),
                ))
                .map_err(err)?;
                root.draw(&Rectangle::new(
                    [(x0, y0), (x0 + HEAT_CELL_W, y0 + HEAT_CELL_H)],
                    WHITE.stroke_width(2),
                ))
                .map_err(err)?;
                let text = h
                    .labels
                    .get(i)
                    .and_then(|row| row.get(j))
                    .cloned()
                    .unwrap_or_else(|| format!("{v:.2}"));
                let colour = if v.is_finite() && (v / scale).abs() > 0.6 {
                    WHITE
                } else {
                    BLACK
                };
                root.draw(&Text::new(
                    text,
                    (x0 + HEAT_CELL_W / 2, y0 + HEAT_CELL_H / 2),
                    TextStyle::from((FAMILY, 13).into_font())
                        .color(&colour)
                        .pos(Pos::new(HPos::Center, VPos::Center)),
                ))
                .map_err(err)?;
            }
        }
        let y = HEAT_TOP + h.rows.len() as i32 * HEAT_CELL_H + 20;
        root.draw(&Text::new(h.legend.clone(), (10, y), font(13, HPos::Left)))
            .map_err(err)?;
        Ok(())
    }
}

/// A heat map (see [`HeatMap`]).
pub fn heat_map(h: &HeatMap) -> Result<Figure> {
    let w = (HEAT_LEFT + HEAT_CELL_W * h.columns.len().max(1) as i32 + 20) as u32;
    let hgt = (HEAT_TOP + HEAT_CELL_H * h.rows.len().max(1) as i32 + 45) as u32;
    render(&h.name, &h.title, (w.max(600), hgt), &HeatDraw(h))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(label: &str, mean: f64, half: f64, significant: Option<bool>) -> ForestRow {
        ForestRow {
            label: label.into(),
            mean,
            low: mean - half,
            high: mean + half,
            significant,
        }
    }

    #[test]
    fn forest_plot_draws_rows_and_diamond() {
        let f = Forest {
            name: "forest".into(),
            title: "gated − paper".into(),
            x_label: "APE-reduction difference (pp)".into(),
            rows: vec![
                row("map <a>", 3.0, 2.0, Some(true)),
                row("map b", -4.0, 6.0, None),
                row("map c", f64::NAN, f64::NAN, None),
            ],
            pooled: Some(row("pooled (random effects)", 1.0, 1.5, None)),
        };
        let fig = forest_plot(&f).unwrap();
        assert!(fig.svg.contains("<svg") && fig.svg.contains("polygon"));
        // Labels are escaped in the SVG.
        assert!(fig.svg.contains("map &lt;a&gt;"), "{}", &fig.svg[..300]);
        assert!(fig.png.starts_with(b"\x89PNG"));
        assert_eq!(fig.size.1, 110 + ROW_H * 5);
        // No rows at all still draws.
        assert!(forest_plot(&Forest::default()).is_ok());
    }

    #[test]
    fn heat_map_cells_and_colours() {
        let h = HeatMap {
            name: "heat".into(),
            title: "t".into(),
            columns: vec!["×0.5".into(), "×1".into()],
            rows: vec!["p 0.5".into()],
            values: vec![vec![2.0, f64::NAN]],
            labels: vec![vec!["2.0 [1, 3]".into(), "n/a".into()]],
            legend: "blue: gated better".into(),
        };
        let fig = heat_map(&h).unwrap();
        assert!(fig.svg.contains("2.0 [1, 3]") && fig.svg.contains("n/a"));
        assert_eq!(diverging(0.0), RGBColor(255, 255, 255));
        assert_eq!(diverging(1.0), RGBColor(33, 102, 172));
        assert_eq!(diverging(-2.0), RGBColor(178, 24, 43));
        assert!(heat_map(&HeatMap::default()).is_ok());
    }
}
