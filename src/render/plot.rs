//! SVG line plot of the objective per iteration over the stages of a solve.
//!
//! Stages are laid end to end along the x axis: value `j` of stage `k` is drawn at iteration
//! `o_k + j`, where `o_k` is the number of values of the stages before it. Dashed vertical lines
//! separate the stages and each stage is labelled above the plot; a legend repeats the labels
//! with their colours. The y axis is logarithmic when every value is positive and the largest is
//! more than 100 times the smallest, linear otherwise. SVG user units are pixels with the origin
//! at the top-left corner and `y` down.

use std::path::Path;

use crate::error::Error;
use crate::render::DrawProblem;

/// The objective values of one stage of a solve, one per iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    pub label: String,
    pub values: Vec<f64>,
}

const WIDTH: f64 = 860.0;
const HEIGHT: f64 = 480.0;
const LEFT: f64 = 84.0;
const RIGHT: f64 = WIDTH - 24.0;
const TOP: f64 = 64.0;
const BOTTOM: f64 = HEIGHT - 56.0;
/// Horizontal pixels a stage number over the plot needs (narrower stages go unnumbered there).
const STAGE_NUMBER_ROOM: f64 = 16.0;
/// Ratio max/min above which positive values get a log axis (more than two decades).
const LOG_RATIO: f64 = 100.0;
/// Stage colours, reused cyclically.
const PALETTE: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2",
];

/// Writes [`energy_svg_text`] to `path`.
pub fn energy_svg(series: &[Series], path: &Path, title: &str) -> Result<(), Error> {
    let svg = energy_svg_text(series, title).map_err(|problem| Error::Draw {
        path: path.to_path_buf(),
        problem,
    })?;
    std::fs::write(path, svg).map_err(|e| Error::io(path, e))
}

