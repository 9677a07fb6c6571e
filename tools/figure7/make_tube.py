#!/usr/bin/env python3
"""Writes the figure-eight tube of the Figure 7 demo (docs/accuracy.md) as an OFF mesh: radius 1 about the
curve (16 sin t, 16 sin t cos t, 0.25 cos t), whose two lobes pass 0.5 apart at the crossing, so
that the tube's wall runs through itself there. Circles in rotation-minimizing frames (double
reflection), the frames' twist spread around the ring. usage: make_tube.py OUT.off"""
import math
import sys

RINGS, AROUND, RADIUS = 480, 32, 1.0


def sub(a, b): return [a[i] - b[i] for i in range(3)]
def add(a, b): return [a[i] + b[i] for i in range(3)]
def mul(s, a): return [s * x for x in a]
def dot(a, b): return sum(a[i] * b[i] for i in range(3))
def cross(a, b): return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
def unit(a): return mul(1 / math.sqrt(dot(a, a)), a)


c = [[16 * math.sin(t), 16 * math.sin(t) * math.cos(t), 0.25 * math.cos(t)]
     for t in (2 * math.pi * i / RINGS for i in range(RINGS))]
t = [unit(sub(c[(i + 1) % RINGS], c[i - 1])) for i in range(RINGS)]
r = [unit(cross(t[0], [0, 0, 1]))]
for i in range(RINGS):
    j = (i + 1) % RINGS
    v1 = sub(c[j], c[i])
    c1 = dot(v1, v1)
    rl = sub(r[i], mul(2 / c1 * dot(v1, r[i]), v1))
    tl = sub(t[i], mul(2 / c1 * dot(v1, t[i]), v1))
    v2 = sub(t[j], tl)
    c2 = dot(v2, v2)
    r.append(unit(sub(rl, mul(2 / c2 * dot(v2, rl), v2)) if c2 > 1e-300 else rl))
phi = math.atan2(dot(cross(t[0], r[0]), r[RINGS]), dot(r[0], r[RINGS]))
vertices = []
for i in range(RINGS):
    a = -phi * i / RINGS
    w = cross(t[i], r[i])
    n = add(mul(math.cos(a), r[i]), mul(math.sin(a), w))
    b = cross(t[i], n)
    for k in range(AROUND):
        s = 2 * math.pi * k / AROUND
        vertices.append(add(c[i], mul(RADIUS, add(mul(math.cos(s), n), mul(math.sin(s), b)))))
faces = []
for i in range(RINGS):
    for k in range(AROUND):
        a, a1 = i * AROUND + k, i * AROUND + (k + 1) % AROUND
        b, b1 = ((i + 1) % RINGS) * AROUND + k, ((i + 1) % RINGS) * AROUND + (k + 1) % AROUND
        faces += [(a, a1, b1), (a, b1, b)]  # facing away from the axis
with open(sys.argv[1], "w") as f:
    f.write("OFF\n%d %d 0\n" % (len(vertices), len(faces)))
    for p in vertices:
        f.write("%.9f %.9f %.9f\n" % tuple(p))
    for q in faces:
        f.write("3 %d %d %d\n" % q)
