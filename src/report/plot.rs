//! Dependency-free SVG line plots.
//!
//! Plots must open on a fresh machine, so nothing here needs a plotting crate
//! or system fonts: text is emitted as SVG `<text>` elements that the viewer
//! renders, and label widths are only estimated (≈ 0.6 × font size per
//! character) to lay the panel out.
//!
//! * Linear axes get "nice" ticks (steps of 1, 2 or 5 × 10ᵏ) that cover the
//!   data; [`Scale::Log10`] y axes get decade ticks labelled `1e-6` etc.
//! * Points that cannot be drawn (NaN, ±∞, magnitudes beyond 1e150, and
//!   non-positive values on a log axis) break the line instead of corrupting
//!   the file; a figure with nothing to draw says "no data".
//! * Dense series are decimated per pixel column, keeping the first, last,
//!   lowest and highest point of each column so spikes and chattering survive.
//! * Output is deterministic: the same figure always gives the same bytes.

use std::fmt::{self, Write as _};

/// Okabe–Ito colour-blind-safe palette, ordered so that the first colours
/// are the most distinct on white (yellow last).
const PALETTE: [&str; 8] = [
    "#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000", "#F0E442",
];

const TITLE_FS: f64 = 14.0;
const LABEL_FS: f64 = 12.0;
const TICK_FS: f64 = 11.0;
const LEGEND_FS: f64 = 11.0;
/// Estimated advance of one character, as a fraction of the font size.
const CHAR_W: f64 = 0.6;
/// Length of a tick mark, pixels.
const TICK_LEN: f64 = 5.0;
/// Values of larger magnitude are treated as non-finite (keeps ranges finite).
const MAX_ABS: f64 = 1e150;
/// Smallest panel side, pixels.
const MIN_SIDE: u32 = 60;

/// One line on a figure.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae; if `x` and `y` differ in length the extra values are ignored.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Draw dashed instead of solid.
    pub dashed: bool,
    /// Draw a marker at each point and no line (a scatter plot).
    pub markers: bool,
    /// Palette slot (colour and stroke pattern, see [`Series::with_slot`]);
    /// `None`: the series' position in its figure.
    pub slot: Option<usize>,
}

/// A labelled vertical line across the plot area at `x` (a percentile, a
/// failure time); its label goes in the legend, beside its stroke pattern.
#[derive(Clone, Debug, PartialEq)]
pub struct VLine {
    /// Abscissa, x-axis units.
    pub x: f64,
    /// Legend text, e.g. "p50 = 0.012 m".
    pub label: String,
}

impl Series {
    /// A solid line through the points `(x[i], y[i])`.
    pub fn new(label: impl Into<String>, x: Vec<f64>, y: Vec<f64>) -> Series {
        Series {
            label: label.into(),
            x,
            y,
            dashed: false,
            markers: false,
            slot: None,
        }
    }

    /// The same series drawn dashed.
    pub fn with_dash(mut self) -> Series {
        self.dashed = true;
        self
    }

    /// The same series drawn as markers only (one dot per point, no line).
    pub fn with_markers(mut self) -> Series {
        self.markers = true;
        self
    }

    /// Draw with palette slot `slot` whatever the series' position, so a
    /// meaning keeps its colour when another series is absent (e.g. "failed"
    /// cases always in slot 1). Slots 0–4 are solid; 5–7 (the second blue,
    /// black and yellow) add a dotted, dash-dot or long-dash pattern so no two
    /// of the first eight look alike; from slot 8 on the colours repeat dashed.
    pub fn with_slot(mut self, slot: usize) -> Series {
        self.slot = Some(slot);
        self
    }
}

/// How y values map to the axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Scale {
    /// Plotted as they are, with 1-2-5 ticks.
    #[default]
    Linear,
    /// Plotted as log10(y) with decade ticks; non-positive values are skipped
    /// (they break the line).
    Log10,
}

/// One panel: axes, labels and any number of series.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// Text above the panel (may be empty).
    pub title: String,
    /// Text under the x axis (may be empty).
    pub x_label: String,
    /// Text beside the y axis (may be empty).
    pub y_label: String,
    /// Mapping of the y axis.
    pub y_scale: Scale,
    /// The lines, drawn in order with colours from a fixed palette.
    pub series: Vec<Series>,
    /// One data unit is as long in x as in y (for x-y path plots); ignored
    /// with a log y axis.
    pub equal_aspect: bool,
    /// Panel width, pixels.
    pub width: u32,
    /// Panel height, pixels.
    pub height: u32,
    /// Labelled vertical lines, drawn over the data in dark grey with
    /// patterns in turn (dashed, solid, dotted).
    pub v_lines: Vec<VLine>,
    /// The x axis covers at least this range (`lo`, `hi`), e.g. to share it
    /// between panels; the data and vertical lines widen it further. When
    /// they lie inside it, the axis is exactly this range.
    pub x_span: Option<(f64, f64)>,
}

impl Figure {
    /// An empty 640 × 400 linear figure.
    pub fn new(title: impl Into<String>, x_label: impl Into<String>, y_label: impl Into<String>) -> Figure {
        Figure {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            y_scale: Scale::Linear,
            series: Vec::new(),
            equal_aspect: false,
            width: 640,
            height: 400,
            v_lines: Vec::new(),
            x_span: None,
        }
    }

    /// Add a labelled vertical line at `x` (builder style).
    pub fn with_v_line(mut self, x: f64, label: impl Into<String>) -> Figure {
        self.v_lines.push(VLine {
            x,
            label: label.into(),
        });
        self
    }

    /// Make the x axis cover at least `lo..hi` (builder style); see
    /// [`Figure::x_span`].
    pub fn with_x_span(mut self, lo: f64, hi: f64) -> Figure {
        self.x_span = Some((lo, hi));
        self
    }

    /// Add a series (builder style).
    pub fn with_series(mut self, series: Series) -> Figure {
        self.series.push(series);
        self
    }

    /// Use a log10 y axis.
    pub fn with_log_y(mut self) -> Figure {
        self.y_scale = Scale::Log10;
        self
    }

    /// Use equal data units per pixel on both axes.
    pub fn with_equal_aspect(mut self) -> Figure {
        self.equal_aspect = true;
        self
    }

    /// Set the panel size in pixels.
    pub fn with_size(mut self, width: u32, height: u32) -> Figure {
        self.width = width;
        self.height = height;
        self
    }

    /// Add a series.
    pub fn push(&mut self, series: Series) {
        self.series.push(series);
    }

    /// The figure as a standalone SVG document.
    pub fn to_svg(&self) -> String {
        let (w, h) = self.size();
        let mut out = String::new();
        svg_open(&mut out, w, h);
        self.render(&mut out);
        out.push_str("</svg>\n");
        out
    }

    fn size(&self) -> (f64, f64) {
        (
            f64::from(self.width.max(MIN_SIDE)),
            f64::from(self.height.max(MIN_SIDE)),
        )
    }

    /// The data in plot units, its bounds (widened by the vertical lines and
    /// [`Figure::x_span`]), the plot area and the legend (entries and box).
    fn geometry(&self) -> Geometry {
        let (w, h) = self.size();
        let data: Vec<Vec<Vec<(f64, f64)>>> = self.series.iter().map(|s| prepare(s, self.y_scale)).collect();
        let bounds = data_bounds(&data).map(|mut b| {
            let xs = self
                .v_lines
                .iter()
                .map(|v| v.x)
                .chain(self.x_span.into_iter().flat_map(|(lo, hi)| [lo, hi]))
                .filter(|x| x.is_finite() && x.abs() <= MAX_ABS);
            for x in xs {
                b.x = (b.x.0.min(x), b.x.1.max(x));
            }
            b
        });
        let legend = if bounds.is_some() && self.series.len() + self.v_lines.len() > 1 {
            self.legend_entries(&data, w)
        } else {
            Vec::new()
        };
        let (lw, lh) = legend_size(&legend);
        let plot = self.layout(w, h, bounds, lw);
        // The legend's own column right of the plot area, top-aligned with it.
        let legend_box = (!legend.is_empty()).then(|| {
            let x = w - LEGEND_MARGIN - lw;
            (x, plot.y0, x + lw, plot.y0 + lh)
        });
        Geometry {
            data,
            bounds,
            plot,
            legend,
            legend_box,
        }
    }

