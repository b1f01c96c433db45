//! Rendering paths to PNG: layout, framing, shading of front and back faces, errors. Every
//! picture is written to a file and decoded back.

use std::fs::File;
use std::io::BufReader;
use std::path::Path;

use elastica::mesh::generators::icosphere;
use elastica::mesh::{BoundingBox, Mesh};
use elastica::render::{
    DrawProblem, RenderOptions, RgbImage, Shading, render_path, render_path_png,
};
use elastica::{Defect, Error};

/// A decoded RGB picture.
struct Picture {
    width: u32,
    height: u32,
    rgb: Vec<u8>,
}

impl Picture {
    fn read(path: &Path) -> Picture {
        let decoder = png::Decoder::new(BufReader::new(File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut rgb = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut rgb).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        assert_eq!(info.bit_depth, png::BitDepth::Eight);
        rgb.truncate(info.buffer_size());
        Picture {
            width: info.width,
            height: info.height,
            rgb,
        }
    }

    fn at(&self, x: u32, y: u32) -> [u8; 3] {
        let i = 3 * (y * self.width + x) as usize;
        [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
    }

    /// Pixels of the columns `x0..x1` that differ from `background`.
    fn shaded(&self, x0: u32, x1: u32, background: [u8; 3]) -> Vec<(u32, u32, [u8; 3])> {
        (0..self.height)
            .flat_map(|y| (x0..x1).map(move |x| (x, y)))
            .map(|(x, y)| (x, y, self.at(x, y)))
            .filter(|&(_, _, c)| c != background)
            .collect()
    }
}

fn shifted(mesh: &Mesh, by: [f64; 3]) -> Mesh {
    Mesh {
        vertices: mesh
            .vertices
            .iter()
            .map(|p| [p[0] + by[0], p[1] + by[1], p[2] + by[2]])
            .collect(),
        faces: mesh.faces.clone(),
    }
}

/// Small panels, camera straight from the front (screen x = world x, screen up = world z).
fn front_options() -> RenderOptions {
    RenderOptions {
        panel_width: 120,
        panel_height: 160,
        gap: 4,
        elevation_deg: 0.0,
        ..RenderOptions::default()
    }
}

#[test]
fn two_spheres_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("spheres.png");
    let sphere = icosphere(3, 1.0);
    let shift = [1.5, 0.0, 0.5];
    let frames = [sphere.clone(), shifted(&sphere, shift)];
    let opts = front_options();
    render_path_png(&frames, &path, &opts).unwrap();

    let picture = Picture::read(&path);
    let (w, h) = (opts.panel_width, opts.panel_height);
    assert_eq!((picture.width, picture.height), (2 * w + opts.gap, h));

    // the border is background
    let border: Vec<_> = (0..picture.width)
        .flat_map(|x| [(x, 0), (x, h - 1)])
        .chain((0..h).flat_map(|y| [(0, y), (picture.width - 1, y)]))
        .collect();
    let background = border
        .iter()
        .filter(|&&(x, y)| picture.at(x, y) == opts.background)
        .count();
    assert!(background as f64 > 0.99 * border.len() as f64);
    // the gap has its own colour
    assert_eq!(picture.at(w + opts.gap / 2, h / 2), opts.gap_colour);

    // where the spheres should be: the union box of both, in the front view, fitted with a 5 %
    // margin on each side
    let union = BoundingBox::of(&[frames[0].vertices.clone(), frames[1].vertices.clone()].concat());
    let (ex, ez) = (union.extent()[0], union.extent()[2]);
    let scale = (0.9 * f64::from(w) / ex).min(0.9 * f64::from(h) / ez);
    let centre = union.centre();
    let to_pixel = |p: [f64; 3]| {
        (
            f64::from(w) / 2.0 + scale * (p[0] - centre[0]),
            f64::from(h) / 2.0 - scale * (p[2] - centre[2]),
        )
    };
    for (k, origin) in [[0.0; 3], shift].into_iter().enumerate() {
        let x0 = k as u32 * (w + opts.gap);
        let shaded = picture.shaded(x0, x0 + w, opts.background);
        // a disc of radius ≈ scale (the icosphere is inscribed in the unit sphere)
        let disc = std::f64::consts::PI * scale * scale;
        let n = shaded.len() as f64;
        assert!(
            n > 0.9 * disc && n < 1.02 * disc,
            "panel {k}: {n} pixels, disc {disc}"
        );
        let mean_x = shaded
            .iter()
            .map(|s| f64::from(s.0 - x0) + 0.5)
            .sum::<f64>()
            / n;
        let mean_y = shaded.iter().map(|s| f64::from(s.1) + 0.5).sum::<f64>() / n;
        let (ex, ey) = to_pixel(origin);
        assert!(
            (mean_x - ex).abs() < 1.0 && (mean_y - ey).abs() < 1.0,
            "panel {k}"
        );
        // outward faces are seen from the front: front colour (bluish), lit brightest at the
        // centre under the headlight
        assert!(shaded.iter().all(|s| s.2[2] > s.2[0]), "panel {k}");
        let centre_colour = picture.at(x0 + ex as u32, ey as u32);
        assert!(shaded.iter().all(|s| s.2[2] <= centre_colour[2] + 1));
    }
}

#[test]
fn inside_out_mesh_shows_the_back_colour() {
    let dir = tempfile::tempdir().unwrap();
    let sphere = icosphere(2, 1.0);
    let flipped = Mesh {
        vertices: sphere.vertices.clone(),
        faces: sphere.faces.iter().map(|&[i, j, k]| [i, k, j]).collect(),
    };
    for shading in [Shading::Flat, Shading::Gouraud] {
        let opts = RenderOptions {
            shading,
            ..front_options()
        };
        for (mesh, back) in [(&sphere, false), (&flipped, true)] {
            let path = dir.path().join("sphere.png");
            render_path_png(&[mesh], &path, &opts).unwrap();
            let picture = Picture::read(&path);
            let shaded = picture.shaded(0, picture.width, opts.background);
            assert!(shaded.len() > 5000, "{shading:?}: {} pixels", shaded.len());
            let reddish = shaded.iter().filter(|s| s.2[0] > s.2[2]).count();
            let expected = if back { shaded.len() } else { 0 };
            assert_eq!(reddish, expected, "{shading:?}, inside out: {back}");
        }
    }
}

#[test]
fn long_paths_are_subsampled() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("path.png");
    let sphere = icosphere(1, 1.0);
    let frames: Vec<Mesh> = (0..7)
        .map(|s| shifted(&sphere, [0.0, 0.0, 0.3 * s as f64]))
        .collect();
    let opts = RenderOptions {
        max_frames: Some(3),
        ..front_options()
    };
    render_path_png(&frames, &path, &opts).unwrap();
    let picture = Picture::read(&path);
    assert_eq!(picture.width, 3 * opts.panel_width + 2 * opts.gap);
    // frames 0, 3, 6 rise through the fixed camera: each panel's sphere is higher than the last
    let heights: Vec<f64> = (0..3)
        .map(|k| {
            let x0 = k * (opts.panel_width + opts.gap);
            let shaded = picture.shaded(x0, x0 + opts.panel_width, opts.background);
            shaded.iter().map(|s| f64::from(s.1)).sum::<f64>() / shaded.len() as f64
        })
        .collect();
    assert!(
        heights[0] > heights[1] + 10.0 && heights[1] > heights[2] + 10.0,
        "{heights:?}"
    );
}

