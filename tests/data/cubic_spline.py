#!/usr/bin/env python3
"""Writes cubic_spline.gltf: CUBICSPLINE translation and rotation with
non-uniform key times (0, 0.5, 2.0), for src/scene/gltf/animation_tests.rs,
which holds the hand-computed expectations.

Node 0 (translation, animated) has child node 1 (rest translation (0,1,0),
rotation animated, draws the triangle). Node 2 is an unanimated root
sibling with the same mesh."""
import base64, json, math, struct

tri = [0, 0, 0, 1, 0, 0, 0, 1, 0]
times = [0.0, 0.5, 2.0]
# (in-tangent, value, out-tangent) per key.
translation = [(0, 0, 0), (0, 0, 0), (2, 0, 0),
               (1, 0, 0), (1, 0, 0), (-1, 0, 0),
               (0, 0, 0), (3, 0, 0), (0, 0, 0)]
h = math.sqrt(0.5)
zero = (0, 0, 0, 0)
rotation = [zero, (0, 0, 0, 1), zero,
            zero, (0, 0, h, h), zero,
            zero, (0, 0, 1, 0), zero]

def f(v):
    return struct.pack("<%df" % len(v), *v)

parts = [f(tri), f(times), f([c for v in translation for c in v]), f([c for v in rotation for c in v])]
buf, views, off = b"", [], 0
for p in parts:
    views.append({"buffer": 0, "byteOffset": len(buf), "byteLength": len(p)})
    buf += p
doc = {
    "asset": {"version": "2.0", "generator": "tests/data/cubic_spline.py"},
    "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(buf).decode()}],
    "bufferViews": views,
    "accessors": [
        {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 3, "type": "SCALAR", "min": [0.0], "max": [2.0]},
        {"bufferView": 2, "componentType": 5126, "count": 9, "type": "VEC3"},
        {"bufferView": 3, "componentType": 5126, "count": 9, "type": "VEC4"},
    ],
    "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    "nodes": [
        {"name": "mover", "children": [1]},
        {"name": "turner", "mesh": 0, "translation": [0, 1, 0]},
        {"name": "still", "mesh": 0, "translation": [0, 0, -2]},
    ],
    "scenes": [{"nodes": [0, 2]}],
    "animations": [{
        "samplers": [
            {"input": 1, "output": 2, "interpolation": "CUBICSPLINE"},
            {"input": 1, "output": 3, "interpolation": "CUBICSPLINE"},
        ],
        "channels": [
            {"sampler": 0, "target": {"node": 0, "path": "translation"}},
            {"sampler": 1, "target": {"node": 1, "path": "rotation"}},
        ],
    }],
}
with open(__file__.replace(".py", ".gltf"), "w") as out:
    json.dump(doc, out, indent=1)
    out.write("\n")
