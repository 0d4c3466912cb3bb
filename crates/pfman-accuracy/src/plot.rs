//! Plots of error against cost (SVG and PNG) with the Pareto front drawn.
//! PNG text uses the bundled DejaVu Sans Mono (`assets/`, its licence beside
//! it), so no system font is needed.

use plotters::coord::Shift;
use plotters::prelude::*;

use crate::sweep::{Sweep, rank_error};

static FONT: &[u8] = include_bytes!("../assets/DejaVuSansMono.ttf");
const FAMILY: &str = "sans-serif";
const SIZE: (u32, u32) = (800, 520);

/// The cost a plot puts on its x axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CostAxis {
    ShadeCycles,
    PeakBits,
}

impl CostAxis {
    pub fn label(self) -> &'static str {
        match self {
            CostAxis::ShadeCycles => "shading cycles",
            CostAxis::PeakBits => "peak pixel-memory bits",
        }
    }
    /// The file stem of its plot.
    pub fn stem(self) -> &'static str {
        match self {
            CostAxis::ShadeCycles => "error-vs-cycles",
            CostAxis::PeakBits => "error-vs-bits",
        }
    }
}

/// A point of a plot: variant name, cost, mean error, Pareto-optimal, fits.
struct Point {
    name: String,
    x: f64,
    y: f64,
    pareto: bool,
    fits: bool,
}

fn points(s: &Sweep, axis: CostAxis) -> Vec<Point> {
    s.results
        .iter()
        .filter_map(|r| {
            let m = r.measured()?;
            let y = rank_error(m);
            y.is_finite().then(|| Point {
                name: r.variant.name.clone(),
                x: match axis {
                    CostAxis::ShadeCycles => m.cost.shade_cycles as f64,
                    CostAxis::PeakBits => f64::from(m.cost.peak_bits),
                },
                y,
                pareto: m.pareto,
                fits: m.cost.fits,
            })
        })
        .collect()
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    s: &Sweep,
    axis: CostAxis,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    root.fill(&WHITE).map_err(e)?;
    let pts = points(s, axis);
    let span = |v: Vec<f64>| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        if !lo.is_finite() {
            (0.0, 1.0)
        } else {
            let pad = ((hi - lo) * 0.08).max(hi.abs() * 0.02).max(1e-3);
            (lo - pad, hi + pad)
        }
    };
    let (x0, x1) = span(pts.iter().map(|p| p.x).collect());
    let (_, y1) = span(pts.iter().map(|p| p.y).collect());
    let mut chart = ChartBuilder::on(root)
        .caption(
            format!("mean error vs {}", axis.label()),
            (FAMILY, 22).into_font(),
        )
        .margin(18)
        .x_label_area_size(45)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0f64..y1.max(0.01))
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(axis.label())
        .y_desc("mean error (1/255 steps)")
        .label_style((FAMILY, 13))
        .x_label_formatter(&|v| format!("{v:.3e}"))
        .draw()
        .map_err(e)?;
    // the Pareto front: its points in order of cost
    let mut front: Vec<(f64, f64)> = pts
        .iter()
        .filter(|p| p.pareto)
        .map(|p| (p.x, p.y))
        .collect();
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    let red = RGBColor(200, 30, 30);
    chart
        .draw_series(LineSeries::new(front, red.stroke_width(2)))
        .map_err(e)?
        .label("Pareto front")
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2)));
    let blue = RGBColor(30, 60, 200);
    for p in &pts {
        let style = if p.pareto {
            red.filled()
        } else if p.fits {
            blue.stroke_width(2)
        } else {
            BLACK.stroke_width(1)
        };
        let tag = if p.fits {
            p.name.clone()
        } else {
            format!("{} (does not fit)", p.name)
        };
        let font = (FAMILY, 13).into_font();
        chart
            .draw_series(std::iter::once(
                EmptyElement::at((p.x, p.y))
                    + Circle::new((0, 0), 5, style)
                    + Text::new(tag, (8, -16), font),
            ))
            .map_err(e)?;
    }
    chart
        .configure_series_labels()
        .label_font((FAMILY, 13))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// The plot as SVG text.
pub fn svg(s: &Sweep, axis: CostAxis) -> Result<String, String> {
    // the layout measures text with the bundled font; the SVG names the family
    register_font()?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        draw(&root, s, axis)?;
    }
    Ok(out)
}

fn register_font() -> Result<(), String> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "the bundled font could not be loaded".to_string())
    })
    .clone()
}

/// The plot as RGB8 pixels (`SIZE`), for a PNG.
pub fn raster(s: &Sweep, axis: CostAxis) -> Result<(u32, u32, Vec<u8>), String> {
    register_font()?;
    let mut buf = vec![255u8; (SIZE.0 * SIZE.1 * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, SIZE).into_drawing_area();
        draw(&root, s, axis)?;
    }
    Ok((SIZE.0, SIZE.1, buf))
}