fn draw_problem(frames: &[Mesh], opts: &RenderOptions) -> DrawProblem {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("never.png");
    match render_path_png(frames, &path, opts) {
        Err(Error::Draw { path: p, problem }) => {
            assert_eq!(p, path);
            assert!(!path.exists(), "nothing is written on error");
            problem
        }
        other => panic!("expected a draw error, got {other:?}"),
    }
}

#[test]
fn bad_input_is_a_typed_error() {
    let opts = front_options();
    assert_eq!(draw_problem(&[], &opts), DrawProblem::NoFrames);

    let sphere = icosphere(1, 1.0);
    let mut nan = sphere.clone();
    nan.vertices[5][1] = f64::NAN;
    assert_eq!(
        draw_problem(&[sphere.clone(), nan], &opts),
        DrawProblem::Frame {
            frame: 1,
            defect: Defect::NonFiniteVertex { vertex: 5 }
        }
    );

    let mut out_of_range = sphere.clone();
    out_of_range.faces[0][2] = 10_000;
    assert!(matches!(
        draw_problem(&[out_of_range], &opts),
        DrawProblem::Frame {
            frame: 0,
            defect: Defect::IndexOutOfRange { .. }
        }
    ));

    let point = Mesh {
        vertices: vec![[1.0, 2.0, 3.0]; 3],
        faces: vec![[0, 1, 2]],
    };
    assert_eq!(draw_problem(&[point], &opts), DrawProblem::Degenerate);

    let huge = Mesh {
        vertices: vec![[-1e308, 0.0, 0.0], [1e308, 0.0, 0.0], [0.0, 0.0, 1.0]],
        faces: vec![[0, 1, 2]],
    };
    assert_eq!(draw_problem(&[huge], &opts), DrawProblem::Degenerate);

    for bad in [
        RenderOptions {
            panel_width: 0,
            ..front_options()
        },
        RenderOptions {
            elevation_deg: f64::NAN,
            ..front_options()
        },
        RenderOptions {
            max_frames: Some(0),
            ..front_options()
        },
    ] {
        assert!(matches!(
            draw_problem(std::slice::from_ref(&sphere), &bad),
            DrawProblem::BadOption { .. }
        ));
    }
}

/// Captions sit at the top left of their panels (issue 13, item 8): the caption area holds
/// dark text pixels only where a label was given, the rest of the picture is unchanged, and a
/// label list of the wrong length is refused.
#[test]
fn panels_carry_their_captions() {
    let sphere = icosphere(2, 1.0);
    let frames = [sphere.clone(), shifted(&sphere, [0.5, 0.0, 0.0]), sphere];
    let plain = front_options();
    let labelled = RenderOptions {
        labels: vec!["source".into(), "t = 0.50".into(), "target".into()],
        ..front_options()
    };
    let (a, b) = (
        render_path(&frames, &plain).unwrap(),
        render_path(&frames, &labelled).unwrap(),
    );
    assert_eq!((a.width, a.height), (b.width, b.height));
    let stride = (plain.panel_width + plain.gap) as usize;
    let dark = |image: &RgbImage, panel: usize| {
        (4..18)
            .flat_map(|y| (4..80).map(move |x| (x + panel * stride, y)))
            .filter(|&(x, y)| {
                let k = 3 * (y * image.width as usize + x);
                image.pixels[k..k + 3].iter().all(|&c| c < 80)
            })
            .count()
    };
    for panel in 0..3 {
        assert_eq!(dark(&a, panel), 0, "no caption without labels");
        assert!(dark(&b, panel) > 20, "panel {panel} has its caption");
    }
    let below = 3 * 20 * a.width as usize;
    assert_eq!(
        a.pixels[below..],
        b.pixels[below..],
        "only the caption rows change"
    );
    let wrong = RenderOptions {
        labels: vec!["one".into()],
        ..front_options()
    };
    assert!(matches!(
        render_path(&frames, &wrong),
        Err(DrawProblem::BadOption {
            option: "labels",
            ..
        })
    ));
}
