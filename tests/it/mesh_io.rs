//! Mesh file I/O: lossless round trips, encodings and layouts, the shared data, malformed files
//! with their exact errors, and random corruption (never a panic).

use std::path::{Path, PathBuf};

use elastica::error::{Defect, Error, Location};
use elastica::mesh::generators::{Axis, icosphere, relabel, twist, uv_torus};
use elastica::mesh::io::{PlyEncoding, obj, ply};
use elastica::mesh::{Mesh, MeshPath, read_mesh, read_path, write_frames, write_mesh};
use rand::{Rng, SeedableRng, rngs::StdRng};

const TETRA_ASCII: &str = "ply
format ascii 1.0
element vertex 4
property float x
property float y
property float z
element face 4
property list uchar int vertex_indices
end_header
0 0 0
1 0 0
0 1 0
0 0 1
3 0 2 1
3 0 1 3
3 0 3 2
3 1 2 3
";

const TETRA_OBJ: &str = "v 0 0 0
v 1 0 0
v 0 1 0
v 0 0 1
f 1 3 2
f 1 2 4
f 1 4 3
f 2 3 4
";

fn tetra() -> Mesh {
    Mesh {
        vertices: vec![[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        faces: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
    }
}

fn unit_cube() -> Mesh {
    let vertices = (0..8)
        .map(|i| {
            let corner = [[0, 0], [1, 0], [1, 1], [0, 1]][i % 4];
            [f64::from(corner[0]), f64::from(corner[1]), (i / 4) as f64]
        })
        .collect();
    let quads = [
        [0, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 4, 7, 3],
        [1, 2, 6, 5],
    ];
    let faces = quads
        .iter()
        .flat_map(|&[a, b, c, d]| [[a, b, c], [a, c, d]])
        .collect();
    Mesh { vertices, faces }
}

/// `Σ_f q_i · (q_j × q_k) / 6`: positive for a closed mesh oriented outward.
fn signed_volume(mesh: &Mesh) -> f64 {
    (0..mesh.n_faces())
        .map(|f| {
            let [a, b, c] = mesh.corners(f);
            let cross = [
                b[1] * c[2] - b[2] * c[1],
                b[2] * c[0] - b[0] * c[2],
                b[0] * c[1] - b[1] * c[0],
            ];
            (a[0] * cross[0] + a[1] * cross[1] + a[2] * cross[2]) / 6.0
        })
        .sum()
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
}

fn assert_bit_exact(a: &Mesh, b: &Mesh) {
    assert_eq!(a.faces, b.faces);
    assert_eq!(a.vertices.len(), b.vertices.len());
    for (p, q) in a.vertices.iter().zip(&b.vertices) {
        assert_eq!(p.map(f64::to_bits), q.map(f64::to_bits), "{p:?} vs {q:?}");
    }
}

/// Binary PLY bodies in either byte order.
struct Body {
    big_endian: bool,
    bytes: Vec<u8>,
}

impl Body {
    fn new(header: &str, big_endian: bool) -> Self {
        Body {
            big_endian,
            bytes: header.as_bytes().to_vec(),
        }
    }

    fn put<const N: usize>(&mut self, mut little_endian: [u8; N]) -> &mut Self {
        if self.big_endian {
            little_endian.reverse();
        }
        self.bytes.extend(little_endian);
        self
    }
}

/// A mesh with awkward coordinates: irrational multiples, subnormals, −0, huge values.
fn awkward_mesh() -> Mesh {
    let sphere = relabel(&icosphere(2, 1.0), 7).mesh;
    let mut mesh = twist(&sphere, Axis::Z, 1.3);
    for (v, p) in mesh.vertices.iter_mut().enumerate() {
        *p = p.map(|c| c * std::f64::consts::PI / 3.0 + (v as f64) * 0.1);
    }
    mesh.vertices[0] = [-0.0, 5e-324, 1.797_693_134_862_315_7e308];
    mesh.vertices[1] = [0.1 + 0.2, -1e-300, 123_456_789.123_456_78];
    mesh
}

#[test]
fn round_trips_are_bit_exact() {
    let dir = tempfile::tempdir().unwrap();
    for (m, mesh) in [awkward_mesh(), uv_torus(12, 7, 2.0, 0.7 / 3.0)]
        .iter()
        .enumerate()
    {
        for encoding in [
            PlyEncoding::BinaryLittleEndian,
            PlyEncoding::BinaryBigEndian,
            PlyEncoding::Ascii,
        ] {
            let path = dir.path().join(format!("mesh{m}_{encoding:?}.ply"));
            ply::write(&path, mesh, encoding).unwrap();
            assert_bit_exact(mesh, &read_mesh(&path).unwrap());
        }
        let path = dir.path().join(format!("mesh{m}.obj"));
        write_mesh(&path, mesh).unwrap();
        assert_bit_exact(mesh, &read_mesh(&path).unwrap());
        // write_mesh picks binary little-endian PLY.
        let path = dir.path().join(format!("mesh{m}.ply"));
        write_mesh(&path, mesh).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert!(bytes.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
        assert_bit_exact(mesh, &read_mesh(&path).unwrap());
    }
}

#[test]
fn binary_big_endian_float_tetrahedron() {
    let header = "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\n\
                  property float y\nproperty float z\nelement face 4\n\
                  property list uchar int vertex_indices\nend_header\n";
    let mut body = Body::new(header, true);
    for p in tetra().vertices {
        for c in p {
            body.put((c as f32).to_le_bytes());
        }
    }
    for face in tetra().faces {
        body.put([3u8]);
        for v in face {
            body.put((v as i32).to_le_bytes());
        }
    }
    let mesh = ply::from_bytes(&body.bytes, Path::new("tetra_be.ply")).unwrap();
    assert_eq!(mesh, tetra());
    assert!((signed_volume(&mesh) - 1.0 / 6.0).abs() < 1e-15);
}

#[test]
fn binary_little_endian_shuffled_quads_match_ascii_fixture() {
    // Properties out of order, extra scalar and list properties, ushort list lengths, quads.
    let header = "ply\nformat binary_little_endian 1.0\ncomment shuffled\nelement vertex 8\n\
                  property double z\nproperty short s\nproperty double x\nproperty uchar red\n\
                  property double y\nelement face 6\nproperty uchar flags\n\
                  property list ushort uint vertex_index\nproperty list uchar float uv\n\
                  end_header\n";
    let mut body = Body::new(header, false);
    for [x, y, z] in unit_cube().vertices {
        body.put(z.to_le_bytes())
            .put((-7i16).to_le_bytes())
            .put(x.to_le_bytes())
            .put([200u8])
            .put(y.to_le_bytes());
    }
    let quads = [
        [0u32, 3, 2, 1],
        [4, 5, 6, 7],
        [0, 1, 5, 4],
        [2, 3, 7, 6],
        [0, 4, 7, 3],
        [1, 2, 6, 5],
    ];
    for quad in quads {
        body.put([9u8]).put(4u16.to_le_bytes());
        for v in quad {
            body.put(v.to_le_bytes());
        }
        body.put([1u8]).put(0.5f32.to_le_bytes());
    }
    let binary = ply::from_bytes(&body.bytes, Path::new("cube_le.ply")).unwrap();
    assert_eq!(binary, unit_cube());
    let ascii = read_mesh(data("cube_shuffled.ply")).unwrap();
    assert_eq!(ascii, unit_cube());
    assert!((signed_volume(&ascii) - 1.0).abs() < 1e-15);
}

#[test]
fn vertex_index_and_vertex_indices_and_list_types() {
    let path = Path::new("t.ply");
    let with_index = TETRA_ASCII.replace("vertex_indices", "vertex_index");
    assert_eq!(
        ply::from_bytes(with_index.as_bytes(), path).unwrap(),
        tetra()
    );
    for types in [
        "uint8 uint32",
        "char short",
        "int uint",
        "ushort ushort",
        "uchar uchar",
    ] {
        let text = TETRA_ASCII.replace("uchar int", types);
        assert_eq!(
            ply::from_bytes(text.as_bytes(), path).unwrap(),
            tetra(),
            "{types}"
        );
    }
    // An element without properties stores nothing, however large its count.
    let empty_element = TETRA_ASCII.replace(
        "element face",
        "element nothing 1000000000000000000\nelement face",
    );
    assert_eq!(
        ply::from_bytes(empty_element.as_bytes(), path).unwrap(),
        tetra()
    );
    let mut binary = tetra_binary("uchar");
    let at = header_len(&binary) - "end_header\n".len();
    binary.splice(
        at..at,
        b"element nothing 1000000000000000000\n".iter().copied(),
    );
    assert_eq!(ply::from_bytes(&binary, path).unwrap(), tetra());
    // CRLF line endings, blank lines and comments are fine too.
    let crlf = TETRA_ASCII
        .replace("end_header\n", "comment late\nend_header\n\n")
        .replace('\n', "\r\n");
    assert_eq!(ply::from_bytes(crlf.as_bytes(), path).unwrap(), tetra());
}

#[test]
fn obj_keeps_vertex_order_across_groups_and_triangulates() {
    let mesh = read_mesh(data("cube.obj")).unwrap();
    assert_eq!(mesh, unit_cube());
    // Vertices keep file order even when faces use them in another order, and unused ones stay.
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 5 5 5\nf 3 1 2\n";
    let mesh = obj::from_bytes(text.as_bytes(), Path::new("order.obj")).unwrap();
    assert_eq!(mesh.vertices[3], [5.0, 5.0, 5.0]);
    assert_eq!(mesh.faces, vec![[2, 0, 1]]);
    assert_eq!(
        obj::from_bytes(TETRA_OBJ.as_bytes(), Path::new("t.obj")).unwrap(),
        tetra()
    );
}

#[test]
fn extension_dispatch_is_case_insensitive() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["a.PLY", "b.Obj", "c.ply", "d.OBJ"] {
        let path = dir.path().join(name);
        write_mesh(&path, &tetra()).unwrap();
        assert_eq!(read_mesh(&path).unwrap(), tetra());
    }
}

#[test]
fn degenerate_faces_load_and_are_reported() {
    let text = TETRA_ASCII.replace("0 0 1\n", "0.5 0.5 0\n");
    let mesh = ply::from_bytes(text.as_bytes(), Path::new("flat.ply")).unwrap();
    let mut degenerate = elastica::mesh::degenerate_faces(&mesh, 1e-12);
    degenerate.sort_unstable();
    assert_eq!(degenerate, vec![3]);
    assert!(elastica::mesh::degenerate_faces(&tetra(), 1e-12).is_empty());
}

#[test]
fn path_writes_frames_and_names_the_file_that_disagrees() {
    let dir = tempfile::tempdir().unwrap();
    let base = icosphere(1, 1.0);
    let frames: Vec<_> = (0..3)
        .map(|s| twist(&base, Axis::Z, 0.4 * s as f64).positions_flat())
        .collect();
    let path = MeshPath::new(base.faces.clone(), frames).unwrap();
    let paths = write_frames(&path, &dir.path().join("frames"), PlyEncoding::default()).unwrap();
    assert!(paths[2].ends_with("frame_002.ply"));
    assert_eq!(read_path(&paths).unwrap(), path);
    assert_eq!(path.mesh(1), twist(&base, Axis::Z, 0.4));

    let other = dir.path().join("other.ply");
    write_mesh(&other, &icosphere(2, 1.0)).unwrap();
    let err = read_path(&[paths[0].clone(), paths[1].clone(), other.clone()]).unwrap_err();
    assert!(matches!(
        &err,
        Error::Invalid { path, defect: Defect::FrameVertexCount { frame: 2, .. }, .. } if *path == other
    ));
    assert!(err.to_string().contains(&other.display().to_string()));

    let flipped = Mesh {
        vertices: base.vertices.clone(),
        faces: base.faces.iter().map(|&[a, b, c]| [a, c, b]).collect(),
    };
    write_mesh(&other, &flipped).unwrap();
    let err = read_path(&[paths[0].clone(), other.clone()]).unwrap_err();
    assert!(matches!(
        err,
        Error::Invalid {
            defect: Defect::FrameFaces { frame: 1, face: 0 },
            ..
        }
    ));
    assert!(matches!(read_path::<PathBuf>(&[]), Err(Error::NoFiles)));
    assert_eq!(
        MeshPath::new(
            base.faces.clone(),
            vec![base.positions_flat(), vec![0.0; 3]]
        ),
        Err(Defect::FrameVertexCount {
            frame: 1,
            expected: base.n_vertices(),
            found: 1
        })
    );
}

/// Mesh files of a folder tree.
fn mesh_files(root: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut folders = vec![root.to_path_buf()];
    while let Some(folder) = folders.pop() {
        for entry in std::fs::read_dir(&folder).unwrap() {
            let path = entry.unwrap().path();
            let extension = path.extension().map(|e| e.to_ascii_lowercase());
            if path.is_dir() {
                folders.push(path);
            } else if extension.is_some_and(|e| e == "ply" || e == "obj") {
                files.push(path);
            }
        }
    }
    files.sort();
    files
}

#[test]
fn every_shared_data_file_loads() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data");
    if !root.is_dir() {
        println!("skipped: {} is absent", root.display());
        return;
    }
    let files = mesh_files(&root);
    assert!(!files.is_empty());
    for path in &files {
        let mesh = read_mesh(path).unwrap_or_else(|e| panic!("{e}"));
        mesh.validate().unwrap();
    }
    println!("{} shared mesh files load", files.len());
}

/// One malformed input: the file's name and bytes, the error it must give, and the words
/// (besides the file name) its message must contain.
struct Case {
    file: &'static str,
    bytes: Vec<u8>,
    expected: fn(&Error) -> bool,
    mentions: &'static [&'static str],
}

