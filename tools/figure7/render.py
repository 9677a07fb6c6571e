#!/usr/bin/env python3
"""Renders OFF meshes to PNG pictures with matplotlib (Debian's python3-matplotlib), one picture a
mesh, all on the same axes so that they compare. usage: render.py OUT.png TITLE MESH.off [TITLE MESH.off ...]"""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402


def read_off(path):
    tokens = open(path).read().split()
    assert tokens[0] == "OFF", path
    nv, nf = int(tokens[1]), int(tokens[2])
    at = 4
    v = [tuple(map(float, tokens[at + 3 * i:at + 3 * i + 3])) for i in range(nv)]
    at += 3 * nv
    f = []
    for _ in range(nf):
        k = int(tokens[at])
        f.append(tuple(int(x) for x in tokens[at + 1:at + 1 + k]))
        at += 1 + k
    return v, f


def lay_along_x(v):
    """The points turned so that their longest principal direction is x (a straight tube then lies
    across the picture), for meshes much longer than wide; others as they are."""
    import numpy as np
    p = np.array(v)
    c = p.mean(axis=0)
    w, e = np.linalg.eigh(np.cov((p - c).T))
    if w[2] < 9 * w[1]:
        return v
    R = np.array([e[:, 2], e[:, 1], np.cross(e[:, 2], e[:, 1])])
    return [tuple(x) for x in (p - c) @ R.T]


out, pairs = sys.argv[1], list(zip(sys.argv[2::2], sys.argv[3::2]))
meshes = [(title, read_off(path)) for title, path in pairs]
meshes = [(title, (lay_along_x(v), f)) for title, (v, f) in meshes]
lo = [min(p[k] for _, (v, _) in meshes for p in v) for k in range(3)]
hi = [max(p[k] for _, (v, _) in meshes for p in v) for k in range(3)]
extent = [max(hi[k] - lo[k], 1e-9) for k in range(3)]
# one scale for every picture; the box as long as the meshes are, so a long tube fills its frame
wide = extent[0] > 3 * max(extent[1], extent[2]) or extent[1] > 3 * max(extent[0], extent[2])
fig = plt.figure(figsize=(10 if wide else 5 * len(meshes), 3 if wide else 4.2), dpi=110)
for i, (title, (v, f)) in enumerate(meshes):
    ax = fig.add_subplot(1, len(meshes), i + 1, projection="3d")
    polys = [[v[j] for j in face] for face in f]
    # Lambert shading by hand (matplotlib 3.6 has no shade= for collections), both sides lit
    colours = []
    for poly in polys:
        a, b, c = poly[0], poly[1], poly[2]
        u = [b[k] - a[k] for k in range(3)]
        w = [c[k] - a[k] for k in range(3)]
        n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
        length = sum(x * x for x in n) ** 0.5 or 1
        light = abs(n[0] * 0.3 + n[1] * -0.4 + n[2] * 0.87) / length
        colours.append((0.25 + 0.5 * light, 0.35 + 0.55 * light, 0.5 + 0.5 * light))
    ax.add_collection3d(Poly3DCollection(polys, facecolors=colours, edgecolor="none", linewidth=0))
    for k, setter in enumerate((ax.set_xlim, ax.set_ylim, ax.set_zlim)):
        setter(lo[k], hi[k])
    ax.set_box_aspect(extent)
    ax.view_init(elev=30 if not wide else 25, azim=-60 if not wide else -90)
    ax.set_axis_off()
    ax.set_title(title, pad=0)
fig.tight_layout()
fig.savefig(out)
