#!/usr/bin/env python3
"""Seeds the fuzz corpus from data/: small pieces of its meshes and scans written in every format
the readers take (OFF, OBJ, ASCII and binary PLY with and without normals, ASCII and binary STL,
XYZ with and without normals), fit and track reports, and encoded regions (a bump, a ridge and a
tube, for the region target).

usage: seed.py DATA_DIR OUT_DIR   (writes OUT_DIR/<target>/...)"""
import glob, json, math, os, random, struct, sys

data, out = sys.argv[1], sys.argv[2]
faces_kept = 60


def read_off(path):
    words = [w for line in open(path) for w in line.split("#")[0].split()]
    assert words[0].startswith("OFF")
    nv, nf = int(words[1]), int(words[2])
    at = 4
    v = [tuple(map(float, words[at + 3 * i:at + 3 * i + 3])) for i in range(nv)]
    at += 3 * nv
    f = []
    for _ in range(nf):
        k = int(words[at])
        f.append(tuple(map(int, words[at + 1:at + 1 + k])))
        at += 1 + k
    return v, f


def read_binary_stl(path):
    raw = open(path, "rb").read()
    n = struct.unpack_from("<I", raw, 80)[0]
    v, f = [], []
    for i in range(n):
        vals = struct.unpack_from("<12f", raw, 84 + 50 * i)
        for k in range(3):
            v.append(vals[3 + 3 * k:6 + 3 * k])
        f.append((3 * i, 3 * i + 1, 3 * i + 2))
    return v, f


def piece(v, f):
    """The first faces and the vertices they use, renumbered."""
    f = f[:faces_kept]
    used = sorted({i for face in f for i in face})
    index = {old: new for new, old in enumerate(used)}
    return [v[i] for i in used], [tuple(index[i] for i in face) for face in f]


def normals(v, f):
    n = [[0.0, 0.0, 0.0] for _ in v]
    for face in f:
        a, b, c = (v[i] for i in face[:3])
        u = [b[k] - a[k] for k in range(3)]
        w = [c[k] - a[k] for k in range(3)]
        cr = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
        for i in face:
            for k in range(3):
                n[i][k] += cr[k]
    out = []
    for x in n:
        L = math.sqrt(sum(c * c for c in x)) or 1.0
        out.append([c / L for c in x])
    return out


def write(target, name, content):
    os.makedirs(os.path.join(out, target), exist_ok=True)
    mode = "wb" if isinstance(content, bytes) else "w"
    with open(os.path.join(out, target, name), mode) as fh:
        fh.write(content)


def formats(stem, v, f):
    n = normals(v, f)
    write("off", stem + ".off", "OFF\n%d %d 0\n" % (len(v), len(f)) + "".join("%r %r %r\n" % p for p in v) +
          "".join("%d %s\n" % (len(x), " ".join(map(str, x))) for x in f))
    write("obj", stem + ".obj", "".join("v %r %r %r\n" % p for p in v) + "".join("vn %r %r %r\n" % tuple(x) for x in n) +
          "".join("f %s\n" % " ".join("%d//%d" % (i + 1, i + 1) for i in x) for x in f))
    head = "ply\nformat %s 1.0\nelement vertex %d\nproperty float x\nproperty float y\nproperty float z\n"
    normal_props = "property float nx\nproperty float ny\nproperty float nz\n"
    face_head = "element face %d\nproperty list uchar int vertex_indices\nend_header\n" % len(f)
    write("ply", stem + "-ascii.ply", head % ("ascii", len(v)) + face_head + "".join("%r %r %r\n" % p for p in v) +
          "".join("%d %s\n" % (len(x), " ".join(map(str, x))) for x in f))
    body = b"".join(struct.pack("<3f", *p) for p in v) + b"".join(struct.pack("<B%di" % len(x), len(x), *x) for x in f)
    write("ply", stem + "-binary.ply", (head % ("binary_little_endian", len(v)) + face_head).encode() + body)
    points = b"".join(struct.pack("<6f", *p, *q) for p, q in zip(v, n))
    write("ply", stem + "-points-normals.ply", (head % ("binary_little_endian", len(v)) + normal_props + "end_header\n").encode() + points)
    tris = [x for x in f if len(x) == 3]
    write("stl", stem + "-ascii.stl", "solid piece\n" + "".join(
        "facet normal 0 0 0\nouter loop\n" + "".join("vertex %r %r %r\n" % v[i] for i in x) + "endloop\nendfacet\n" for x in tris) +
          "endsolid piece\n")
    write("stl", stem + "-binary.stl", b"piece".ljust(80, b" ") + struct.pack("<I", len(tris)) + b"".join(
        struct.pack("<12fH", 0, 0, 0, *v[x[0]], *v[x[1]], *v[x[2]], 0) for x in tris))
    write("xyz", stem + ".xyz", "".join("%r %r %r\n" % p for p in v))
    write("xyz", stem + "-normals.xyz", "".join("%r %r %r %r %r %r\n" % (*p, *q) for p, q in zip(v, n)))


