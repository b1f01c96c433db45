//! The pictures of a retrieval run, as 8-bit RGB PNGs (drawn on a [`Canvas`]):
//! the nearest-neighbour confusion matrix and the 2-D classical MDS embedding coloured by class.

use std::path::Path;

use crate::error::Error;
use crate::render::canvas::Canvas;
use crate::retrieval::scores::Scores;

/// Side of a confusion cell and radius of an MDS point, in pixels.
const CELL: usize = 28;
const POINT_RADIUS: i64 = 4;
/// The MDS plot area, in pixels.
const PLOT: usize = 480;
const BLACK: [u8; 3] = [0, 0, 0];
const WHITE: [u8; 3] = [255, 255, 255];

/// A distinct colour for class `k` of `n` (hues evenly spread, alternating two lightnesses).
fn class_colour(k: usize, n: usize) -> [u8; 3] {
    let hue = 6.0 * k as f64 / n.max(1) as f64;
    let value = if k.is_multiple_of(2) { 0.85 } else { 0.6 };
    let x = 1.0 - (hue % 2.0 - 1.0).abs();
    let (r, g, b) = match hue as usize {
        0 => (1.0, x, 0.0),
        1 => (x, 1.0, 0.0),
        2 => (0.0, 1.0, x),
        3 => (0.0, x, 1.0),
        4 => (x, 0.0, 1.0),
        _ => (1.0, 0.0, x),
    };
    [r, g, b].map(|c| (255.0 * value * c) as u8)
}

/// Width in pixels of the longest of `labels` (8 per character).
fn text_width<'a>(labels: impl Iterator<Item = &'a String>) -> i64 {
    8 * labels.map(|l| l.chars().count()).max().unwrap_or(0) as i64
}

/// The nearest-neighbour confusion matrix: row `a` (true class, named on the left with its
/// index) and column `b` (nearest neighbour's class, indexed on top) hold the count, shaded by
/// its share of the row.
pub fn confusion_png(scores: &Scores, path: &Path) -> Result<(), Error> {
    let n = scores.classes.len();
    let names: Vec<String> = scores
        .classes
        .iter()
        .enumerate()
        .map(|(k, c)| format!("{k} {c}"))
        .collect();
    let (left, top) = (text_width(names.iter()) + 12, 40);
    let cell = CELL as i64;
    let mut canvas = Canvas::new(
        (left + n as i64 * cell + 8) as usize,
        (top + n as i64 * cell + 24) as usize,
    );
    canvas.text(left, 4, "nearest neighbour ->", BLACK);
    for (a, row) in scores.confusion.iter().enumerate() {
        let y = top + a as i64 * cell;
        canvas.text(4, y + cell / 2 - 4, &names[a], BLACK);
        canvas.text(
            left + a as i64 * cell + cell / 2 - 8,
            top - 14,
            &a.to_string(),
            BLACK,
        );
        let total = row.iter().sum::<usize>().max(1) as f64;
        for (b, &count) in row.iter().enumerate() {
            let x = left + b as i64 * cell;
            let share = count as f64 / total;
            let shade = [
                255.0 - 225.0 * share,
                255.0 - 170.0 * share,
                255.0 - 40.0 * share,
            ]
            .map(|c| c as u8);
            canvas.rect(x, y, cell, cell, shade);
            canvas.outline(x, y, cell + 1, cell + 1, [160; 3]);
            if count > 0 {
                let text = count.to_string();
                let ink = if share > 0.5 { WHITE } else { BLACK };
                let w = 8 * text.len() as i64;
                canvas.text(x + (cell - w) / 2, y + cell / 2 - 4, &text, ink);
            }
        }
    }
    canvas.text(4, top + n as i64 * cell + 8, "rows: true class", BLACK);
    canvas.write(path)
}

/// The 2-D embedding `points` (one per item, `class[i]` its class index into `scores.classes`)
/// as coloured discs in a framed square at one scale on both axes, with a legend.
pub fn mds_png(
    points: &[Vec<f64>],
    class: &[usize],
    scores: &Scores,
    path: &Path,
) -> Result<(), Error> {
    let coordinate = |p: &Vec<f64>, k: usize| p.get(k).copied().unwrap_or(0.0);
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points {
        for k in 0..2 {
            lo[k] = lo[k].min(coordinate(p, k));
            hi[k] = hi[k].max(coordinate(p, k));
        }
    }
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(f64::MIN_POSITIVE);
    let mid = [0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])];
    let (margin, plot) = (16i64, PLOT as i64);
    let title = "classical MDS".to_string();
    let legend = text_width(scores.classes.iter().chain([&title])) + 40;
    let n = scores.classes.len();
    let height = (plot + 2 * margin).max(24 + 14 * n as i64);
    let mut canvas = Canvas::new((plot + 2 * margin + legend) as usize, height as usize);
    canvas.outline(margin, margin, plot, plot, BLACK);
    let inner = 0.9 * plot as f64;
    for (p, &c) in points.iter().zip(class) {
        let to_pixel = |k: usize| ((coordinate(p, k) - mid[k]) / span * inner) as i64;
        let (x, y) = (
            margin + plot / 2 + to_pixel(0),
            margin + plot / 2 - to_pixel(1),
        );
        canvas.disc(x, y, POINT_RADIUS, class_colour(c, n));
    }
    let x = plot + 2 * margin + 8;
    canvas.text(x, margin, &title, BLACK);
    for (k, name) in scores.classes.iter().enumerate() {
        let y = margin + 20 + 14 * k as i64;
        canvas.rect(x, y, 10, 10, class_colour(k, n));
        canvas.text(x + 16, y + 1, name, BLACK);
    }
    canvas.write(path)
}