fn replaced(base: &str, from: &str, to: &str) -> Vec<u8> {
    assert!(base.contains(from), "{from:?} not in base");
    base.replacen(from, to, 1).into_bytes()
}

/// A binary little-endian tetrahedron, with `list_count` as the list length type.
fn tetra_binary(list_count: &str) -> Vec<u8> {
    let header = format!(
        "ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\n\
         property float y\nproperty float z\nelement face 4\n\
         property list {list_count} int vertex_indices\nend_header\n"
    );
    let mut body = Body::new(&header, false);
    for p in tetra().vertices {
        for c in p {
            body.put((c as f32).to_le_bytes());
        }
    }
    for face in tetra().faces {
        body.put([3u8]);
        for v in face {
            body.put((v as i32).to_le_bytes());
        }
    }
    body.bytes
}

fn header_len(bytes: &[u8]) -> usize {
    let end = b"end_header\n";
    bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len()
}

fn malformed_cases() -> Vec<Case> {
    let t = TETRA_ASCII;
    let binary = tetra_binary("uchar");
    let body_start = header_len(&binary);
    let mut truncated_vertices = binary.clone();
    truncated_vertices.truncate(body_start + 2 * 12 + 5);
    let mut truncated_faces = binary.clone();
    truncated_faces.truncate(binary.len() - 3);
    let mut trailing = binary.clone();
    trailing.extend(b"garbage");
    let mut negative_length = tetra_binary("char");
    let first_face = header_len(&negative_length) + 4 * 12;
    negative_length[first_face] = 0xff;
    vec![
        Case {
            file: "magic.ply",
            bytes: replaced(t, "ply\n", "plx\n"),
            expected: |e| matches!(e, Error::BadMagic { .. }),
            mentions: &["line 1"],
        },
        Case {
            file: "format.ply",
            bytes: replaced(t, "ascii", "binary_middle_endian"),
            expected: |e| matches!(e, Error::UnknownFormat { line: 2, format, .. } if format == "binary_middle_endian"),
            mentions: &["line 2", "binary_middle_endian"],
        },
        Case {
            file: "keyword.ply",
            bytes: replaced(t, "element vertex", "elemnt vertex"),
            expected: |e| matches!(e, Error::Header { line: 3, .. }),
            mentions: &["line 3", "elemnt"],
        },
        Case {
            file: "type.ply",
            bytes: replaced(t, "property float y", "property flaot y"),
            expected: |e| matches!(e, Error::Header { line: 5, .. }),
            mentions: &["line 5", "flaot"],
        },
        Case {
            file: "no_end.ply",
            bytes: replaced(t, "end_header\n", ""),
            expected: |e| matches!(e, Error::Header { line: 9, .. }),
            mentions: &["line 9", "end_header"],
        },
        Case {
            file: "no_format.ply",
            bytes: replaced(t, "format ascii 1.0\n", ""),
            expected: |e| matches!(e, Error::Header { line: 8, .. }),
            mentions: &["line 8", "format"],
        },
        Case {
            file: "no_vertex.ply",
            bytes: replaced(t, "element vertex", "element point"),
            expected: |e| {
                matches!(
                    e,
                    Error::MissingElement {
                        element: "vertex",
                        ..
                    }
                )
            },
            mentions: &["\"vertex\""],
        },
        Case {
            file: "no_face.ply",
            bytes: replaced(t, "element face", "element facet"),
            expected: |e| {
                matches!(
                    e,
                    Error::MissingElement {
                        element: "face",
                        ..
                    }
                )
            },
            mentions: &["\"face\""],
        },
        Case {
            file: "no_z.ply",
            bytes: replaced(t, "property float z", "property float w"),
            expected: |e| {
                matches!(
                    e,
                    Error::MissingProperty {
                        property: "z",
                        line: 3,
                        ..
                    }
                )
            },
            mentions: &["line 3", "\"z\""],
        },
        Case {
            file: "list_x.ply",
            bytes: replaced(t, "property float x", "property list uchar float x"),
            expected: |e| matches!(e, Error::Header { line: 3, .. }),
            mentions: &["line 3", "\"x\""],
        },
        Case {
            file: "short_line.ply",
            bytes: replaced(t, "0 1 0\n", "0 1\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::Truncated {
                        at: Location::Line(12),
                        ..
                    }
                )
            },
            mentions: &["line 12"],
        },
        Case {
            file: "bad_number.ply",
            bytes: replaced(t, "1 0 0\n", "1 abc 0\n"),
            expected: |e| matches!(e, Error::BadValue { line: 11, token, .. } if token == "abc"),
            mentions: &["line 11", "abc"],
        },
        Case {
            file: "out_of_type_range.ply",
            bytes: replaced(t, "3 1 2 3\n", "300 1 2 3\n"),
            expected: |e| matches!(e, Error::BadValue { line: 17, .. }),
            mentions: &["line 17", "300", "uchar"],
        },
        Case {
            file: "extra_values.ply",
            bytes: replaced(t, "3 0 1 3\n", "3 0 1 3 9\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::ExtraValues {
                        line: 15,
                        expected: 4,
                        found: 5,
                        ..
                    }
                )
            },
            mentions: &["line 15"],
        },
        Case {
            file: "fewer_lines.ply",
            bytes: replaced(t, "3 1 2 3\n", ""),
            expected: |e| {
                matches!(
                    e,
                    Error::CountMismatch {
                        declared: 4,
                        found: 3,
                        line: 17,
                        ..
                    }
                )
            },
            mentions: &["line 17", "declares 4 face"],
        },
        Case {
            // the header's vertex count is one short: the first face line is a vertex line
            file: "vertex_count_small.ply",
            bytes: replaced(t, "element vertex 4", "element vertex 3"),
            expected: |e| {
                matches!(
                    e,
                    Error::CountTooSmall { declared: 3, line: 13, element, previous, .. }
                        if element == "face" && previous == "vertex"
                )
            },
            mentions: &["line 13", "declares 3 vertex elements", "the data has more"],
        },
        Case {
            file: "more_lines.ply",
            bytes: format!("{t}3 0 1 2\n3 0 1 2\n").into_bytes(),
            expected: |e| {
                matches!(
                    e,
                    Error::CountMismatch {
                        declared: 4,
                        found: 6,
                        line: 18,
                        ..
                    }
                )
            },
            mentions: &["line 18", "the data has 6"],
        },
        Case {
            file: "index_range.ply",
            bytes: replaced(t, "3 0 1 3\n", "3 0 7 3\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        line: Some(15),
                        defect: Defect::IndexOutOfRange {
                            face: 1,
                            index: 7,
                            n_vertices: 4
                        },
                        ..
                    }
                )
            },
            mentions: &["line 15", "face 1", "vertex 7"],
        },
        Case {
            file: "negative_index.ply",
            bytes: replaced(t, "3 0 3 2\n", "3 0 -1 2\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::IndexOutOfRange {
                            face: 2,
                            index: -1,
                            ..
                        },
                        ..
                    }
                )
            },
            mentions: &["line 16", "face 2", "-1"],
        },
        Case {
            file: "nan.ply",
            bytes: replaced(t, "0 1 0\n", "0 nan 0\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        line: Some(12),
                        defect: Defect::NonFiniteVertex { vertex: 2 },
                        ..
                    }
                )
            },
            mentions: &["line 12", "vertex 2"],
        },
        Case {
            file: "empty.ply",
            bytes: TETRA_ASCII
                .lines()
                .take(9)
                .collect::<Vec<_>>()
                .join("\n")
                .replace("vertex 4", "vertex 0")
                .replace("face 4", "face 0")
                .into_bytes(),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::Empty {
                            n_vertices: 0,
                            n_faces: 0
                        },
                        ..
                    }
                )
            },
            mentions: &["empty mesh"],
        },
        Case {
            file: "repeated.ply",
            bytes: replaced(t, "3 0 2 1\n", "3 0 2 2\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::RepeatedVertex { face: 0, vertex: 2 },
                        ..
                    }
                )
            },
            mentions: &["line 14", "face 0", "vertex 2"],
        },
        Case {
            file: "two_vertices.ply",
            bytes: replaced(t, "3 0 1 3\n", "2 0 1\n"),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::TooFewVertices { face: 1, count: 2 },
                        ..
                    }
                )
            },
            mentions: &["line 15", "face 1", "2 vertices"],
        },
        Case {
            file: "truncated_vertices.ply",
            bytes: truncated_vertices,
            expected: |e| matches!(e, Error::Truncated { at: Location::Element { element, index: 2 }, .. } if element == "vertex"),
            mentions: &["vertex element 2"],
        },
        Case {
            file: "truncated_faces.ply",
            bytes: truncated_faces,
            expected: |e| matches!(e, Error::Truncated { at: Location::Element { element, index: 3 }, .. } if element == "face"),
            mentions: &["face element 3"],
        },
        Case {
            file: "trailing.ply",
            bytes: trailing,
            expected: |e| matches!(e, Error::TrailingData { bytes: 7, .. }),
            mentions: &["7 bytes"],
        },
        Case {
            file: "negative_length.ply",
            bytes: negative_length,
            expected: |e| matches!(e, Error::NegativeLength { length: -1, .. }),
            mentions: &["face element 0", "-1"],
        },
        Case {
            file: "short_vertex.obj",
            bytes: TETRA_OBJ.replacen("v 0 1 0\n", "v 0 1\n", 1).into_bytes(),
            expected: |e| {
                matches!(
                    e,
                    Error::Truncated {
                        at: Location::Line(3),
                        ..
                    }
                )
            },
            mentions: &["line 3"],
        },
        Case {
            file: "bad_index.obj",
            bytes: TETRA_OBJ
                .replacen("f 1 2 4\n", "f 1 2 x/1\n", 1)
                .into_bytes(),
            expected: |e| matches!(e, Error::BadValue { line: 6, .. }),
            mentions: &["line 6", "x/1"],
        },
        Case {
            file: "index_range.obj",
            bytes: TETRA_OBJ.replacen("f 2 3 4\n", "f 2 3 9\n", 1).into_bytes(),
            // the index as written (1-based), with the range it must be in
            expected: |e| matches!(e, Error::BadValue { line: 8, token, .. } if token == "9"),
            mentions: &["line 8", "\"9\"", "face 3", "1..=4 or -4..=-1"],
        },
        Case {
            file: "zero_index.obj",
            bytes: TETRA_OBJ.replacen("f 1 3 2\n", "f 0 3 2\n", 1).into_bytes(),
            expected: |e| matches!(e, Error::BadValue { line: 5, token, .. } if token == "0"),
            mentions: &["line 5", "face 0", "\"0\""],
        },
        Case {
            file: "two_vertices.obj",
            bytes: TETRA_OBJ.replacen("f 1 4 3\n", "f 1 4\n", 1).into_bytes(),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::TooFewVertices { face: 2, count: 2 },
                        ..
                    }
                )
            },
            mentions: &["line 7", "face 2"],
        },
        Case {
            file: "infinite.obj",
            bytes: TETRA_OBJ
                .replacen("v 1 0 0\n", "v 1 inf 0\n", 1)
                .into_bytes(),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::NonFiniteVertex { vertex: 1 },
                        ..
                    }
                )
            },
            mentions: &["line 2", "vertex 1"],
        },
        Case {
            file: "no_faces.obj",
            bytes: b"# nothing but vertices\nv 0 0 0\n".to_vec(),
            expected: |e| {
                matches!(
                    e,
                    Error::Invalid {
                        defect: Defect::Empty {
                            n_vertices: 1,
                            n_faces: 0
                        },
                        ..
                    }
                )
            },
            mentions: &["empty mesh"],
        },
        Case {
            file: "mesh.stl",
            bytes: b"solid".to_vec(),
            expected: |e| matches!(e, Error::UnknownExtension { .. }),
            mentions: &["unknown mesh format"],
        },
    ]
}

