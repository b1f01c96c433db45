//! Error types of the crate.
//!
//! [`Defect`] says what is wrong with mesh data, wherever it came from; [`Error`] adds where it came
//! from (the file, and the line or element) and covers reading and writing files.

use std::fmt;
use std::path::PathBuf;

/// A defect of mesh data, independent of its origin. Element indices are 0-based.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum Defect {
    /// The mesh has no vertices or no faces.
    #[error("empty mesh ({n_vertices} vertices, {n_faces} faces)")]
    Empty { n_vertices: usize, n_faces: usize },
    /// A vertex coordinate is NaN or infinite.
    #[error("vertex {vertex} has a non-finite coordinate")]
    NonFiniteVertex { vertex: usize },
    /// A face refers to a vertex that does not exist.
    #[error("face {face} refers to vertex {index}, but there are {n_vertices} vertices")]
    IndexOutOfRange {
        face: usize,
        index: i64,
        n_vertices: usize,
    },
    /// A face uses the same vertex twice.
    #[error("face {face} uses vertex {vertex} more than once")]
    RepeatedVertex { face: usize, vertex: u32 },
    /// A polygon has fewer than three vertices.
    #[error("face {face} has {count} vertices (at least 3 are needed)")]
    TooFewVertices { face: usize, count: usize },
    /// A frame of a sequence has another vertex count than the first frame.
    #[error("frame {frame} has {found} vertices, the first frame has {expected}")]
    FrameVertexCount {
        frame: usize,
        expected: usize,
        found: usize,
    },
    /// A frame of a sequence has another face list than the first frame; `face` is the first
    /// face that differs (equal to the shorter length when only the counts differ).
    #[error("frame {frame} differs from the first frame's connectivity at face {face}")]
    FrameFaces { frame: usize, face: usize },
    /// A sequence has no frames.
    #[error("sequence has no frames")]
    NoFrames,
    /// A face has (numerically) zero area where an energy needs its inverse metric.
    #[error("face {face} is degenerate (zero area)")]
    DegenerateFace { face: usize },
    /// A face whose coordinates are so large that its squared edge lengths overflow f64.
    #[error("face {face} has coordinates so large that its area overflows f64")]
    OverflowingFace { face: usize },
    /// A vertex that no face uses, where an energy needs every vertex's area.
    #[error("vertex {vertex} is used by no face (the H2 metric needs its area)")]
    UnreferencedVertex { vertex: usize },
}

/// A point of a path of frames: a frame, or the midpoint of the step from frame `s` to `s + 1`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PathPoint {
    Frame(usize),
    Midpoint(usize),
}

impl fmt::Display for PathPoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PathPoint::Frame(s) => write!(f, "frame {s}"),
            PathPoint::Midpoint(s) => write!(f, "midpoint of frames {s} and {}", s + 1),
        }
    }
}

/// Where in a file a problem was found: a 1-based line (text formats) or a 0-based element of a
/// binary body.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Location {
    Line(usize),
    Element { element: String, index: usize },
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Location::Line(line) => write!(f, "line {line}"),
            Location::Element { element, index } => write!(f, "{element} element {index}"),
        }
    }
}

/// Formats an optional line as `": line N"`, or nothing.
struct AtLine(Option<usize>);

impl fmt::Display for AtLine {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.0 {
            Some(line) => write!(f, ": line {line}"),
            None => Ok(()),
        }
    }
}

