//! A canvas for the pictures' 2-D parts: dots, lines, rectangles, discs and 8 × 8 bitmap text
//! (the `font8x8` font; ASCII, other characters show as `?`), clipped to the picture, in 8-bit
//! sRGB. Coordinates are pixels from the top-left corner.

use std::path::Path;

use crate::error::Error;
use crate::render::{RgbImage, write_png};

pub struct Canvas {
    width: i64,
    height: i64,
    pixels: Vec<u8>,
}

impl Canvas {
    /// A white `width × height` canvas.
    pub fn new(width: usize, height: usize) -> Self {
        Canvas {
            width: width as i64,
            height: height as i64,
            pixels: vec![255; 3 * width * height],
        }
    }

    /// Draws on `image`.
    pub fn on(image: RgbImage) -> Self {
        Canvas {
            width: i64::from(image.width),
            height: i64::from(image.height),
            pixels: image.pixels,
        }
    }

    pub fn set(&mut self, x: i64, y: i64, colour: [u8; 3]) {
        if (0..self.width).contains(&x) && (0..self.height).contains(&y) {
            let k = (3 * (y * self.width + x)) as usize;
            self.pixels[k..k + 3].copy_from_slice(&colour);
        }
    }

    /// A 2-pixel wide segment, sampled at unit steps along its longer axis.
    pub fn line(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), colour: [u8; 3]) {
        let steps = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as i64;
        for s in 0..=steps {
            let t = s as f64 / steps as f64;
            let (x, y) = (x0 + t * (x1 - x0), y0 + t * (y1 - y0));
            for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                self.set(x as i64 + dx, y as i64 + dy, colour);
            }
        }
    }

    pub fn rect(&mut self, x: i64, y: i64, w: i64, h: i64, colour: [u8; 3]) {
        for yy in y.max(0)..(y + h).min(self.height) {
            for xx in x.max(0)..(x + w).min(self.width) {
                self.set(xx, yy, colour);
            }
        }
    }

    /// The 1-pixel border of the rectangle.
    pub fn outline(&mut self, x: i64, y: i64, w: i64, h: i64, colour: [u8; 3]) {
        self.rect(x, y, w, 1, colour);
        self.rect(x, y + h - 1, w, 1, colour);
        self.rect(x, y, 1, h, colour);
        self.rect(x + w - 1, y, 1, h, colour);
    }

    pub fn disc(&mut self, cx: i64, cy: i64, r: i64, colour: [u8; 3]) {
        for dy in -r..=r {
            for dx in -r..=r {
                if dx * dx + dy * dy <= r * r {
                    self.set(cx + dx, cy + dy, colour);
                }
            }
        }
    }

    /// `text` with its top-left corner at `(x, y)`, 8 pixels per character.
    pub fn text(&mut self, x: i64, y: i64, text: &str, colour: [u8; 3]) {
        for (k, c) in text.chars().enumerate() {
            let code = if c.is_ascii() {
                c as usize
            } else {
                '?' as usize
            };
            for (row, bits) in font8x8::legacy::BASIC_LEGACY[code].iter().enumerate() {
                for col in 0..8 {
                    if bits >> col & 1 == 1 {
                        self.set(x + 8 * k as i64 + col, y + row as i64, colour);
                    }
                }
            }
        }
    }

    pub fn into_image(self) -> RgbImage {
        RgbImage {
            width: self.width as u32,
            height: self.height as u32,
            pixels: self.pixels,
        }
    }

    /// Writes the picture as an 8-bit RGB PNG.
    pub fn write(self, path: &Path) -> Result<(), Error> {
        write_png(&self.into_image(), path)
    }
}
