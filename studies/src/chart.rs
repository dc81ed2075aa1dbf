//! The figures' one chart helper: the font, the colours, a figure drawn as SVG and PNG with
//! the same code ([`plot_both`]), a chart's frame (caption, margins, label areas, mesh, axis
//! descriptions: [`Frame`]), its legend and the colour bar of the heat maps. The report, its
//! motor-sweep figures and the optimiser's plots all set their figures up through it.

use std::path::PathBuf;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

/// A chart's frame: everything of a figure's axes but the data drawn on them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Frame<'t> {
    /// The caption (none: no caption).
    pub caption: Option<&'t str>,
    /// The caption's font size, px.
    pub font: u32,
    /// The margin on every side, px.
    pub margin: u32,
    /// The heights of the x and the widths of the y label areas, px.
    pub label_areas: (u32, u32),
    /// The x and y axis descriptions.
    pub desc: (&'t str, &'t str),
    /// The grid lines (the heat maps go without).
    pub mesh: bool,
}

impl<'t> Frame<'t> {
    /// The figures' usual frame: `caption` at `font` px, a margin of 10, an x label area of
    /// 35 and a y label area of `y_area` px, the grid drawn.
    pub fn new(caption: &'t str, font: u32, y_area: u32, desc: (&'t str, &'t str)) -> Self {
        Frame {
            caption: Some(caption),
            font,
            margin: 10,
            label_areas: (35, y_area),
            desc,
            mesh: true,
        }
    }

    /// The same frame without grid lines.
    pub fn without_mesh(self) -> Self {
        Frame {
            mesh: false,
            ..self
        }
    }

    /// Draws the frame on `area` with axes over `x` and `y`; the chart to draw series on.
    #[allow(clippy::type_complexity)]
    pub fn on<'a, DB, X, Y>(
        &self,
        area: &'a DrawingArea<DB, Shift>,
        x: X,
        y: Y,
    ) -> Result<ChartContext<'a, DB, Cartesian2d<X::CoordDescType, Y::CoordDescType>>, String>
    where
        DB: DrawingBackend + 'a,
        X: AsRangedCoord,
        Y: AsRangedCoord,
        X::CoordDescType: ValueFormatter<X::Value>,
        Y::CoordDescType: ValueFormatter<Y::Value>,
    {
        let mut b = ChartBuilder::on(area);
        if let Some(c) = self.caption {
            b.caption(c, ("sans-serif", self.font));
        }
        let mut ch = b
            .margin(self.margin)
            .x_label_area_size(self.label_areas.0)
            .y_label_area_size(self.label_areas.1)
            .build_cartesian_2d(x, y)
            .map_err(e2s)?;
        let mut mesh = ch.configure_mesh();
        if !self.mesh {
            mesh.disable_mesh();
        }
        mesh.x_desc(self.desc.0)
            .y_desc(self.desc.1)
            .draw()
            .map_err(e2s)?;
        Ok(ch)
    }
}

/// One labelled line of a figure: its legend label, its colour and its points.
pub(crate) type Line = (String, RGBColor, Vec<(f64, f64)>);

/// Draws each `(label, colour, points)` as a line with its legend key, then the legend at `at`.
pub(crate) fn labelled_lines<'a, DB, CT>(
    ch: &mut ChartContext<'a, DB, CT>,
    lines: Vec<Line>,
    at: SeriesLabelPosition,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: plotters::coord::CoordTranslate<From = (f64, f64)>,
{
    for (label, col, pts) in lines {
        ch.draw_series(LineSeries::new(pts, &col))
            .map_err(e2s)?
            .label(label)
            .legend(line_key(col));
    }
    legend(ch, at)
}

/// A legend key of a line series: a 20 px stroke in `col`.
pub(crate) fn line_key(col: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col)
}

const COLORS: [RGBColor; 6] = [
    RGBColor(0, 170, 200),
    RGBColor(220, 40, 160),
    RGBColor(200, 30, 30),
    RGBColor(30, 150, 40),
    RGBColor(20, 60, 220),
    RGBColor(120, 120, 120),
];

/// The `i`-th colour of the figures' palette (it repeats after six).
pub(crate) fn color(i: usize) -> RGBColor {
    COLORS[i % COLORS.len()]
}

