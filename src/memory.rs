//! The peak memory of a run, estimated before it starts, and the ceiling it must stay under.
//!
//! An [`Estimate`] adds up the parts that grow with the configuration: the paths of frames the
//! solvers differentiate (tape, solver memory, metric preconditioner: `PER_FACE_FRAME` bytes
//! per face of every frame), the varifold targets (`PER_TARGET_FACE` per face), and the
//! `path.png` picture (`PER_PIXEL` per pixel), on top of `BASE`. The constants are upper fits
//! to peak resident sizes (`/usr/bin/time -f %M`, release build) on the Anny bodies:
//! geodesics of 10, 20 and 40 frames of 2,454 faces peak at 64, 109 and 203 MB (1.9 kB per
//! face-frame at the margin), 10 frames of 26,692 faces at 815 MB (2.8 kB), and a 5-frame
//! match onto an 11,369-face scan at 175 MB; the estimates (with the default picture) are 158,
//! 233, 384, 902 and 213 MB: 1.1 to 2.5 times the peaks, never below.

use std::fmt;

use crate::error::Error;

/// Bytes of a run before any frame: the program, the thread pool, the inputs.
const BASE: f64 = 64.0 * MIB;
/// Bytes per face of every frame of a path being solved.
const PER_FACE_FRAME: f64 = 3.0 * KIB;
/// Bytes per face of a varifold target (its face data and the truncation's cells).
const PER_TARGET_FACE: f64 = 8.0 * KIB;
/// Bytes per pixel of `path.png`: colour, depth and the encoder's rows.
const PER_PIXEL: f64 = 16.0;

const KIB: f64 = 1024.0;
const MIB: f64 = 1024.0 * KIB;
const GB: f64 = 1e9;

/// What a run will hold at its peak, and what for (named in the refusal).
#[derive(Clone, Debug)]
pub struct Estimate {
    bytes: f64,
    parts: Vec<String>,
}

impl Default for Estimate {
    fn default() -> Self {
        Estimate {
            bytes: BASE,
            parts: Vec::new(),
        }
    }
}

impl Estimate {
    /// `paths` paths of `frames` frames of a mesh with `faces` faces, solved at once.
    pub fn paths(self, paths: usize, frames: usize, faces: usize) -> Self {
        let what = match paths {
            1 => format!("{frames} frames of {faces} faces"),
            _ => format!("{paths} paths of {frames} frames of {faces} faces"),
        };
        self.with(
            paths as f64 * frames as f64 * faces as f64 * PER_FACE_FRAME,
            what,
        )
    }

    /// A varifold target (a scan, or a sample of a mean) of `faces` faces.
    pub fn target(self, faces: usize) -> Self {
        self.with(
            faces as f64 * PER_TARGET_FACE,
            format!("a target of {faces} faces"),
        )
    }

    /// The `path.png` picture: `panels` panels of `width × height` pixels.
    pub fn picture(self, panels: usize, width: u32, height: u32) -> Self {
        let pixels = panels as f64 * f64::from(width) * f64::from(height);
        self.with(
            pixels * PER_PIXEL,
            format!("a picture of {panels} panels of {width}x{height} pixels"),
        )
    }

    fn with(mut self, bytes: f64, what: String) -> Self {
        self.bytes += bytes;
        self.parts.push(what);
        self
    }

    /// The estimated peak, bytes (saturates at `u64::MAX`).
    pub fn bytes(&self) -> u64 {
        self.bytes as u64
    }

    /// Refuses the run when the estimate exceeds `limit`.
    pub fn check(&self, limit: &Limit) -> Result<(), Error> {
        if self.bytes <= limit.bytes as f64 {
            return Ok(());
        }
        Err(Error::MemoryLimit {
            message: format!(
                "{self} needs about {} of memory, more than the limit of {} ({}); \
                 lower the frame counts or picture sizes, or raise the limit with \
                 --memory-limit GB",
                gigabytes(self.bytes),
                gigabytes(limit.bytes as f64),
                limit.origin
            ),
        })
    }
}

impl fmt::Display for Estimate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.parts.as_slice() {
            [] => write!(f, "the run"),
            parts => write!(f, "the run ({})", parts.join(", ")),
        }
    }
}

/// A ceiling on a run's memory and where it comes from.
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    pub bytes: u64,
    /// e.g. "--memory-limit" or "the available memory".
    pub origin: String,
}

impl Limit {
    /// `gb` gigabytes (10⁹ bytes) set by the user.
    pub fn given(gb: f64) -> Self {
        Limit {
            bytes: (gb * GB) as u64,
            origin: "--memory-limit".into(),
        }
    }

    /// The memory available now (`MemAvailable` of `/proc/meminfo`), or no limit where the
    /// system does not say.
    pub fn available() -> Self {
        let available = std::fs::read_to_string("/proc/meminfo")
            .ok()
            .as_deref()
            .and_then(mem_available);
        match available {
            Some(bytes) => Limit {
                bytes,
                origin: "the available memory".into(),
            },
            None => Limit {
                bytes: u64::MAX,
                origin: "none: the system does not report its available memory".into(),
            },
        }
    }
}

/// `MemAvailable` of a `/proc/meminfo` text, bytes.
fn mem_available(meminfo: &str) -> Option<u64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut tokens = line.split_whitespace().skip(1);
    let kib: u64 = tokens.next()?.parse().ok()?;
    (tokens.next() == Some("kB")).then(|| kib.saturating_mul(1024))
}

/// `bytes` as "1.23 GB" (or MB below a gigabyte).
fn gigabytes(bytes: f64) -> String {
    if bytes < GB {
        format!("{:.0} MB", bytes / 1e6)
    } else {
        format!("{:.3} GB", bytes / GB)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn meminfo_is_read_in_kibibytes() {
        let text = "MemTotal:       24000000 kB\nMemAvailable:   2000000 kB\n";
        assert_eq!(mem_available(text), Some(2_048_000_000));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
    }

    #[test]
    fn an_estimate_above_the_limit_names_its_parts() {
        let estimate = Estimate::default().paths(1, 100_000_000_000, 2454);
        assert!(estimate.bytes() > 10u64.pow(17));
        let message = estimate.check(&Limit::given(8.0)).unwrap_err().to_string();
        for part in [
            "100000000000 frames of 2454 faces",
            "8.000 GB",
            "--memory-limit",
        ] {
            assert!(message.contains(part), "{message}");
        }
        let small = Estimate::default().paths(1, 10, 2454).picture(10, 240, 360);
        assert!(small.check(&Limit::given(1.0)).is_ok());
    }
}