for path in sorted(glob.glob(os.path.join(data, "*", "*.off"))):
    formats(os.path.basename(path)[:-4], *piece(*read_off(path)))
for path in sorted(glob.glob(os.path.join(data, "*", "*.stl"))):
    formats(os.path.basename(path)[:-4], *piece(*read_binary_stl(path)))
for path in sorted(glob.glob(os.path.join(data, "*", "*.xyz"))):
    lines = [l for l in open(path) if l.strip() and not l.startswith("#")][:200]
    write("xyz", os.path.basename(path), "".join(lines))

# reports: the committed extend report and a fit report of each kind
for path in sorted(glob.glob(os.path.join(data, "samples", "*", "*.json"))):
    write("report", os.path.basename(path), open(path).read())
frame = {"center": [0.5, -1.0, 2.0], "normal": [0, 0, 1], "axis": [1, 0, 0]}
patch = {"center": [0.5, -1.0, 2.0], "reference": [1, 0, 0], "length_x": 6.0, "length_y": 5.0}
for name, params in (("bump", {"height": 1.0, "radius_u": 2.0, "radius_v": 1.5}),
                     ("ridge", {"height": 0.5, "half_width": 1.0}),
                     ("hole", {"radius_u": 1.0, "radius_v": 0.8, "depth": 2.0})):
    report = {"template": name, "params": dict(frame, **params), "patch": patch, "objective": 0.01, "converged": True}
    write("report", name + ".json", json.dumps(report, indent=2))
    write("report", "recognize-" + name + ".json", json.dumps({"type": name, "candidates": [report]}))

# regions: selector byte (work = selector % 6: bump, ridge, hole fits, recognize, tube, ridge track),
# then int16 triples in 1/256 units (entries.cpp)
rng = random.Random(7)
def region(selector, points):
    return bytes([selector]) + b"".join(struct.pack("<3h", *(max(-32768, min(32767, int(round(c * 256)))) for c in p)) for p in points)
def surface(height):
    pts = []
    for _ in range(200):
        x, y = rng.uniform(-4, 4), rng.uniform(-4, 4)
        pts.append((x, y, height(x, y) + rng.gauss(0, 0.02)))
    return pts
bump = surface(lambda x, y: 1.5 * math.exp(-(x * x + y * y) / 2))
ridge = surface(lambda x, y: max(0.0, 1 - x * x) ** 3)
tube = []
for _ in range(200):
    t, a = rng.uniform(-6, 6), rng.uniform(0, 2 * math.pi)
    tube.append((t, math.cos(a), math.sin(a)))
for work in range(6):
    for name, pts in (("bump", bump), ("ridge", ridge), ("tube", tube)):
        write("region", "%d-%s" % (work, name), region(work, pts))
        write("region", "%d-%s-forward-far" % (work, name), region(work | 8 | 128, pts))