/// Every error of the crate. Each message starts with the file it concerns.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The file could not be read or written.
    #[error("{}: {source}", .path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The file name has no extension that names a known mesh format.
    #[error("{}: unknown mesh format (expected extension .ply or .obj)", .path.display())]
    UnknownExtension { path: PathBuf },
    /// A PLY file does not start with the line `ply`.
    #[error("{}: line 1: not a PLY file (first line is not \"ply\")", .path.display())]
    BadMagic { path: PathBuf },
    /// A PLY header line is malformed or the header has no `end_header`.
    #[error("{}: line {line}: bad PLY header: {message}", .path.display())]
    Header {
        path: PathBuf,
        line: usize,
        message: String,
    },
    /// The PLY `format` line names an unknown encoding.
    #[error(
        "{}: line {line}: unknown PLY format {format:?} (expected ascii, binary_little_endian or binary_big_endian)",
        .path.display()
    )]
    UnknownFormat {
        path: PathBuf,
        line: usize,
        format: String,
    },
    /// The file has no element of this name (`vertex` or `face`).
    #[error("{}: no {element:?} element", .path.display())]
    MissingElement {
        path: PathBuf,
        element: &'static str,
    },
    /// An element lacks a property the reader needs (`x`, `y`, `z`, `vertex_indices`).
    #[error("{}: line {line}: element {element:?} has no property {property:?}", .path.display())]
    MissingProperty {
        path: PathBuf,
        line: usize,
        element: String,
        property: &'static str,
    },
    /// The data ends (or a text line ends) before all declared values were read.
    #[error("{}: {at}: truncated data ({expected} expected)", .path.display())]
    Truncated {
        path: PathBuf,
        at: Location,
        expected: String,
    },
    /// A text token is not a valid value of its declared type.
    #[error("{}: line {line}: cannot read {token:?} as {expected}", .path.display())]
    BadValue {
        path: PathBuf,
        line: usize,
        token: String,
        expected: String,
    },
    /// A text line has more values than its element declares.
    #[error("{}: line {line}: {found} values, the {element} element has {expected}", .path.display())]
    ExtraValues {
        path: PathBuf,
        line: usize,
        element: String,
        expected: usize,
        found: usize,
    },
    /// The header declares another number of elements than the data holds; `line` is where the
    /// data ends early or where the extra lines start.
    #[error(
        "{}: line {line}: header declares {declared} {element} elements, the data has {found}",
        .path.display()
    )]
    CountMismatch {
        path: PathBuf,
        line: usize,
        element: String,
        declared: usize,
        found: usize,
    },
    /// The first line of an element reads as a line of the element before it: the header
    /// declares fewer of those than the data holds.
    #[error(
        "{}: line {line}: expected the first {element} element, found a line of {previous} values: \
         the header declares {declared} {previous} elements, the data has more",
        .path.display()
    )]
    CountTooSmall {
        path: PathBuf,
        line: usize,
        element: String,
        previous: String,
        declared: usize,
    },
    /// A list declares a negative length.
    #[error("{}: {at}: negative list length {length}", .path.display())]
    NegativeLength {
        path: PathBuf,
        at: Location,
        length: i64,
    },
    /// A binary body goes on after its last declared element.
    #[error("{}: {bytes} bytes of data after the last element (at byte {offset})", .path.display())]
    TrailingData {
        path: PathBuf,
        offset: usize,
        bytes: usize,
    },
    /// The file was read but its mesh is invalid; `line` is given for text formats.
    #[error("{}{}: {defect}", .path.display(), AtLine(*.line))]
    Invalid {
        path: PathBuf,
        line: Option<usize>,
        defect: Defect,
    },
    /// A sequence was given no files.
    #[error("a mesh sequence needs at least one file")]
    NoFiles,
    /// Mesh or path data given in memory (not read from a file) is invalid; `at` names the point
    /// of the path when it matters.
    #[error("{}{defect}", .at.map(|p| format!("{p}: ")).unwrap_or_default())]
    InvalidData {
        at: Option<PathPoint>,
        defect: Defect,
    },
    /// A parameter (coefficient, option) has an invalid value.
    #[error("invalid {name}: {message}")]
    BadParameter { name: String, message: String },
    /// A sparse linear system that could not be formed or factorised; `context` names it.
    #[error("{context}: {source}")]
    Sparse {
        context: String,
        #[source]
        source: solvers::sparse::SparseError,
    },
    /// JSON that could not be written or read; `context` names the file or the record.
    #[error("{context}: {source}")]
    Json {
        context: String,
        #[source]
        source: serde_json::Error,
    },
    /// A NumPy `.npy` file that is not a readable array of the expected shape and dtype.
    #[error("{}: {message}", .path.display())]
    Npy { path: PathBuf, message: String },
    /// Frames or series that cannot be drawn into the picture at `path`.
    #[error("{}: cannot draw: {problem}", .path.display())]
    Draw { path: PathBuf, problem: DrawProblem },
    /// A model folder file (or a model's input) that is missing, unreadable or inconsistent.
    #[error("{}: {message}", .path.display())]
    Model { path: PathBuf, message: String },
    /// A stage stopped by SIGINT ([`crate::problem::interrupt`]); its checkpoint (if the run
    /// keeps one) holds the last iterate.
    #[error(
        "interrupted in {stage:?} after {iterations} iterations{}",
        .checkpoint.as_ref().map(|p| format!("; the iterate is saved in {}", p.display())).unwrap_or_default()
    )]
    Interrupted {
        stage: String,
        iterations: usize,
        checkpoint: Option<PathBuf>,
    },
    /// A run whose estimated memory is above the ceiling ([`crate::memory`]); refused before
    /// it starts.
    #[error("{message}")]
    MemoryLimit { message: String },
}

