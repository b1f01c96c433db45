//! Pictures of results: the frames of a path rendered side by side into a PNG, and objective
//! histories plotted into an SVG ([`plot`]).
//!
//! Rendering is a small software rasteriser: one fixed orthographic camera fitted to all frames,
//! Lambert shading under a headlight with back faces in their own colour, and exact
//! edge-function scan conversion with a depth buffer. Frames are drawn in parallel, one panel
//! each, left to right in path order.
//!
//! # Conventions
//!
//! * **World.** Bodies have `+z` up and face `−y`.
//! * **Camera.** Orthographic, given by an azimuth `φ` about `+z` (counter-clockwise seen from
//!   above) and an elevation `θ` above the `xy`-plane. At `φ = θ = 0` it sits on the `−y` side
//!   and looks toward `+y`, at the subject's front. Screen right is `r = (cos φ, sin φ, 0)`, the
//!   direction toward the viewer `c = (sin φ cos θ, −cos φ cos θ, sin θ)` (positive `θ` looks
//!   down from above), screen up `u = c × r`. The view box is the bounding box of all frames'
//!   vertices in these axes, centred in every panel with a 5 % margin on each side, at one scale.
//! * **Light.** A headlight (from `c`) plus ambient light. A triangle `(i, j, k)` is seen from
//!   the front when its normal `(q_j − q_i) × (q_k − q_i)` points toward the viewer (its corners
//!   appear counter-clockwise); on a closed, outward-oriented surface only front faces are
//!   visible, so the back colour on screen shows an inward-oriented or open patch.
//! * **Pixels.** The origin is the top-left corner of the picture (and of each panel), `x` to
//!   the right, `y` down; pixel `(i, j)` covers `[i, i+1) × [j, j+1)` and is sampled at its
//!   centre. Triangles are filled by the top-left rule, so neighbours meet without cracks.

mod camera;
pub mod canvas;
pub mod plot;
mod raster;
mod shade;

use std::borrow::Borrow;
use std::path::Path;

use rayon::prelude::*;

use crate::error::Error;
use crate::mesh::Mesh;
use camera::Projection;
use canvas::Canvas;
use raster::{MAX_SIDE, Panel};

pub use plot::{Series, energy_svg, energy_svg_text};

pub use crate::error::DrawProblem;

/// How triangles are lit.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Shading {
    /// One intensity per triangle, from its face normal.
    Flat,
    /// Intensities at the vertices, from area-weighted vertex normals, interpolated linearly.
    #[default]
    Gouraud,
}

/// Camera, layout and style of [`render_path`]. Angles are in degrees (see the
/// [camera convention](self#conventions); the default looks at the front of a `+z`-up body
/// facing `−y`, from slightly above); sizes are in pixels; colours are 8-bit sRGB.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// Width of one frame's panel, in `1..=16384`.
    pub panel_width: u32,
    /// Height of one frame's panel (and of the picture), in `1..=16384`.
    pub panel_height: u32,
    /// Pixels between neighbouring panels, filled with `gap_colour`.
    pub gap: u32,
    /// Rotation of the camera about `+z`, counter-clockwise seen from above; 0 looks from `−y`.
    pub azimuth_deg: f64,
    /// Height of the camera above the `xy`-plane, in `[-90, 90]`; positive looks down.
    pub elevation_deg: f64,
    /// At most this many frames (≥ 1), chosen evenly and always with the first and the last;
    /// `None` renders every frame. The camera is fitted to all frames either way.
    pub max_frames: Option<usize>,
    pub shading: Shading,
    /// Share of the light that does not depend on the normal, in `[0, 1]`.
    pub ambient: f64,
    pub background: [u8; 3],
    pub gap_colour: [u8; 3],
    /// Colour of triangles seen from their front (normal toward the viewer).
    pub front_colour: [u8; 3],
    /// Colour of triangles seen from behind.
    pub back_colour: [u8; 3],
    /// A caption per frame (e.g. `source`, `t = 0.50`, `target`), drawn at the top left of its
    /// panel; empty: none.
    pub labels: Vec<String>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            panel_width: 320,
            panel_height: 480,
            gap: 4,
            azimuth_deg: 0.0,
            elevation_deg: 10.0,
            max_frames: Some(12),
            shading: Shading::Gouraud,
            ambient: 0.25,
            background: [250, 250, 250],
            gap_colour: [200, 200, 200],
            front_colour: [175, 195, 225],
            back_colour: [225, 95, 70],
            labels: Vec::new(),
        }
    }
}

impl RenderOptions {
    fn check(&self) -> Result<(), DrawProblem> {
        let bad = |option, reason| Err(DrawProblem::BadOption { option, reason });
        let side = 1..=MAX_SIDE;
        if !side.contains(&self.panel_width) {
            return bad("panel_width", "must be in 1..=16384");
        }
        if !side.contains(&self.panel_height) {
            return bad("panel_height", "must be in 1..=16384");
        }
        if !self.azimuth_deg.is_finite() {
            return bad("azimuth_deg", "must be finite");
        }
        if !(-90.0..=90.0).contains(&self.elevation_deg) {
            return bad("elevation_deg", "must be in [-90, 90]");
        }
        if self.max_frames == Some(0) {
            return bad("max_frames", "must be at least 1");
        }
        if !(0.0..=1.0).contains(&self.ambient) {
            return bad("ambient", "must be in [0, 1]");
        }
        Ok(())
    }
}

/// An 8-bit RGB image, row-major from the top row, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<u8>,
}