#[test]
fn malformed_inputs_give_typed_errors_naming_file_and_place() {
    let dir = tempfile::tempdir().unwrap();
    let cases = malformed_cases();
    assert!(cases.len() >= 15);
    for case in &cases {
        let path = dir.path().join(case.file);
        std::fs::write(&path, &case.bytes).unwrap();
        let err = read_mesh(&path).expect_err(case.file);
        let message = err.to_string();
        assert!((case.expected)(&err), "{}: unexpected {err:?}", case.file);
        assert!(
            message.starts_with(&path.display().to_string()),
            "{}: message does not name the file: {message}",
            case.file
        );
        for word in case.mentions {
            assert!(
                message.contains(word),
                "{}: {message:?} lacks {word:?}",
                case.file
            );
        }
        assert!(!message.contains('\n'), "{}: multi-line message", case.file);
    }
}

#[test]
fn missing_and_unreadable_files_are_io_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("missing.ply");
    let err = read_mesh(&missing).unwrap_err();
    assert!(matches!(&err, Error::Io { path, .. } if *path == missing));
    assert!(err.to_string().contains("missing.ply"));
    let folder = dir.path().join("folder.obj");
    std::fs::create_dir(&folder).unwrap();
    assert!(matches!(read_mesh(&folder), Err(Error::Io { .. })));
}