/// The plot as an SVG document. Every series gets a legend entry and, when it has values, one
/// `<polyline>`; at least one value is needed, and all must be finite.
pub fn energy_svg_text(series: &[Series], title: &str) -> Result<String, DrawProblem> {
    for (s, stage) in series.iter().enumerate() {
        if let Some(index) = stage.values.iter().position(|v| !v.is_finite()) {
            return Err(DrawProblem::NonFiniteValue { series: s, index });
        }
    }
    let values = || series.iter().flat_map(|s| s.values.iter().copied());
    let total = values().count();
    if total == 0 {
        return Err(DrawProblem::NoValues);
    }
    let min = values().fold(f64::INFINITY, f64::min);
    let max = values().fold(f64::NEG_INFINITY, f64::max);
    let y_axis = YAxis::new(min, max);
    // iterations 0..total each get an equal slot, the value at its middle
    let px = |x: f64| LEFT + (RIGHT - LEFT) * (x + 0.5) / total as f64;
    let py = |v: f64| BOTTOM - (BOTTOM - TOP) * y_axis.fraction(v);

    let mut svg = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH}\" height=\"{HEIGHT}\" \
         viewBox=\"0 0 {WIDTH} {HEIGHT}\" font-family=\"sans-serif\" font-size=\"12\">\n\
         <rect width=\"{WIDTH}\" height=\"{HEIGHT}\" fill=\"white\"/>\n\
         <text x=\"{:.1}\" y=\"24\" text-anchor=\"middle\" font-size=\"16\">{}</text>\n",
        WIDTH / 2.0,
        escape(title)
    );

    // grid and y ticks
    for (value, label) in y_axis.ticks() {
        let y = py(value);
        svg += &format!(
            "<line x1=\"{LEFT}\" y1=\"{y:.2}\" x2=\"{RIGHT}\" y2=\"{y:.2}\" stroke=\"#e4e4e4\"/>\n\
             <text x=\"{:.1}\" y=\"{:.2}\" text-anchor=\"end\">{label}</text>\n",
            LEFT - 6.0,
            y + 4.0
        );
    }
    // x ticks
    let last = (total - 1) as f64;
    let x_step = nice_step(last.max(1.0) / 8.0).max(1.0);
    for k in 0..=(last / x_step).floor() as usize {
        let iteration = k as f64 * x_step;
        let x = px(iteration);
        svg += &format!(
            "<line x1=\"{x:.2}\" y1=\"{BOTTOM}\" x2=\"{x:.2}\" y2=\"{:.1}\" stroke=\"black\"/>\n\
             <text x=\"{x:.2}\" y=\"{:.1}\" text-anchor=\"middle\">{iteration}</text>\n",
            BOTTOM + 5.0,
            BOTTOM + 18.0
        );
    }
    // axes and their labels
    let y_label = match y_axis {
        YAxis::Log { .. } => "objective (log scale)",
        YAxis::Linear { .. } => "objective",
    };
    svg += &format!(
        "<rect x=\"{LEFT}\" y=\"{TOP}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" \
         stroke=\"black\"/>\n\
         <text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">iteration</text>\n\
         <text transform=\"translate(20 {:.1}) rotate(-90)\" text-anchor=\"middle\">{y_label}</text>\n",
        RIGHT - LEFT,
        BOTTOM - TOP,
        (LEFT + RIGHT) / 2.0,
        BOTTOM + 40.0,
        (TOP + BOTTOM) / 2.0
    );

    // stages: separator, number (where it has room), curve; the legend names the numbers
    let mut offset = 0;
    let mut numbered = f64::NEG_INFINITY;
    for (s, stage) in series.iter().enumerate() {
        let colour = PALETTE[s % PALETTE.len()];
        let n = stage.values.len();
        if n == 0 {
            continue;
        }
        let start = px(offset as f64 - 0.5);
        if offset > 0 {
            svg += &format!(
                "<line x1=\"{start:.2}\" y1=\"{TOP}\" x2=\"{start:.2}\" y2=\"{BOTTOM}\" \
                 stroke=\"#777\" stroke-dasharray=\"4 3\"/>\n"
            );
        }
        if start - numbered >= STAGE_NUMBER_ROOM {
            numbered = start;
            svg += &format!(
                "<text x=\"{:.2}\" y=\"{:.1}\" fill=\"{colour}\" font-size=\"11\">{}</text>\n",
                start + 3.0,
                TOP - 6.0,
                s + 1
            );
        }
        let points: Vec<String> = stage
            .values
            .iter()
            .enumerate()
            .map(|(j, &v)| format!("{:.2},{:.2}", px((offset + j) as f64), py(v)))
            .collect();
        svg += &format!(
            "<polyline fill=\"none\" stroke=\"{colour}\" stroke-width=\"1.5\" points=\"{}\"/>\n",
            points.join(" ")
        );
        if n == 1 {
            let (x, y) = (px(offset as f64), py(stage.values[0]));
            svg += &format!("<circle cx=\"{x:.2}\" cy=\"{y:.2}\" r=\"2.5\" fill=\"{colour}\"/>\n");
        }
        offset += n;
    }

    // legend, top right inside the plot
    let longest = series
        .iter()
        .enumerate()
        .map(|(s, stage)| legend_entry(s, stage).chars().count())
        .max()
        .unwrap_or(0);
    let (legend_w, row) = (36.0 + 7.0 * longest as f64, 16.0);
    let (lx, ly) = (RIGHT - legend_w - 8.0, TOP + 8.0);
    svg += &format!(
        "<rect x=\"{lx:.1}\" y=\"{ly:.1}\" width=\"{legend_w:.1}\" height=\"{:.1}\" \
         fill=\"white\" fill-opacity=\"0.85\" stroke=\"#999\"/>\n",
        row * series.len() as f64 + 6.0
    );
    for (s, stage) in series.iter().enumerate() {
        let colour = PALETTE[s % PALETTE.len()];
        let y = ly + 3.0 + row * (s as f64 + 0.5);
        svg += &format!(
            "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{colour}\" \
             stroke-width=\"2\"/>\n\
             <text x=\"{:.1}\" y=\"{:.1}\">{}</text>\n",
            lx + 6.0,
            lx + 26.0,
            lx + 30.0,
            y + 4.0,
            escape(&legend_entry(s, stage))
        );
    }
    svg += "</svg>\n";
    Ok(svg)
}

/// `2  label`: the stage's number over the plot, and its label.
fn legend_entry(s: usize, stage: &Series) -> String {
    format!("{}  {}", s + 1, stage.label)
}

/// The y axis: a value range mapped to `[0, 1]`.
#[derive(Debug, Clone, Copy, PartialEq)]
enum YAxis {
    /// `lo..hi`, both multiples of `step`.
    Linear { lo: f64, hi: f64, step: f64 },
    /// `10^lo..10^hi`, ticks every `step` decades.
    Log { lo: i32, hi: i32, step: i32 },
}