    /// Draw the panel's elements in panel coordinates (origin top-left).
    fn render(&self, out: &mut String) {
        let (w, h) = self.size();
        let Geometry {
            data,
            bounds,
            plot,
            legend,
            legend_box,
        } = self.geometry();

        let _ = writeln!(
            out,
            r##"<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
            N(w),
            N(h)
        );

        // Title, centred on the panel.
        if !self.title.trim().is_empty() {
            let (t, fs) = fit_text(&self.title, TITLE_FS, w - 12.0);
            let _ = writeln!(
                out,
                r##"<text x="{}" y="{}" font-size="{}" font-weight="bold" text-anchor="middle" fill="#222222">{}</text>"##,
                N(w / 2.0),
                N(8.0 + 0.8 * fs),
                N(fs),
                xml_escape(&t)
            );
        }

        // Grid lines (behind the data).
        let bottom = plot.y0 + plot.h;
        let right = plot.x0 + plot.w;
        if bounds.is_some() {
            out.push_str(r##"<g stroke="#e4e4e4" stroke-width="1">"##);
            out.push('\n');
            for &t in &plot.xa.ticks {
                let x = plot.px(t);
                svg_line(out, x, plot.y0, x, bottom);
            }
            for &t in &plot.ya.ticks {
                let y = plot.py(t);
                svg_line(out, plot.x0, y, right, y);
            }
            out.push_str("</g>\n");
        }

        // Data, mapped to pixels and decimated.
        let pixel: Vec<Vec<Vec<(f64, f64)>>> = data
            .iter()
            .zip(&self.series)
            .map(|(segs, s)| {
                if s.markers {
                    // Markers: every point its own one-point run (drawn as a
                    // dot), points that would print at the same spot once.
                    let mut seen = std::collections::BTreeSet::new();
                    return segs
                        .iter()
                        .flatten()
                        .map(|&(x, y)| (plot.px(x), plot.py(y)))
                        .filter(|&(x, y)| seen.insert((N(x).to_string(), N(y).to_string())))
                        .map(|p| vec![p])
                        .collect();
                }
                segs.iter()
                    .map(|seg| {
                        let p: Vec<(f64, f64)> = seg.iter().map(|&(x, y)| (plot.px(x), plot.py(y))).collect();
                        decimate(&p)
                    })
                    .collect()
            })
            .collect();
        for (i, (s, segs)) in self.series.iter().zip(&pixel).enumerate() {
            if segs.is_empty() {
                continue;
            }
            let mut d = String::new();
            let mut dots = Vec::new();
            for seg in segs {
                if let [p] = seg.as_slice() {
                    // A lone point between gaps: drawn as a dot.
                    dots.push(*p);
                    continue;
                }
                for (k, &(x, y)) in seg.iter().enumerate() {
                    let _ = write!(d, "{}{},{}", if k == 0 { "M" } else { "L" }, N(x), N(y));
                }
            }
            if !d.is_empty() {
                let _ = writeln!(
                    out,
                    r#"<path d="{}" fill="none" stroke="{}" stroke-width="1.5" stroke-linejoin="round" stroke-linecap="round"{}/>"#,
                    d,
                    colour(s.slot.unwrap_or(i)),
                    dash_attr(s.slot.unwrap_or(i), s.dashed)
                );
            }
            for (x, y) in dots {
                let _ = writeln!(
                    out,
                    r#"<circle cx="{}" cy="{}" r="2" fill="{}"/>"#,
                    N(x),
                    N(y),
                    colour(s.slot.unwrap_or(i))
                );
            }
        }

        // Vertical lines over the data.
        if bounds.is_some() {
            for (k, v) in self.v_lines.iter().enumerate() {
                let f = plot.xa.frac(v.x);
                if !(v.x.is_finite() && (0.0..=1.0).contains(&f)) {
                    continue;
                }
                let x = plot.px(v.x);
                let _ = writeln!(
                    out,
                    r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{V_LINE_COLOUR}" stroke-width="1.25"{}/>"##,
                    N(x),
                    N(plot.y0),
                    N(x),
                    N(bottom),
                    v_line_dash(k)
                );
            }
        }

        // Frame, tick marks and tick labels.
        let _ = writeln!(
            out,
            r##"<rect x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#444444" stroke-width="1"/>"##,
            N(plot.x0),
            N(plot.y0),
            N(plot.w),
            N(plot.h)
        );
        if bounds.is_some() {
            out.push_str(r##"<g stroke="#444444" stroke-width="1">"##);
            out.push('\n');
            for &t in &plot.xa.ticks {
                let x = plot.px(t);
                svg_line(out, x, bottom, x, bottom + TICK_LEN);
            }
            for &t in &plot.ya.ticks {
                let y = plot.py(t);
                svg_line(out, plot.x0 - TICK_LEN, y, plot.x0, y);
            }
            for &t in &plot.ya.minor {
                let y = plot.py(t);
                svg_line(out, plot.x0 - TICK_LEN * 0.6, y, plot.x0, y);
            }
            out.push_str("</g>\n");

            let _ = writeln!(out, r##"<g font-size="{}" fill="#222222">"##, N(TICK_FS));
            for (&t, label) in plot.xa.ticks.iter().zip(&plot.xa.labels) {
                let _ = writeln!(
                    out,
                    r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
                    N(plot.px(t)),
                    N(bottom + TICK_LEN + 3.0 + 0.8 * TICK_FS),
                    xml_escape(label)
                );
            }
            for (&t, label) in plot.ya.ticks.iter().zip(&plot.ya.labels) {
                let _ = writeln!(
                    out,
                    r#"<text x="{}" y="{}" text-anchor="end">{}</text>"#,
                    N(plot.x0 - TICK_LEN - 3.0),
                    N(plot.py(t) + 0.35 * TICK_FS),
                    xml_escape(label)
                );
            }
            out.push_str("</g>\n");
        }

        // Axis labels.
        if !self.x_label.trim().is_empty() {
            let (t, fs) = fit_text(&self.x_label, LABEL_FS, plot.w + plot.x0 - 6.0);
            let _ = writeln!(
                out,
                r##"<text x="{}" y="{}" font-size="{}" text-anchor="middle" fill="#222222">{}</text>"##,
                N(plot.x0 + plot.w / 2.0),
                N(bottom + TICK_LEN + 3.0 + TICK_FS + 4.0 + 0.8 * LABEL_FS),
                N(fs),
                xml_escape(&t)
            );
        }
        if !self.y_label.trim().is_empty() {
            let (t, fs) = fit_text(&self.y_label, LABEL_FS, plot.h + 12.0);
            let _ = writeln!(
                out,
                r##"<text transform="translate({},{}) rotate(-90)" font-size="{}" text-anchor="middle" fill="#222222">{}</text>"##,
                N(6.0 + 0.8 * fs),
                N(plot.y0 + plot.h / 2.0),
                N(fs),
                xml_escape(&t)
            );
        }

        if bounds.is_none() {
            let _ = writeln!(
                out,
                r##"<text x="{}" y="{}" font-size="{}" text-anchor="middle" fill="#777777">no data</text>"##,
                N(plot.x0 + plot.w / 2.0),
                N(plot.y0 + plot.h / 2.0 + 0.35 * LABEL_FS),
                N(LABEL_FS)
            );
        } else if let Some(r) = legend_box {
            draw_legend(out, &legend, r);
        }
    }

    /// The legend's entries: every series (marked "(no data)" when it has
    /// nothing to draw), then every vertical line; text fitted to at most
    /// [`LEGEND_MAX_FRAC`] of the panel width.
    fn legend_entries(&self, data: &[Vec<Vec<(f64, f64)>>], w: f64) -> Vec<LegendEntry> {
        let max_text = (w * LEGEND_MAX_FRAC - LEGEND_CHROME).max(40.0);
        let mut entries: Vec<LegendEntry> = self
            .series
            .iter()
            .zip(data)
            .enumerate()
            .map(|(i, (s, segs))| {
                let base = if s.label.trim().is_empty() {
                    format!("series {}", i + 1)
                } else {
                    s.label.clone()
                };
                let text = if segs.is_empty() {
                    format!("{base} (no data)")
                } else {
                    base
                };
                let (text, fs) = fit_text(&text, LEGEND_FS, max_text);
                let slot = s.slot.unwrap_or(i);
                let key = if s.markers {
                    Key::Dot(slot)
                } else {
                    Key::Line(slot, s.dashed)
                };
                LegendEntry { text, fs, key }
            })
            .collect();
        entries.extend(self.v_lines.iter().enumerate().map(|(k, v)| {
            let (text, fs) = fit_text(&v.label, LEGEND_FS, max_text);
            LegendEntry {
                text,
                fs,
                key: Key::VLine(k),
            }
        }));
        entries
    }

    /// Place the plot area and choose the axes. Margins depend on the tick
    /// labels, which depend on the plot size, so this settles in a few passes.
    /// `legend_w` (pixels, 0 for none) is reserved right of the plot area.
    fn layout(&self, w: f64, h: f64, bounds: Option<Bounds>, legend_w: f64) -> Plot {
        let top = if self.title.trim().is_empty() {
            12.0
        } else {
            8.0 + TITLE_FS + 10.0
        };
        let bottom = TICK_LEN
            + 3.0
            + TICK_FS
            + if self.x_label.trim().is_empty() {
                6.0
            } else {
                4.0 + LABEL_FS + 8.0
            };
        let y_label_space = if self.y_label.trim().is_empty() {
            6.0
        } else {
            6.0 + LABEL_FS + 6.0
        };
        let b = bounds.unwrap_or(Bounds {
            x: (0.0, 1.0),
            y: (0.0, 1.0),
        });
        let mut left = 48.0;
        let mut right = 14.0;
        let ph = (h - top - bottom).max(10.0);
        let mut axes = self.axes(b, (w - left - right).max(10.0), ph);
        for _ in 0..3 {
            let y_ticks_w = if bounds.is_some() {
                axes.1.max_label_width(TICK_FS)
            } else {
                0.0
            };
            let (first_x, last_x) = if bounds.is_some() {
                (
                    axes.0.labels.first().map_or(0.0, |l| text_width(l, TICK_FS)),
                    axes.0.labels.last().map_or(0.0, |l| text_width(l, TICK_FS)),
                )
            } else {
                (0.0, 0.0)
            };
            left = (y_label_space + y_ticks_w + 3.0 + TICK_LEN + 2.0).max(first_x / 2.0 + 4.0);
            right = (last_x / 2.0 + 6.0).max(14.0);
            if legend_w > 0.0 {
                right += LEGEND_GAP + legend_w + LEGEND_MARGIN;
            }
            axes = self.axes(b, (w - left - right).max(10.0), ph);
        }
        Plot {
            x0: left,
            y0: top,
            w: (w - left - right).max(10.0),
            h: ph,
            xa: axes.0,
            ya: axes.1,
        }
    }

    fn axes(&self, b: Bounds, pw: f64, ph: f64) -> (Axis, Axis) {
        // A span that holds all the data is the axis itself (ticks inside
        // it), so panels given one span show one range whatever their width.
        let exact = self.x_span == Some(b.x);
        let mut xa = linear_axis(b.x.0, b.x.1, pw, true, !exact);
        let mut ya = match self.y_scale {
            Scale::Linear => linear_axis(b.y.0, b.y.1, ph, false, true),
            Scale::Log10 => log_axis(b.y.0, b.y.1, ph),
        };
        if self.equal_aspect && self.y_scale == Scale::Linear {
            let ux = (xa.hi - xa.lo) / pw;
            let uy = (ya.hi - ya.lo) / ph;
            if ux > uy {
                let c = 0.5 * (ya.lo + ya.hi);
                let half = 0.5 * ux * ph;
                ya = linear_axis(c - half, c + half, ph, false, false);
            } else {
                let c = 0.5 * (xa.lo + xa.hi);
                let half = 0.5 * uy * pw;
                xa = linear_axis(c - half, c + half, pw, true, false);
            }
        }
        (xa, ya)
    }
}

/// Several panels in one SVG, row by row, `columns` to a row (e.g. a 2 × 2
/// dashboard). Each column is as wide as its widest panel, each row as tall
/// as its tallest.
pub fn grid(figures: &[Figure], columns: usize) -> String {
    if figures.is_empty() {
        return Figure::new("", "", "").to_svg();
    }
    let cols = columns.clamp(1, figures.len());
    let rows = figures.len().div_ceil(cols);
    let mut col_w = vec![0.0_f64; cols];
    let mut row_h = vec![0.0_f64; rows];
    for (i, f) in figures.iter().enumerate() {
        let (w, h) = f.size();
        col_w[i % cols] = col_w[i % cols].max(w);
        row_h[i / cols] = row_h[i / cols].max(h);
    }
    let total_w: f64 = col_w.iter().sum();
    let total_h: f64 = row_h.iter().sum();
    let mut out = String::new();
    svg_open(&mut out, total_w, total_h);
    let _ = writeln!(
        out,
        r##"<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
        N(total_w),
        N(total_h)
    );
    for (i, f) in figures.iter().enumerate() {
        let ox: f64 = col_w[..i % cols].iter().sum();
        let oy: f64 = row_h[..i / cols].iter().sum();
        let _ = writeln!(out, r#"<g transform="translate({},{})">"#, N(ox), N(oy));
        f.render(&mut out);
        out.push_str("</g>\n");
    }
    out.push_str("</svg>\n");
    out
}

// ---------------------------------------------------------------------------
// Internals.

/// One `<line>` element (styled by its enclosing group).
fn svg_line(out: &mut String, x1: f64, y1: f64, x2: f64, y2: f64) {
    let _ = writeln!(
        out,
        r#"<line x1="{}" y1="{}" x2="{}" y2="{}"/>"#,
        N(x1),
        N(y1),
        N(x2),
        N(y2)
    );
}

fn svg_open(out: &mut String, w: f64, h: f64) {
    let _ = writeln!(out, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" version="1.1" width="{}" height="{}" viewBox="0 0 {} {}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">"#,
        N(w),
        N(h),
        N(w),
        N(h)
    );
}

fn colour(i: usize) -> &'static str {
    PALETTE[i % PALETTE.len()]
}

/// The stroke pattern of palette slot `slot` (see [`Series::with_slot`]).
fn dash_attr(slot: usize, dashed: bool) -> &'static str {
    match slot % PALETTE.len() {
        _ if dashed || slot >= PALETTE.len() => r#" stroke-dasharray="6 4""#,
        5 => r#" stroke-dasharray="2 3""#,
        6 => r#" stroke-dasharray="9 3 2 3""#,
        7 => r#" stroke-dasharray="12 4""#,
        _ => "",
    }
}

/// The stroke pattern of the `k`-th vertical line.
fn v_line_dash(k: usize) -> &'static str {
    [r#" stroke-dasharray="5 3""#, "", r#" stroke-dasharray="1.5 2.5""#][k % 3]
}

/// What a legend entry's sample shows.
enum Key {
    /// A line in a palette slot, dashed or not.
    Line(usize, bool),
    /// A scatter marker in a palette slot.
    Dot(usize),
    /// The `k`-th vertical line.
    VLine(usize),
}

/// One legend line: fitted text, its font size, its sample.
struct LegendEntry {
    text: String,
    fs: f64,
    key: Key,
}

/// Everything [`Figure::render`] lays out before drawing.
struct Geometry {
    data: Vec<Vec<Vec<(f64, f64)>>>,
    bounds: Option<Bounds>,
    plot: Plot,
    legend: Vec<LegendEntry>,
    /// (x0, y0, x1, y1), panel pixels.
    legend_box: Option<(f64, f64, f64, f64)>,
}

const LEGEND_LINE_H: f64 = LEGEND_FS * 1.45;
const LEGEND_SAMPLE: f64 = 22.0;
/// Legend width besides its text: padding and the sample.
const LEGEND_CHROME: f64 = 8.0 + LEGEND_SAMPLE + 6.0 + 8.0;
/// The legend column's text is at most this fraction of the panel width.
const LEGEND_MAX_FRAC: f64 = 0.34;
/// Gap between the plot area (with its last x tick label) and the legend.
const LEGEND_GAP: f64 = 4.0;
/// Space right of the legend, pixels.
const LEGEND_MARGIN: f64 = 6.0;
const V_LINE_COLOUR: &str = "#333333";

/// Width and height of the legend box (0 × 0 without entries).
fn legend_size(entries: &[LegendEntry]) -> (f64, f64) {
    if entries.is_empty() {
        return (0.0, 0.0);
    }
    let text_w = entries
        .iter()
        .map(|e| text_width(&e.text, e.fs))
        .fold(0.0, f64::max);
    (
        LEGEND_CHROME + text_w,
        6.0 + LEGEND_LINE_H * entries.len() as f64 + 2.0,
    )
}

/// The legend in box `r` = (x0, y0, x1, y1).
fn draw_legend(out: &mut String, entries: &[LegendEntry], r: (f64, f64, f64, f64)) {
    let (bx, by) = (r.0, r.1);
    let _ = writeln!(out, r##"<g font-size="{}" fill="#222222">"##, N(LEGEND_FS));
    let _ = writeln!(
        out,
        r##"<rect x="{}" y="{}" width="{}" height="{}" fill="#ffffff" stroke="#aaaaaa" stroke-width="1"/>"##,
        N(bx),
        N(by),
        N(r.2 - r.0),
        N(r.3 - r.1)
    );
    for (i, e) in entries.iter().enumerate() {
        let cy = by + 4.0 + LEGEND_LINE_H * (i as f64 + 0.5);
        let (x1, x2) = (bx + 8.0, bx + 8.0 + LEGEND_SAMPLE);
        match e.key {
            Key::Dot(slot) => {
                let _ = writeln!(
                    out,
                    r#"<circle cx="{}" cy="{}" r="3" fill="{}"/>"#,
                    N(0.5 * (x1 + x2)),
                    N(cy),
                    colour(slot)
                );
            }
            Key::Line(slot, dashed) => {
                let _ = writeln!(
                    out,
                    r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{}" stroke-width="2"{}/>"#,
                    N(x1),
                    N(cy),
                    N(x2),
                    N(cy),
                    colour(slot),
                    dash_attr(slot, dashed)
                );
            }
            Key::VLine(k) => {
                // Drawn upright, as on the plot.
                let _ = writeln!(
                    out,
                    r#"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="{V_LINE_COLOUR}" stroke-width="1.5"{}/>"#,
                    N(0.5 * (x1 + x2)),
                    N(cy - 0.45 * LEGEND_LINE_H),
                    N(0.5 * (x1 + x2)),
                    N(cy + 0.45 * LEGEND_LINE_H),
                    v_line_dash(k)
                );
            }
        }
        let _ = writeln!(
            out,
            r#"<text x="{}" y="{}" font-size="{}">{}</text>"#,
            N(x2 + 6.0),
            N(cy + 0.35 * e.fs),
            N(e.fs),
            xml_escape(&e.text)
        );
    }
    out.push_str("</g>\n");
}

/// A pixel quantity printed with at most two decimals, trailing zeros
/// dropped; non-finite values print as 0 so the file stays valid.
struct N(f64);

impl fmt::Display for N {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = if self.0.is_finite() && self.0.abs() >= 0.005 {
            self.0
        } else {
            0.0
        };
        let s = format!("{v:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        f.write_str(s)
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Bounds {
    x: (f64, f64),
    y: (f64, f64),
}

/// A laid-out plot area in panel pixels.
struct Plot {
    x0: f64,
    y0: f64,
    w: f64,
    h: f64,
    xa: Axis,
    ya: Axis,
}

impl Plot {
    fn px(&self, x: f64) -> f64 {
        self.x0 + self.xa.frac(x) * self.w
    }

    fn py(&self, y: f64) -> f64 {
        self.y0 + self.h - self.ya.frac(y) * self.h
    }
}

/// An axis in (possibly log-transformed) data units.
#[derive(Clone, Debug, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<f64>,
    labels: Vec<String>,
    minor: Vec<f64>,
}

impl Axis {
    fn frac(&self, v: f64) -> f64 {
        let span = self.hi - self.lo;
        if span > 0.0 && span.is_finite() {
            (v - self.lo) / span
        } else {
            0.5
        }
    }

    fn max_label_width(&self, fs: f64) -> f64 {
        self.labels.iter().map(|l| text_width(l, fs)).fold(0.0, f64::max)
    }
}

/// A series in plot units (y already log10 for a log axis), split into runs
/// of drawable points.
fn prepare(s: &Series, scale: Scale) -> Vec<Vec<(f64, f64)>> {
    let mut segs = Vec::new();
    let mut cur = Vec::new();
    for (&x, &y) in s.x.iter().zip(&s.y) {
        let y = match scale {
            Scale::Linear => y,
            Scale::Log10 if y > 0.0 => y.log10(),
            Scale::Log10 => f64::NAN,
        };
        let ok = |v: f64| v.is_finite() && v.abs() <= MAX_ABS;
        if ok(x) && ok(y) {
            cur.push((x, y));
        } else if !cur.is_empty() {
            segs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        segs.push(cur);
    }
    segs
}

fn data_bounds(data: &[Vec<Vec<(f64, f64)>>]) -> Option<Bounds> {
    let mut b: Option<Bounds> = None;
    for &(x, y) in data.iter().flatten().flatten() {
        b = Some(match b {
            None => Bounds { x: (x, x), y: (y, y) },
            Some(b) => Bounds {
                x: (b.x.0.min(x), b.x.1.max(x)),
                y: (b.y.0.min(y), b.y.1.max(y)),
            },
        });
    }
    b
}

/// Decimate a run of pixel points: of each group of consecutive points in
/// the same pixel column keep the first, the last, the highest and the lowest
/// (in their original order), so the drawn envelope is unchanged.
fn decimate(pts: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(pts.len().min(4096));
    let mut i = 0;
    while i < pts.len() {
        let col = pts[i].0.floor();
        let mut j = i + 1;
        while j < pts.len() && pts[j].0.floor() == col {
            j += 1;
        }
        let (mut lo, mut hi) = (i, i);
        for (k, p) in pts.iter().enumerate().take(j).skip(i) {
            if p.1 < pts[lo].1 {
                lo = k;
            }
            if p.1 > pts[hi].1 {
                hi = k;
            }
        }
        let mut keep = [i, lo, hi, j - 1];
        keep.sort_unstable();
        let mut last = usize::MAX;
        for k in keep {
            if k != last {
                out.push(pts[k]);
                last = k;
            }
        }
        i = j;
    }
    out
}

/// A nice step of 1, 2 or 5 × 10^e giving about `target` intervals over
/// `range`; returned as (mantissa, exponent).
fn nice_step(range: f64, target: usize) -> (i64, i32) {
    let raw = range / target.max(1) as f64;
    let mut e = raw.log10().floor() as i32;
    let norm = raw / pow10(e);
    let m = if norm < 1.5 {
        1
    } else if norm < 3.0 {
        2
    } else if norm < 7.0 {
        5
    } else {
        e += 1;
        1
    };
    (m, e)
}

fn pow10(e: i32) -> f64 {
    10f64.powi(e)
}

/// `n × 10^e` with a single rounding for negative `e` (so 3 × 10⁻¹ is the
/// double nearest 0.3).
fn scaled(n: i64, e: i32) -> f64 {
    if e >= 0 {
        n as f64 * pow10(e)
    } else {
        n as f64 / pow10(-e)
    }
}

/// Tick values at multiples of the step `m × 10^e`: covering `[min, max]`
/// (first ≤ min, last ≥ max) if `cover`, else lying within it. Returns (lo,
/// hi, ticks, e).
fn ticks_with_step(min: f64, max: f64, (m, e): (i64, i32), cover: bool) -> (f64, f64, Vec<f64>, i32) {
    let step = scaled(m, e);
    let (k0, k1) = if cover {
        (
            (min / step + 1e-9).floor() as i64,
            (max / step - 1e-9).ceil() as i64,
        )
    } else {
        (
            (min / step - 1e-9).ceil() as i64,
            (max / step + 1e-9).floor() as i64,
        )
    };
    let k1 = if cover { k1.max(k0 + 1) } else { k1 };
    let ticks: Vec<f64> = (k0..=k1).map(|k| scaled(k * m, e)).collect();
    if cover {
        (scaled(k0 * m, e), scaled(k1 * m, e), ticks, e)
    } else {
        (min, max, ticks, e)
    }
}

/// The next larger 1-2-5 step.
fn next_step((m, e): (i64, i32)) -> (i64, i32) {
    match m {
        1 => (2, e),
        2 => (5, e),
        _ => (1, e + 1),
    }
}

/// Labels for ticks whose step is (1, 2 or 5) × 10^e: fixed decimals, or
/// exponent form for very large or small values.
fn linear_labels(ticks: &[f64], e: i32) -> Vec<String> {
    let step = pow10(e);
    let max_abs = ticks.iter().fold(0.0_f64, |a, t| a.max(t.abs()));
    let sci = e < -4 || max_abs >= 1e6;
    ticks
        .iter()
        .map(|&t| {
            let t = if t.abs() < step * 1e-6 { 0.0 } else { t };
            if !sci {
                format!("{:.*}", (-e).max(0) as usize, t)
            } else if t == 0.0 {
                "0".to_string()
            } else {
                let te = t.abs().log10().floor() as i32;
                format!("{:.*e}", (te - e).max(0) as usize, t)
            }
        })
        .collect()
}

/// A linear axis over `[min, max]` of `len` pixels with as many ticks as fit
/// without labels colliding. `cover` extends the range to whole ticks.
fn linear_axis(min: f64, max: f64, len: f64, horizontal: bool, cover: bool) -> Axis {
    let (mut min, mut max) = (min, max);
    let mag = min.abs().max(max.abs());
    if !(max - min > 1e-9 * mag && max - min > 1e-100) {
        let pad = if mag > 1e-100 { 0.1 * mag } else { 1.0 };
        min -= pad;
        max += pad;
    }
    // Smallest 1-2-5 step whose ticks are at least this far apart and whose
    // labels do not collide.
    let min_gap = if horizontal { 50.0 } else { 28.0 };
    let mut step = nice_step(max - min, ((len / min_gap) as usize * 2).max(4));
    for _ in 0..64 {
        let (lo, hi, ticks, e) = ticks_with_step(min, max, step, cover);
        let labels = linear_labels(&ticks, e);
        let axis = Axis {
            lo,
            hi,
            ticks,
            labels,
            minor: Vec::new(),
        };
        let spacing = match axis.ticks.as_slice() {
            [a, b, ..] => len * (b - a) / (hi - lo),
            _ => f64::INFINITY,
        };
        let need = if horizontal {
            axis.max_label_width(TICK_FS) + 10.0
        } else {
            TICK_FS * 1.6
        };
        if spacing >= need.max(min_gap) || axis.ticks.len() <= 2 {
            return axis;
        }
        step = next_step(step);
    }
    let (lo, hi, ticks, e) = ticks_with_step(min, max, step, cover);
    Axis {
        lo,
        hi,
        labels: linear_labels(&ticks, e),
        ticks,
        minor: Vec::new(),
    }
}

/// A log10 axis over `[min, max]` (already in decades) with decade ticks,
/// every k-th decade when the axis is short, and minor ticks at 2..9 when
/// decades are tall enough.
fn log_axis(min: f64, max: f64, len: f64) -> Axis {
    let mut lo = (min + 1e-9).floor() as i64;
    let mut hi = (max - 1e-9).ceil() as i64;
    if hi <= lo {
        lo -= 1;
        hi += 1;
    }
    let mut stride = 1;
    for k in [1, 2, 3, 5, 10, 20, 25, 50, 100, 200, 500] {
        stride = k;
        let n = (hi.div_euclid(k) + i64::from(hi.rem_euclid(k) != 0)) - lo.div_euclid(k);
        if len / n.max(1) as f64 >= TICK_FS * 1.6 {
            break;
        }
    }
    let lo = lo.div_euclid(stride) * stride;
    let hi = (hi + stride - 1).div_euclid(stride) * stride;
    let decades: Vec<i64> = (lo..=hi).step_by(stride as usize).collect();
    let mut minor = Vec::new();
    if stride == 1 && len / ((hi - lo) as f64) >= 30.0 {
        for d in lo..hi {
            for m in 2..=9 {
                minor.push(d as f64 + f64::from(m).log10());
            }
        }
    }
    Axis {
        lo: lo as f64,
        hi: hi as f64,
        ticks: decades.iter().map(|&d| d as f64).collect(),
        labels: decades.iter().map(|d| format!("1e{d}")).collect(),
        minor,
    }
}

fn text_width(s: &str, fs: f64) -> f64 {
    CHAR_W * fs * s.chars().count() as f64
}

/// Shrink the font (to 75 %) and then cut the text (with "…") until its
/// estimated width fits `avail` pixels.
fn fit_text(s: &str, fs: f64, avail: f64) -> (String, f64) {
    let s = s.trim();
    let w = text_width(s, fs);
    if w <= avail {
        return (s.to_string(), fs);
    }
    let small = fs * 0.75;
    let shrunk = (fs * avail / w).max(small);
    // The relative slack absorbs the rounding of fs · avail / w, which can
    // leave the exactly shrunk text a hair too wide.
    if text_width(s, shrunk) <= avail * (1.0 + 1e-9) {
        return (s.to_string(), shrunk);
    }
    let keep = ((avail / (CHAR_W * small)) as usize).saturating_sub(1).max(1);
    let mut t: String = s.chars().take(keep).collect();
    t.push('…');
    (t, small)
}

/// Escape text for XML content or attributes; characters XML 1.0 forbids
/// are dropped and line breaks become spaces.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(' '),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => {}
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
fn point_in_rect(p: (f64, f64), r: (f64, f64, f64, f64)) -> bool {
    p.0 >= r.0 && p.0 <= r.2 && p.1 >= r.1 && p.1 <= r.3
}

/// Whether segment a–b meets rectangle (x0, y0, x1, y1) (Liang–Barsky).
#[cfg(test)]
fn segment_hits_rect(a: (f64, f64), b: (f64, f64), r: (f64, f64, f64, f64)) -> bool {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
    for (p, q) in [
        (-dx, a.0 - r.0),
        (dx, r.2 - a.0),
        (-dy, a.1 - r.1),
        (dy, r.3 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return false;
            }
        } else {
            let t = q / p;
            if p < 0.0 {
                if t > t1 {
                    return false;
                }
                t0 = t0.max(t);
            } else {
                if t < t0 {
                    return false;
                }
                t1 = t1.min(t);
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Ticks with a 1-2-5 step giving about `target` intervals.
    fn linear_ticks(min: f64, max: f64, target: usize, cover: bool) -> (f64, f64, Vec<f64>, i32) {
        ticks_with_step(min, max, nice_step(max - min, target), cover)
    }

    /// Minimal XML well-formedness check: balanced, properly nested tags,
    /// quoted attributes, and no stray `<` or `&` in text.
    fn check_well_formed(svg: &str) {
        let b = svg.as_bytes();
        let mut stack: Vec<String> = Vec::new();
        let mut i = 0;
        let mut roots = 0;
        while i < b.len() {
            match b[i] {
                b'<' => {
                    let end = svg[i..].find('>').expect("unterminated tag") + i;
                    let tag = &svg[i + 1..end];
                    assert!(!tag.contains('<'), "'<' inside tag: {tag}");
                    assert_eq!(tag.matches('"').count() % 2, 0, "unbalanced quotes: {tag}");
                    if tag.starts_with('?') {
                        assert!(tag.ends_with('?'));
                    } else if let Some(name) = tag.strip_prefix('/') {
                        let open = stack.pop().expect("close without open");
                        assert_eq!(open, name.trim(), "mismatched close");
                    } else {
                        let name: String = tag
                            .chars()
                            .take_while(|c| !c.is_whitespace() && *c != '/')
                            .collect();
                        assert!(!name.is_empty(), "empty tag name");
                        if stack.is_empty() {
                            roots += 1;
                        }
                        if !tag.ends_with('/') {
                            stack.push(name);
                        }
                    }
                    i = end + 1;
                }
                b'&' => {
                    let end = svg[i..].find(';').expect("unterminated entity") + i;
                    let ent = &svg[i + 1..end];
                    assert!(
                        ["amp", "lt", "gt", "quot", "apos"].contains(&ent),
                        "bad entity {ent}"
                    );
                    i = end + 1;
                }
                b'>' => panic!("stray '>'"),
                _ => i += 1,
            }
        }
        assert!(stack.is_empty(), "unclosed: {stack:?}");
        assert_eq!(roots, 1, "exactly one root element");
        assert_eq!(svg.matches("<svg").count(), 1);
        assert_eq!(svg.matches("</svg>").count(), 1);
        assert!(!svg.contains("NaN"), "NaN in output");
        assert!(!svg.contains("inf"), "inf in output");
    }

    fn is_125(step: f64) -> bool {
        let e = step.log10().floor();
        let m = step / 10f64.powf(e);
        [1.0, 2.0, 5.0, 10.0].iter().any(|c| (m - c).abs() < 1e-6)
    }

    #[test]
    fn linear_ticks_are_1_2_5_and_cover_data() {
        let ranges = [
            (0.0, 1.0),
            (0.0, 0.7),
            (-1.3, 2.9),
            (0.1, 1.1),
            (1e-7, 3.3e-7),
            (-5e6, 1.2e7),
            (99.5, 100.2),
            (-0.003, -0.001),
            (3.0, 1000.0),
            (0.0, 10.0),
        ];
        for &(lo, hi) in &ranges {
            for target in 1..=12 {
                let (a, b, ticks, _) = linear_ticks(lo, hi, target, true);
                assert!(ticks.len() >= 2, "{lo}..{hi}: {ticks:?}");
                let step = ticks[1] - ticks[0];
                let tol = step * 1e-6;
                assert!(is_125(step), "step {step} for {lo}..{hi}");
                for w in ticks.windows(2) {
                    assert!(((w[1] - w[0]) - step).abs() <= tol, "uneven {ticks:?}");
                }
                assert!(ticks[0] <= lo + tol && *ticks.last().unwrap() >= hi - tol);
                assert_eq!((a, b), (ticks[0], *ticks.last().unwrap()));
                // Not absurdly many intervals.
                assert!(ticks.len() <= 3 * target + 3, "{lo}..{hi} t{target}: {ticks:?}");
                // Ticks lie on multiples of the step.
                for t in &ticks {
                    assert!(((t / step) - (t / step).round()).abs() < 1e-6);
                }
            }
        }
        // Within-range ticks stay inside.
        let (_, _, inside, _) = linear_ticks(-1.37, 2.91, 5, false);
        assert!(inside.iter().all(|&t| (-1.37..=2.91).contains(&t)));
        assert_eq!(inside, vec![-1.0, 0.0, 1.0, 2.0]);
    }

    #[test]
    fn linear_labels_are_clean() {
        let (_, _, t, e) = linear_ticks(0.0, 0.7, 7, true);
        let l = linear_labels(&t, e);
        assert_eq!(l, ["0.0", "0.1", "0.2", "0.3", "0.4", "0.5", "0.6", "0.7"]);
        let (_, _, t, e) = linear_ticks(-2.0, 2.0, 4, true);
        assert_eq!(linear_labels(&t, e), ["-2", "-1", "0", "1", "2"]);
        let (_, _, t, e) = linear_ticks(0.0, 4e-6, 4, true);
        assert_eq!(linear_labels(&t, e), ["0", "1e-6", "2e-6", "3e-6", "4e-6"]);
        let (_, _, t, e) = linear_ticks(1e6, 1.4e6, 4, true);
        assert_eq!(
            linear_labels(&t, e),
            ["1.0e6", "1.1e6", "1.2e6", "1.3e6", "1.4e6"]
        );
    }

    #[test]
    fn axis_ticks_do_not_collide() {
        for len in [80.0, 150.0, 300.0, 600.0, 1200.0] {
            let a = linear_axis(-12345.6, 98765.4, len, true, true);
            let px: Vec<f64> = a.ticks.iter().map(|&t| a.frac(t) * len).collect();
            let w = a.max_label_width(TICK_FS);
            if a.ticks.len() > 2 {
                for p in px.windows(2) {
                    assert!(p[1] - p[0] >= w, "len {len}: {:?} {:?}", a.labels, px);
                }
            }
        }
    }

    #[test]
    fn log_ticks_are_decades() {
        let a = log_axis(-6.3, 0.2, 300.0);
        assert_eq!(a.lo, -7.0);
        assert_eq!(a.hi, 1.0);
        assert_eq!(a.ticks, (-7..=1).map(f64::from).collect::<Vec<_>>());
        assert_eq!(a.labels[1], "1e-6");
        assert_eq!(a.labels.last().unwrap(), "1e1");
        assert!(!a.minor.is_empty());
        // Within one decade, still two decade ticks; a single value gets some room.
        let a = log_axis(2f64.log10(), 5f64.log10(), 300.0);
        assert_eq!(a.ticks, [0.0, 1.0]);
        let a = log_axis(-3.0, -3.0, 300.0);
        assert_eq!(a.ticks, [-4.0, -3.0, -2.0]);
        // Many decades on a short axis: every k-th decade, still integers.
        let a = log_axis(-300.0, 300.0, 100.0);
        assert!(a.ticks.len() <= 100 / 17 + 2, "{:?}", a.ticks);
        let k = a.ticks[1] - a.ticks[0];
        for w in a.ticks.windows(2) {
            assert_eq!(w[1] - w[0], k);
        }
        assert!(a.ticks.iter().all(|t| t.fract() == 0.0));
        assert!(a.lo <= -300.0 && a.hi >= 300.0);
    }

    fn sample_grid() -> String {
        let t: Vec<f64> = (0..2000).map(|i| i as f64 * 0.005).collect();
        let mut noise = 12345u64;
        let decay: Vec<f64> = t
            .iter()
            .map(|&t| {
                noise = noise
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let u = (noise >> 11) as f64 / (1u64 << 53) as f64;
                (-t).exp() * (1.0 + 0.3 * (u - 0.5)) + 1e-5 * u
            })
            .collect();
        let sine: Vec<f64> = t.iter().map(|&t| (3.0 * t).sin()).collect();
        let cosine: Vec<f64> = t.iter().map(|&t| 0.5 * (3.0 * t).cos()).collect();
        let th: Vec<f64> = (0..=400)
            .map(|i| i as f64 / 400.0 * std::f64::consts::TAU)
            .collect();
        let cx: Vec<f64> = th.iter().map(|a| 0.3 + 0.2 * a.cos()).collect();
        let cy: Vec<f64> = th.iter().map(|a| -0.1 + 0.2 * a.sin()).collect();
        let figs = [
            Figure::new("Tracking error |e| (log)", "t [s]", "|e| [m]")
                .with_log_y()
                .with_series(Series::new("|e|", t.clone(), decay.clone()))
                .with_series(
                    Series::new("exp(-t)", t.clone(), t.iter().map(|t| (-t).exp()).collect()).with_dash(),
                ),
            Figure::new("Sine & cosine <test>", "t [s]", "q [rad]")
                .with_series(Series::new("sin 3t", t.clone(), sine))
                .with_series(Series::new("0.5 cos 3t", t.clone(), cosine).with_dash()),
            Figure::new("End-effector path", "x [m]", "y [m]")
                .with_equal_aspect()
                .with_series(Series::new("reference", cx.clone(), cy.clone()).with_dash())
                .with_series(Series::new(
                    "actual",
                    cx.iter().map(|x| x * 1.02).collect(),
                    cy.iter().map(|y| y * 0.98).collect(),
                )),
            Figure::new("Empty", "t", "u"),
        ];
        grid(&figs, 2)
    }

    #[test]
    fn svg_is_well_formed() {
        check_well_formed(&sample_grid());
        let nan = vec![f64::NAN; 5];
        let cases = [
            Figure::new("", "", ""),
            Figure::new("all non-finite", "x", "y").with_series(Series::new("a", nan.clone(), nan.clone())),
            Figure::new("log of negatives", "x", "y")
                .with_log_y()
                .with_series(Series::new("a", vec![0.0, 1.0, 2.0], vec![-1.0, 0.0, -3.0])),
            Figure::new("constant", "x", "y").with_series(Series::new("c", vec![1.0, 1.0], vec![2.0, 2.0])),
            Figure::new("holes", "x", "y")
                .with_series(Series::new(
                    "h",
                    vec![0.0, 1.0, f64::NAN, 3.0, 4.0, 5.0, 6.0],
                    vec![1.0, f64::INFINITY, 2.0, 3.0, f64::NEG_INFINITY, 1e300, 2.0],
                ))
                .with_series(Series::new("none", vec![], vec![])),
            Figure::new("tiny", "x", "y")
                .with_size(1, 1)
                .with_series(Series::new("s", vec![0.0, 1.0], vec![0.0, 1.0])),
            Figure::new("huge", "x", "y").with_series(Series::new(
                "s",
                vec![-1e150, 1e150],
                vec![-1e150, 1e150],
            )),
        ];
        for f in &cases {
            check_well_formed(&f.to_svg());
        }
        check_well_formed(&grid(&cases, 3));
        check_well_formed(&grid(&[], 2));
        check_well_formed(&grid(&cases[..1], 0));
    }

    #[test]
    fn no_data_note() {
        assert!(Figure::new("e", "x", "y").to_svg().contains(">no data<"));
        let nan = vec![f64::NAN; 3];
        let f = Figure::new("n", "x", "y").with_series(Series::new("a", nan.clone(), nan.clone()));
        assert!(f.to_svg().contains(">no data<"));
        // One empty series among good ones: marked in the legend.
        let f = Figure::new("n", "x", "y")
            .with_series(Series::new("good", vec![0.0, 1.0], vec![0.0, 1.0]))
            .with_series(Series::new("bad", nan.clone(), nan));
        let svg = f.to_svg();
        assert!(svg.contains(">bad (no data)<"));
        assert!(!svg.contains(">no data<"));
    }

    #[test]
    fn breaks_lines_at_bad_points() {
        let f = Figure::new("", "", "").with_series(Series::new(
            "s",
            vec![0.0, 1.0, 2.0, 3.0, 4.0],
            vec![0.0, 1.0, f64::NAN, 1.0, 0.0],
        ));
        let svg = f.to_svg();
        let path = svg.lines().find(|l| l.starts_with("<path")).unwrap();
        assert_eq!(path.matches('M').count(), 2);
        let segs = prepare(&f.series[0], Scale::Linear);
        assert_eq!(segs.len(), 2);
        let log = Series::new("s", vec![0.0, 1.0, 2.0], vec![1.0, -1.0, 100.0]);
        assert_eq!(
            prepare(&log, Scale::Log10),
            vec![vec![(0.0, 0.0)], vec![(2.0, 2.0)]]
        );
    }

    #[test]
    fn decimation_keeps_spikes() {
        // 100 000 points over 500 pixel columns with one spike up and one down.
        let n = 100_000;
        let pts: Vec<(f64, f64)> = (0..n)
            .map(|i| {
                let y = match i {
                    31_337 => -400.0,
                    77_777 => 900.0,
                    _ => 200.0 + 5.0 * ((i % 7) as f64 - 3.0),
                };
                (i as f64 * 500.0 / n as f64, y)
            })
            .collect();
        let d = decimate(&pts);
        assert!(d.len() <= 4 * 500, "{} points kept", d.len());
        assert!(d.contains(&pts[31_337]));
        assert!(d.contains(&pts[77_777]));
        let (lo, hi) = d
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.1), b.max(p.1)));
        assert_eq!((lo, hi), (-400.0, 900.0));
        // Order is preserved.
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
        // Sparse data is untouched.
        let sparse = [(0.0, 1.0), (3.0, 2.0), (7.5, 0.5)];
        assert_eq!(decimate(&sparse), sparse);

        // Through the whole figure: the spike still reaches the top of the axis.
        let x: Vec<f64> = (0..n).map(|i| i as f64).collect();
        let y: Vec<f64> = (0..n)
            .map(|i| if i == 50_000 { 10.0 } else { (i % 2) as f64 })
            .collect();
        let f = Figure::new("", "", "").with_series(Series::new("chatter", x, y));
        let svg = f.to_svg();
        let path = svg.lines().find(|l| l.starts_with("<path")).unwrap();
        assert!(path.matches('L').count() < 4 * 700, "not decimated");
        let (w, h) = f.size();
        let plot = f.layout(w, h, data_bounds(&[prepare(&f.series[0], Scale::Linear)]), 0.0);
        assert!(path.contains(&format!(",{}L", N(plot.py(10.0)))));
        assert!(path.contains(&format!(",{}L", N(plot.py(0.0)))));
        assert!(path.contains(&format!(",{}L", N(plot.py(1.0)))));
    }

    #[test]
    fn escaping() {
        assert_eq!(
            xml_escape(r#"a<b & "c" > 'd'"#),
            "a&lt;b &amp; &quot;c&quot; &gt; &apos;d&apos;"
        );
        assert_eq!(xml_escape("x\u{1}\ny"), "x y");
        let f = Figure::new("<script>&", "x < 1", "\"y\"").with_series(Series::new(
            "a&b",
            vec![0.0, 1.0],
            vec![0.0, 1.0],
        ));
        let svg = f.to_svg();
        check_well_formed(&svg);
        assert!(svg.contains("&lt;script&gt;&amp;"));
        assert!(!svg.contains("<script"));
    }

    #[test]
    fn deterministic() {
        assert_eq!(sample_grid(), sample_grid());
        let f = Figure::new("t", "x", "y").with_series(Series::new("s", vec![0.1, 0.2], vec![0.3, 0.4]));
        assert_eq!(f.to_svg(), f.clone().to_svg());
    }

    #[test]
    fn equal_aspect_has_equal_units_per_pixel() {
        let th: Vec<f64> = (0..100).map(|i| i as f64 * 0.0635).collect();
        let f = Figure::new("c", "x", "y")
            .with_equal_aspect()
            .with_series(Series::new(
                "c",
                th.iter().map(|a| 5.0 * a.cos()).collect(),
                th.iter().map(|a| a.sin()).collect(),
            ));
        let (w, h) = f.size();
        let b = data_bounds(&[prepare(&f.series[0], Scale::Linear)]);
        let p = f.layout(w, h, b, 0.0);
        let ux = (p.xa.hi - p.xa.lo) / p.w;
        let uy = (p.ya.hi - p.ya.lo) / p.h;
        assert!((ux / uy - 1.0).abs() < 1e-9, "{ux} vs {uy}");
        // Data still inside.
        let b = b.unwrap();
        assert!(p.xa.lo <= b.x.0 && p.xa.hi >= b.x.1);
        assert!(p.ya.lo <= b.y.0 && p.ya.hi >= b.y.1);
        assert!(p.ya.ticks.iter().all(|&t| t >= p.ya.lo && t <= p.ya.hi));
    }

    #[test]
    fn legend_only_with_several_series() {
        let one = Figure::new("", "", "").with_series(Series::new("only", vec![0.0, 1.0], vec![0.0, 1.0]));
        assert!(!one.to_svg().contains(">only<"));
        let two = one
            .clone()
            .with_series(Series::new("second", vec![0.0, 1.0], vec![1.0, 0.0]));
        let svg = two.to_svg();
        assert!(svg.contains(">only<") && svg.contains(">second<"));
        assert!(svg.contains(PALETTE[0]) && svg.contains(PALETTE[1]));
    }

    /// Figures of every kind the crate draws (lines, log, equal aspect,
    /// scatter, vertical lines, many and long labels, small panels).
    fn figure_kinds() -> Vec<Figure> {
        let t: Vec<f64> = (0..500).map(|i| i as f64 * 0.01).collect();
        let wave = |k: f64| -> Vec<f64> { t.iter().map(|&t| (k * t).sin() + k).collect() };
        let mut overlay = Figure::new("eight controllers", "t (s)", "τ (N·m)");
        for k in 0..8 {
            overlay.push(Series::new(format!("controller-{k}"), t.clone(), wave(k as f64)));
        }
        let long = Figure::new("long labels", "t", "y")
            .with_size(380, 260)
            .with_series(Series::new("a".repeat(120), t.clone(), wave(1.0)))
            .with_series(Series::new("b", t.clone(), wave(2.0)).with_dash());
        let log = Figure::new("log", "t", "‖e‖")
            .with_log_y()
            .with_series(Series::new(
                "e",
                t.clone(),
                t.iter().map(|t| (-t).exp()).collect(),
            ))
            .with_v_line(2.5, "failed at t = 2.5 s: ‖τ‖ not finite");
        let path = Figure::new("path", "x", "y")
            .with_equal_aspect()
            .with_series(Series::new("p", wave(1.0), wave(2.0)))
            .with_series(Series::new("p_d", wave(1.0), wave(3.0)).with_dash());
        let scatter = Figure::new("scatter", "k", "m")
            .with_size(380, 260)
            .with_series(Series::new("ok (n=3)", vec![1.0, 2.0, 3.0], vec![1.0, 4.0, 9.0]).with_markers())
            .with_series(
                Series::new("failed (n=1)", vec![4.0], vec![16.0])
                    .with_markers()
                    .with_slot(1),
            );
        let hist = Figure::new("hist", "v", "cases")
            .with_size(380, 260)
            .with_series(Series::new(
                "v",
                vec![0.0, 0.0, 1.0, 1.0, 2.0, 2.0],
                vec![0.0, 3.0, 3.0, 5.0, 5.0, 0.0],
            ))
            .with_v_line(0.1, "p5 = 0.1")
            .with_v_line(1.0, "p50 = 1")
            .with_v_line(1.9, "p95 = 1.9");
        vec![overlay, long, log, path, scatter, hist]
    }

    #[test]
    fn legend_lies_outside_the_plot_area_and_inside_the_panel() {
        for f in figure_kinds() {
            let g = f.geometry();
            let (w, h) = f.size();
            let r = g.legend_box.unwrap_or_else(|| panic!("{}: no legend", f.title));
            let p = &g.plot;
            // Disjoint from the frame: entirely right of it.
            assert!(
                r.0 > p.x0 + p.w,
                "{}: legend {r:?} meets plot {:?}",
                f.title,
                (p.x0, p.w)
            );
            assert!(
                r.2 <= w && r.3 <= h && r.1 >= 0.0,
                "{}: legend {r:?} leaves the panel",
                f.title
            );
            // Its size follows from its labels (0.6 × font size per character).
            let widest = g
                .legend
                .iter()
                .map(|e| CHAR_W * e.fs * e.text.chars().count() as f64)
                .fold(0.0, f64::max);
            assert!((r.2 - r.0 - LEGEND_CHROME - widest).abs() < 1e-9, "{}", f.title);
            assert_eq!(g.legend.len(), f.series.len() + f.v_lines.len());
            // No drawn data point or segment enters it.
            let px: Vec<(f64, f64)> = g
                .data
                .iter()
                .flatten()
                .flatten()
                .map(|&(x, y)| (p.px(x), p.py(y)))
                .collect();
            assert!(px.iter().all(|&q| !point_in_rect(q, r)), "{}", f.title);
            assert!(px.windows(2).all(|s| !segment_hits_rect(s[0], s[1], r)) || px.len() < 2);
            // The plot area keeps most of the panel width.
            assert!(p.w > 0.45 * w, "{}: plot width {} of {w}", f.title, p.w);
        }
    }

    /// Text that fits once shrunk is shrunk, not cut (the shrink factor is
    /// exact up to rounding).
    #[test]
    fn fit_text_shrinks_before_cutting() {
        for n in 1..200 {
            let s = "x".repeat(n);
            for avail in [173.6, 100.0, 57.3, 41.0] {
                let (t, fs) = fit_text(&s, LEGEND_FS, avail);
                if text_width(&s, 0.75 * LEGEND_FS) <= avail {
                    assert_eq!(t, s, "n = {n}, avail = {avail}");
                }
                assert!(text_width(&t, fs) <= avail * (1.0 + 1e-9) || t.chars().count() <= 2);
            }
        }
    }

    #[test]
    fn eight_series_look_pairwise_different() {
        let styles: Vec<(&str, &str)> = (0..8).map(|i| (colour(i), dash_attr(i, false))).collect();
        for i in 0..8 {
            for j in 0..i {
                assert_ne!(styles[i], styles[j], "slots {i} and {j}");
            }
        }
        // The two blues differ in pattern too.
        let blue = |c: &str| c == "#0072B2" || c == "#56B4E9";
        let blues: Vec<_> = styles.iter().filter(|s| blue(s.0)).collect();
        assert_eq!(blues.len(), 2);
        assert_ne!(blues[0].1, blues[1].1);
    }

    #[test]
    fn v_lines_are_drawn_at_their_x_and_widen_the_axis() {
        let f = Figure::new("", "t", "y")
            .with_series(Series::new("y", vec![0.0, 1.0], vec![0.0, 1.0]))
            .with_v_line(3.0, "at 3");
        let g = f.geometry();
        assert!(g.plot.xa.hi >= 3.0);
        let x = N(g.plot.px(3.0)).to_string();
        let svg = f.to_svg();
        assert!(
            svg.contains(&format!(r#"x1="{x}" y1="{}" x2="{x}""#, N(g.plot.y0))),
            "{svg}"
        );
        assert!(svg.contains(">at 3<"));
        // A span covers at least its range.
        let g = f.clone().with_x_span(-5.0, 0.5).geometry();
        assert!(g.plot.xa.lo <= -5.0 && g.plot.xa.hi >= 3.0);
        // A span holding everything is the axis, whatever the panel width.
        for w in [300, 380, 640] {
            let g = f.clone().with_size(w, 260).with_x_span(-0.35, 3.7).geometry();
            assert_eq!((g.plot.xa.lo, g.plot.xa.hi), (-0.35, 3.7), "width {w}");
        }
    }

    #[test]
    fn markers_draw_dots_and_no_line() {
        let x = vec![0.0, 1.0, 2.0, 2.0, 3.0, f64::NAN];
        let y = vec![1.0, 3.0, 2.0, 2.0, 0.5, 1.0];
        let f = Figure::new("scatter", "x", "y")
            .with_series(Series::new("cases", x, y).with_markers())
            .with_series(Series::new("fit", vec![0.0, 3.0], vec![1.0, 1.0]));
        let svg = f.to_svg();
        check_well_formed(&svg);
        // Four distinct drawable points (one duplicate, one NaN), one legend marker,
        // and only the line series as a path.
        assert_eq!(svg.matches(r##"r="2" fill="#0072B2""##).count(), 4, "{svg}");
        assert_eq!(svg.matches(r##"r="3" fill="#0072B2""##).count(), 1);
        assert_eq!(svg.lines().filter(|l| l.starts_with("<path")).count(), 1);
        // Points in one pixel column are all kept (no line decimation).
        let n = 50;
        let col = Figure::new("", "", "").with_series(
            Series::new(
                "c",
                vec![1.0; n].into_iter().chain([2.0]).collect(),
                (0..=n).map(|i| i as f64).collect(),
            )
            .with_markers(),
        );
        assert_eq!(col.to_svg().matches("<circle").count(), n + 1);
        assert_eq!(f.to_svg(), svg, "deterministic");
    }
}