/// Largest picture width; the PNG format allows `2³¹ − 1`.
const MAX_WIDTH: u64 = (1 << 31) - 1;

/// Renders `frames` side by side, left to right, one `panel_width × panel_height` panel each,
/// `gap` pixels apart, through one camera fitted to all frames (so sizes and motion are
/// comparable). With [`RenderOptions::max_frames`], only an even subsample is drawn.
///
/// The result is `n · panel_width + (n − 1) · gap` pixels wide for `n` drawn frames. Every frame
/// must be a valid mesh ([`Mesh::validate`]); frames need not share connectivity.
pub fn render_path<M: Borrow<Mesh> + Sync>(
    frames: &[M],
    options: &RenderOptions,
) -> Result<RgbImage, DrawProblem> {
    options.check()?;
    if frames.is_empty() {
        return Err(DrawProblem::NoFrames);
    }
    if !options.labels.is_empty() && options.labels.len() != frames.len() {
        return Err(DrawProblem::BadOption {
            option: "labels",
            reason: "give one label per frame, or none",
        });
    }
    for (frame, mesh) in frames.iter().enumerate() {
        mesh.borrow()
            .validate()
            .map_err(|defect| DrawProblem::Frame { frame, defect })?;
    }
    let (w, h) = (options.panel_width, options.panel_height);
    let projection = Projection::fit(
        frames.iter().map(Borrow::borrow),
        options.azimuth_deg,
        options.elevation_deg,
        w,
        h,
    )
    .ok_or(DrawProblem::Degenerate)?;

    let shown = subsample(frames.len(), options.max_frames);
    let n = shown.len() as u64;
    let width = n * u64::from(w) + (n - 1) * u64::from(options.gap);
    if width > MAX_WIDTH {
        return Err(DrawProblem::BadOption {
            option: "panel_width",
            reason: "the picture would be wider than PNG allows; show fewer or smaller panels",
        });
    }
    let panels: Vec<Panel> = shown
        .par_iter()
        .map(|&s| {
            let mut panel = Panel::new(w, h, options.background);
            shade::draw_mesh(&mut panel, frames[s].borrow(), &projection, options);
            panel
        })
        .collect();

    let width = width as usize;
    let mut pixels = options.gap_colour.repeat(width * h as usize);
    let row = 3 * w as usize;
    let stride = 3 * (w + options.gap) as usize;
    for (k, panel) in panels.iter().enumerate() {
        for (y, source) in panel.rgb.chunks_exact(row).enumerate() {
            let start = 3 * width * y + k * stride;
            pixels[start..start + row].copy_from_slice(source);
        }
    }
    let image = RgbImage {
        width: width as u32,
        height: h,
        pixels,
    };
    if options.labels.is_empty() {
        return Ok(image);
    }
    let mut canvas = Canvas::on(image);
    for (k, &s) in shown.iter().enumerate() {
        let (x, label) = ((k * stride / 3) as i64, &options.labels[s]);
        let chars = label.chars().count() as i64;
        canvas.rect(x + 4, 4, 8 * chars + 6, 14, options.background);
        canvas.text(x + 7, 7, label, LABEL_COLOUR);
    }
    Ok(canvas.into_image())
}

/// Colour of the panels' captions.
const LABEL_COLOUR: [u8; 3] = [40, 40, 40];

/// [`render_path`], written to `path` as an 8-bit RGB PNG.
pub fn render_path_png<M: Borrow<Mesh> + Sync>(
    frames: &[M],
    path: &Path,
    options: &RenderOptions,
) -> Result<(), Error> {
    let image = render_path(frames, options).map_err(|problem| Error::Draw {
        path: path.to_path_buf(),
        problem,
    })?;
    write_png(&image, path)
}

/// Writes `image` to `path` as an 8-bit RGB PNG.
pub fn write_png(image: &RgbImage, path: &Path) -> Result<(), Error> {
    let mut bytes = Vec::new();
    let mut encoder = png::Encoder::new(&mut bytes, image.width, image.height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder
        .write_header()
        .and_then(|mut writer| {
            writer.write_image_data(&image.pixels)?;
            writer.finish()
        })
        .map_err(|e| Error::Draw {
            path: path.to_path_buf(),
            problem: DrawProblem::Encoder(e.to_string()),
        })?;
    std::fs::write(path, bytes).map_err(|e| Error::io(path, e))
}

/// Indices of at most `max` of `n ≥ 1` frames, evenly spread, first and last included.
fn subsample(n: usize, max: Option<usize>) -> Vec<usize> {
    match max {
        Some(m) if m < n => {
            if m == 1 {
                return vec![0];
            }
            // round(k (n − 1) / (m − 1)); the step exceeds 1, so the indices are distinct
            (0..m)
                .map(|k| (k * (n - 1) + (m - 1) / 2) / (m - 1))
                .collect()
        }
        _ => (0..n).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::subsample;

    #[test]
    fn subsample_is_even_and_keeps_the_ends() {
        assert_eq!(subsample(5, None), vec![0, 1, 2, 3, 4]);
        assert_eq!(subsample(5, Some(9)), vec![0, 1, 2, 3, 4]);
        assert_eq!(subsample(5, Some(1)), vec![0]);
        assert_eq!(subsample(11, Some(3)), vec![0, 5, 10]);
        assert_eq!(subsample(10, Some(4)), vec![0, 3, 6, 9]);
        let s = subsample(100, Some(7));
        assert_eq!((s[0], s[6]), (0, 99));
        assert!(s.windows(2).all(|w| w[1] > w[0]));
    }
}