impl YAxis {
    /// The axis for finite values in `[min, max]`.
    fn new(min: f64, max: f64) -> Self {
        if min > 0.0 && max > LOG_RATIO * min {
            let lo = min.log10().floor() as i32;
            let hi = (max.log10().ceil() as i32).max(lo + 1);
            let step = (hi - lo + 7) / 8;
            return YAxis::Log { lo, hi, step };
        }
        let pad = if max > min {
            0.0
        } else if min == 0.0 {
            1.0
        } else {
            0.1 * min.abs()
        };
        let (min, max) = (min - pad, max + pad);
        let step = nice_step((max - min) / 5.0);
        YAxis::Linear {
            lo: (min / step).floor() * step,
            hi: (max / step).ceil() * step,
            step,
        }
    }

    /// Position of `v` along the axis, 0 at the bottom and 1 at the top.
    fn fraction(&self, v: f64) -> f64 {
        match *self {
            YAxis::Linear { lo, hi, .. } => (v - lo) / (hi - lo),
            YAxis::Log { lo, hi, .. } => (v.log10() - f64::from(lo)) / f64::from(hi - lo),
        }
    }

    /// Tick values with their labels, bottom to top.
    fn ticks(&self) -> Vec<(f64, String)> {
        match *self {
            YAxis::Linear { lo, hi, step } => {
                let first = (lo / step).round() as i64;
                let last = (hi / step).round() as i64;
                let magnitude = lo.abs().max(hi.abs());
                (first..=last)
                    .map(|k| {
                        let v = k as f64 * step;
                        (v, linear_label(v, step, magnitude))
                    })
                    .collect()
            }
            YAxis::Log { lo, hi, step } => (lo..=hi)
                .step_by(step as usize)
                .map(|e| (10f64.powi(e), decade_label(e)))
                .collect(),
        }
    }
}

/// The smallest of `1, 2, 5 × 10^k` that is at least `raw` (positive and finite).
fn nice_step(raw: f64) -> f64 {
    let decade = 10f64.powf(raw.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * decade)
        .find(|&s| s >= raw * (1.0 - 1e-9))
        .unwrap_or(10.0 * decade)
}

/// A linear tick label with as many digits as the tick spacing needs; exponent notation for
/// very large or very small magnitudes.
fn linear_label(v: f64, step: f64, magnitude: f64) -> String {
    let step_exp = step.log10().floor() as i32;
    if v == 0.0 {
        "0".to_owned()
    } else if magnitude >= 1e6 || step_exp < -4 {
        let digits = (magnitude.log10().floor() as i32 - step_exp).clamp(0, 6) as usize;
        format!("{v:.digits$e}")
    } else {
        let digits = (-step_exp).max(0) as usize;
        format!("{v:.digits$}")
    }
}

/// `10^e` written out for small `|e|`, as `1e{e}` otherwise.
fn decade_label(e: i32) -> String {
    match e {
        0..=4 => format!("1{}", "0".repeat(e as usize)),
        -3..=-1 => format!("0.{}1", "0".repeat((-e - 1) as usize)),
        _ => format!("1e{e}"),
    }
}

/// `text` as XML character data or attribute value: markup characters escaped, characters that
/// XML 1.0 forbids replaced by U+FFFD.
fn escape(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(c),
            c if c < ' ' || c == '\u{FFFE}' || c == '\u{FFFF}' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps() {
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(1.0), 1.0);
        assert_eq!(nice_step(1.3), 2.0);
        assert_eq!(nice_step(30.0), 50.0);
        assert!((nice_step(0.004) - 0.005).abs() < 1e-15);
    }

    #[test]
    fn axis_kind_follows_the_span() {
        assert!(matches!(YAxis::new(1.0, 99.0), YAxis::Linear { .. }));
        assert!(matches!(YAxis::new(-1.0, 1e6), YAxis::Linear { .. }));
        assert_eq!(
            YAxis::new(0.02, 300.0),
            YAxis::Log {
                lo: -2,
                hi: 3,
                step: 1
            }
        );
        let YAxis::Linear { lo, hi, .. } = YAxis::new(3.0, 3.0) else {
            panic!("constant values get a linear axis");
        };
        assert!(lo < 3.0 && hi > 3.0);
    }

    #[test]
    fn labels() {
        assert_eq!(linear_label(0.25, 0.05, 1.0), "0.25");
        assert_eq!(linear_label(200.0, 50.0, 400.0), "200");
        assert_eq!(linear_label(2.5e6, 5e5, 3e6), "2.5e6");
        assert_eq!(decade_label(-2), "0.01");
        assert_eq!(decade_label(3), "1000");
        assert_eq!(decade_label(-7), "1e-7");
        assert_eq!(
            escape("a<b & \"c\" 'd'\u{1}"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;\u{FFFD}"
        );
    }
}