/// Applies one random corruption to `bytes`.
fn mutate(bytes: &mut Vec<u8>, rng: &mut StdRng) {
    const SYNTAX: &[u8] = b"0123456789-+.e \n\r\t/#fvnaix";
    if bytes.is_empty() {
        bytes.push(rng.random());
        return;
    }
    let at = rng.random_range(0..bytes.len());
    match rng.random_range(0..7) {
        0 => bytes[at] ^= 1 << rng.random_range(0..8),
        1 => bytes[at] = rng.random(),
        2 => bytes[at] = SYNTAX[rng.random_range(0..SYNTAX.len())],
        3 => bytes.insert(at, SYNTAX[rng.random_range(0..SYNTAX.len())]),
        4 => {
            let end = (at + rng.random_range(1..16)).min(bytes.len());
            bytes.drain(at..end);
        }
        5 => bytes.truncate(at),
        _ => {
            let end = (at + rng.random_range(1..32)).min(bytes.len());
            let chunk = bytes[at..end].to_vec();
            let to = rng.random_range(0..=bytes.len());
            bytes.splice(to..to, chunk);
        }
    }
}

#[test]
fn random_corruption_never_panics() {
    let mut rng = StdRng::seed_from_u64(20240611);
    let dir = tempfile::tempdir().unwrap();
    let binary = dir.path().join("sphere.ply");
    ply::write(&binary, &icosphere(1, 1.0), PlyEncoding::BinaryLittleEndian).unwrap();
    let fixtures: Vec<(&str, Vec<u8>)> = vec![
        ("tetra.ply", TETRA_ASCII.as_bytes().to_vec()),
        (
            "cube.ply",
            std::fs::read(data("cube_shuffled.ply")).unwrap(),
        ),
        ("tetra_char.ply", tetra_binary("char")),
        ("sphere.ply", std::fs::read(&binary).unwrap()),
        ("cube.obj", std::fs::read(data("cube.obj")).unwrap()),
    ];
    let (mut ok, mut failed) = (0, 0);
    for (name, original) in &fixtures {
        let path = Path::new(name);
        for _ in 0..3000 {
            let mut bytes = original.clone();
            for _ in 0..rng.random_range(1..=4) {
                mutate(&mut bytes, &mut rng);
            }
            let result = if name.ends_with(".obj") {
                obj::from_bytes(&bytes, path)
            } else {
                ply::from_bytes(&bytes, path)
            };
            match result {
                Ok(mesh) => {
                    mesh.validate().unwrap();
                    ok += 1;
                }
                Err(err) => {
                    assert!(err.to_string().starts_with(name));
                    failed += 1;
                }
            }
        }
    }
    println!("corrupted inputs: {ok} loaded, {failed} rejected");
    assert!(ok > 0 && failed > 0);
}