/// Registers the figures' TrueType font once (both backends lay text out with it).
pub(crate) fn ensure_font() -> Result<(), String> {
    use std::sync::OnceLock;
    static FONT: OnceLock<Result<(), String>> = OnceLock::new();
    FONT.get_or_init(|| {
        // Both backends lay text out with ab_glyph and need a TrueType font; the
        // machine's DejaVu Sans (or the one SAILBENCH_FONT names) is registered once.
        let candidates: Vec<PathBuf> = std::env::var_os("SAILBENCH_FONT")
            .map(PathBuf::from)
            .into_iter()
            .chain(
                [
                    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                    "/usr/share/fonts/TTF/DejaVuSans.ttf",
                    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
                ]
                .map(PathBuf::from),
            )
            .collect();
        for c in &candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
                    .map_err(|_| format!("{}: not a usable TrueType font", c.display()));
            }
        }
        Err(format!(
            "no TrueType font found for the figures (tried {}); install DejaVu Sans \
             (Debian: fonts-dejavu-core) or set SAILBENCH_FONT",
            candidates
                .iter()
                .map(|c| c.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ))
    })
    .clone()
}

/// Draws a figure as `<stem>.svg` and `<stem>.png` with the same drawing code.
macro_rules! plot_both {
    ($out:expr, $stem:expr, $size:expr, $written:expr, |$root:ident| $body:block) => {{
        let stem: &str = $stem;
        let svg = $out.join(format!("{stem}.svg"));
        $crate::chart::ensure_font().map_err(|message| $crate::report::ReportError::Plot {
            figure: svg.display().to_string(),
            message,
        })?;
        plot_both!(@one SVGBackend, svg, $size, $written, |$root| $body);
        let png = $out.join(format!("{stem}.png"));
        plot_both!(@one BitMapBackend, png, $size, $written, |$root| $body);
    }};
    // One backend: the figure drawn into `$path`, then listed in `$written`.
    (@one $backend:ident, $path:ident, $size:expr, $written:expr, |$root:ident| $body:block) => {{
        {
            let $root = plotters::prelude::IntoDrawingArea::into_drawing_area(
                plotters::prelude::$backend::new(&$path, $size),
            );
            let r: Result<(), String> = (|| {
                $root.fill(&plotters::prelude::WHITE).map_err(|e| e.to_string())?;
                $body
                $root.present().map_err(|e| e.to_string())
            })();
            r.map_err(|message| $crate::report::ReportError::Plot {
                figure: $path.display().to_string(),
                message,
            })?;
        }
        $written.push($path);
    }};
}
pub(crate) use plot_both;

/// A plotters error as the message of a figure's error.
pub(crate) fn e2s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// The figures' legend: white, framed, at `at` (plotters' default is `MiddleRight`).
pub(crate) fn legend<'a, DB, CT>(
    ch: &mut ChartContext<'a, DB, CT>,
    at: SeriesLabelPosition,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    CT: plotters::coord::CoordTranslate,
{
    ch.configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(e2s)
}

/// A colour from blue (low) to red (high) for `v` in [lo, hi].
pub(crate) fn heat(v: f64, lo: f64, hi: f64) -> HSLColor {
    let x = if hi > lo {
        ((v - lo) / (hi - lo)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    HSLColor((1.0 - x) * 240.0 / 360.0, 0.75, 0.5)
}

/// A vertical colour bar from `lo` (bottom) to `hi` (top), J.
pub(crate) fn colour_bar<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    lo: f64,
    hi: f64,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    let hi = if hi > lo { hi } else { lo + 1.0 };
    let mut ch = ChartBuilder::on(area)
        .margin_top(40)
        .margin_bottom(45)
        .margin_right(5)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..1.0, lo..hi)
        .map_err(e2s)?;
    ch.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(6)
        .draw()
        .map_err(e2s)?;
    let n = 60;
    ch.draw_series((0..n).map(|i| {
        let a = lo + (hi - lo) * i as f64 / n as f64;
        let b = lo + (hi - lo) * (i + 1) as f64 / n as f64;
        Rectangle::new([(0.0, a), (1.0, b)], heat((a + b) / 2.0, lo, hi).filled())
    }))
    .map_err(e2s)?;
    Ok(())
}
