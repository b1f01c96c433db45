"""Writes the small seed inputs of the fuzz targets into fuzz/seeds/<target>/ (run from fuzz/;
needs numpy). The files are committed; rerun only to change them."""

import io
import json
import math
import struct
from pathlib import Path

import numpy as np

SEEDS = Path(__file__).parent
TET = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
TET_FACES = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]


def put(target, name, data):
    folder = SEEDS / target
    folder.mkdir(exist_ok=True)
    (folder / name).write_bytes(data if isinstance(data, bytes) else data.encode())


def ply_header(fmt, vertex_props, face_prop, n_v, n_f, extra=""):
    props = "".join(f"property {t} {n}\n" for t, n in vertex_props)
    return (f"ply\nformat {fmt} 1.0\ncomment seed\nelement vertex {n_v}\n{props}"
            f"element face {n_f}\nproperty {face_prop}\n{extra}end_header\n")


def ply_seeds():
    text = ply_header("ascii", [("float", "x"), ("float", "y"), ("float", "z"), ("uchar", "red")],
                      "list uchar int vertex_indices", 4, 4, "element edge 1\nproperty int a\n")
    text += "".join(f"{x} {y} {z} 7\n" for x, y, z in TET)
    text += "".join(f"3 {a} {b} {c}\n" for a, b, c in TET_FACES) + "0\n"
    put("ply", "tet_ascii.ply", text)
    for fmt, end, name in [("binary_little_endian", "<", "tet_le.ply"),
                           ("binary_big_endian", ">", "tet_be.ply")]:
        body = b"".join(struct.pack(end + "3d", *v) for v in TET)
        body += b"".join(struct.pack(end + "B3I", 3, *f) for f in TET_FACES)
        put("ply", name, ply_header(fmt, [("double", "x"), ("double", "y"), ("double", "z")],
                                    "list uchar uint vertex_indices", 4, 4).encode() + body)
    # a quad face, float32 coordinates, ushort list length and short indices
    quad = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)]
    body = b"".join(struct.pack("<3f", *v) for v in quad) + struct.pack("<H4h", 4, 0, 1, 2, 3)
    put("ply", "quad_le.ply", ply_header("binary_little_endian", [("float32", "x"), ("float32", "y"),
                                          ("float32", "z")], "list ushort short vertex_index", 4, 1)
        .encode() + body)


def obj_seeds():
    put("obj", "tet.obj", "# tet\n" + "".join(f"v {x} {y} {z}\n" for x, y, z in TET)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in TET_FACES))
    put("obj", "forms.obj", "o quad\r\nv 0 0 0 1\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0 0.5 0.5 0.5\r\n"
        "vt 0 0\r\nvn 0 0 1\r\ng a\r\nusemtl m\r\nf 1/1/1 2/1/1 3/1/1\r\nf 1//1 3//1 4//1\r\n"
        "s off\r\nl 1 2\r\nf -4 -2 -1\r\n")


def npy_bytes(array, version=None):
    out = io.BytesIO()
    if version is None:
        np.save(out, array)
    else:
        np.lib.format.write_array(out, array, version=version)
    return out.getvalue()


def npy_seeds():
    a = np.arange(6, dtype="<f8").reshape(2, 3) / 7
    put("npy", "c_f8.npy", npy_bytes(a))
    put("npy", "fortran_f8.npy", npy_bytes(np.asfortranarray(np.arange(12.0).reshape(2, 3, 2))))
    put("npy", "f4.npy", npy_bytes(np.array([1.5, -2.0, 3.25, 0.0], dtype="<f4")))
    put("npy", "big_endian.npy", npy_bytes(np.array([1.0, 2.0, 3.0], dtype=">f8")))
    put("npy", "v2.npy", npy_bytes(np.ones((2, 2)), version=(2, 0)))
    put("npy", "scalar.npy", npy_bytes(np.float64(4.0)))
    put("npy", "empty.npy", npy_bytes(np.zeros((0, 3))))
    put("npy", "int.npy", npy_bytes(np.arange(3, dtype="<i4")))


def config_seeds(defaults):
    put("config", "defaults.toml", defaults)
    put("config", "partial.toml", 'discretization = "reference"\n[h2]\na0 = 1.0\na1 = 1000.0\n'
        'b1 = 100.0\nc1 = 1.0\nd1 = 1.0\na2 = 1.0\n[varifold]\nkernel = "oriented"\n'
        'sigma_n = 0.25\n[output]\nrender = false\n')


def manifest_seeds():
    put("manifest", "simple.csv", "path,subject,pose\nmeshes/a.ply,s00,p00\nb.obj,s01,p01\n")
    put("manifest", "quoted.csv", 'label,"path",note\r\n\r\n"x","frames/run 1","say ""hi"", ok"\r\n'
        'y,/abs/c.ply,\r\n')


def model_seed(n_pose, n_shape, codes):
    """A model folder on one triangle (vertex areas 1/6), packed as the `model` target reads it."""
    m = n_pose + n_shape
    vertices = [(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)]
    template = ply_header("ascii", [("double", "x"), ("double", "y"), ("double", "z")],
                          "list uchar uint vertex_indices", 3, 1)
    template += "".join(f"{x} {y} {z}\n" for x, y, z in vertices) + "3 0 1 2\n"
    basis = np.zeros((m, 3, 3))
    for j in range(m):
        basis[j, j // 3, j % 3] = math.sqrt(6.0)
    model = {"format_version": 1, "n_vertices": 3, "n_pose": n_pose, "n_shape": n_shape,
             "inner_product": "area", "build": None,
             "training": [{"file": f"s{k:02}.ply", "subject": f"s{k:02}", "pose": None,
                           "sequence": None, "frame": k} for k in range(len(codes))]}
    parts = [json.dumps(model).encode(), template.encode(), npy_bytes(basis)]
    packed = b"".join(struct.pack("<I", len(p)) + p for p in parts)
    return packed + npy_bytes(np.array(codes, dtype="<f8").reshape(len(codes), m))


def main():
    ply_seeds()
    obj_seeds()
    npy_seeds()
    defaults = (SEEDS / "config" / "defaults.toml")
    config_seeds(defaults.read_text() if defaults.exists() else "")
    manifest_seeds()
    put("model", "one_triangle.bin", model_seed(1, 1, [[0.5, -0.25], [0.0, 1.0]]))
    put("model", "pose_only.bin", model_seed(3, 0, [[1.0, 2.0, 3.0]]))


if __name__ == "__main__":
    main()