impl Error {
    /// The [`Error::Sparse`] of the system `context`.
    pub fn sparse(context: &str) -> impl Fn(solvers::sparse::SparseError) -> Error + '_ {
        move |source| Error::Sparse {
            context: context.to_string(),
            source,
        }
    }
}

/// In-memory data with this defect (no point of a path named).
impl From<Defect> for Error {
    fn from(defect: Defect) -> Self {
        Error::InvalidData { at: None, defect }
    }
}

impl Error {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// `Err(BadParameter)` for the configuration key `section.name`.
    pub(crate) fn bad_key<T>(section: &str, name: &str, message: String) -> Result<T, Error> {
        Err(Error::BadParameter {
            name: format!("{section}.{name}"),
            message,
        })
    }
}

/// Why frames or series cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DrawProblem {
    /// The frame list is empty.
    #[error("no frames to render")]
    NoFrames,
    /// A frame is not a valid mesh (empty, non-finite coordinates, bad face indices).
    #[error("frame {frame}: {defect}")]
    Frame { frame: usize, defect: Defect },
    /// All frames together have no extent in the view plane (every vertex projects to one
    /// point), or their coordinates are too large to project.
    #[error("the frames project to a single point or overflow; there is nothing to frame")]
    Degenerate,
    /// A rendering option is out of range.
    #[error("option {option}: {reason}")]
    BadOption {
        option: &'static str,
        reason: &'static str,
    },
    /// The series list holds no values at all.
    #[error("no values to plot")]
    NoValues,
    /// A plotted value is NaN or infinite.
    #[error("series {series}, value {index} is not finite")]
    NonFiniteValue { series: usize, index: usize },
    /// The PNG encoder refused the image (wrong buffer size, limits exceeded).
    #[error("PNG encoder: {0}")]
    Encoder(String),
}

/// Parses the name (clap and serde spelling) of a fieldless parameter enum such as
/// [`crate::energy::Discretization`]; the error names `key` and the accepted names, e.g.
/// `invalid discretization: "x" (expected standard or reference)`.
pub(crate) fn parse_name<T: clap::ValueEnum>(key: &str, s: &str) -> Result<T, Error> {
    <T as clap::ValueEnum>::from_str(s, false).map_err(|_| {
        let names: Vec<String> = T::value_variants()
            .iter()
            .filter_map(|v| Some(v.to_possible_value()?.get_name().to_string()))
            .collect();
        let expected = match names.split_last() {
            Some((last, [])) => last.clone(),
            Some((last, rest)) => format!("{} or {last}", rest.join(", ")),
            None => String::new(),
        };
        Error::BadParameter {
            name: key.to_string(),
            message: format!("{s:?} (expected {expected})"),
        }
    })
}
