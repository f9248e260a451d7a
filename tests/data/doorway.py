#!/usr/bin/env python3
"""Writes tests/data/doorway.gltf: two rooms joined by a full-height doorway.

Room A spans x in [-5, 0], room B x in [0, 5], both z in [-5, 5] and y in [0, 4].
The dividing wall at x = 0 has a doorway for |z| < 1.5. Every wall and ceiling is
a flat emissive colour of its own (ten chromaticities, so a reflection taken from
the wrong probe or the wrong wall is visible), each room has its own white mirror
floor (metallic 1, roughness 0), and each room has one probe whose box is exactly
that room, captured at its centre. The camera stands in room A and looks through
the doorway into room B. There are no lights: what a pixel shows is emission, or
emission seen in a mirror.

A chrome sphere (a white mirror too) stands in room A: its lower half reflects
room A's mirror floor, which reflects the walls, so what it shows depends on the
bake's bounces (a probe's first bake pass sees the floor black).

The two faces of the dividing wall are separate one-sided quads at x = 0, one
facing each room, so their bounds lie on both probes' boxes (a tie in
specificity that the probe choice must break by the side each faces).

Run from the repository root: python3 tests/data/doorway.py
"""
import base64
import json
import math
import struct

# name -> emissive colour (linear); the test's palette reads these back from the file.
COLOURS = {
    "a_west": [1.0, 0.0, 0.0],
    "a_north": [0.0, 1.0, 0.0],
    "a_south": [0.0, 0.0, 1.0],
    "a_ceiling": [0.8, 0.8, 0.8],
    "a_east": [1.0, 1.0, 0.0],
    "b_east": [0.0, 1.0, 1.0],
    "b_north": [1.0, 0.0, 1.0],
    "b_south": [1.0, 0.35, 0.0],
    "b_ceiling": [0.35, 0.0, 1.0],
    "b_west": [0.0, 1.0, 0.35],
}

H = 4.0


def quad(origin, u, v, n_u=4, n_v=4):
    """A grid of n_u x n_v cells over origin + [0, 1] u + [0, 1] v, front face u x v:
    (positions, normals, indices). Subdivided so no draw has under 10 indices
    (Arm's best-practice check flags many such draws)."""
    n = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    ln = math.sqrt(sum(c * c for c in n))
    n = [c / ln for c in n]
    pos = [[origin[k] + u[k] * i / n_u + v[k] * j / n_v for k in range(3)] for j in range(n_v + 1) for i in range(n_u + 1)]
    idx = []
    for j in range(n_v):
        for i in range(n_u):
            a, b = j * (n_u + 1) + i, (j + 1) * (n_u + 1) + i
            idx += [a, a + 1, b + 1, a, b + 1, b]
    return pos, [n] * len(pos), idx


def walls():
    """(name, material, [(origin, u, v)]) with u x v pointing into the room."""
    out = []
    for room, x0, x1 in (("a", -5.0, 0.0), ("b", 0.0, 5.0)):
        w = x1 - x0
        out.append((f"{room}_floor", "mirror", [([x0, 0.0, 5.0], [w, 0, 0], [0, 0, -10.0])]))
        out.append((f"{room}_ceiling", f"{room}_ceiling", [([x0, H, -5.0], [w, 0, 0], [0, 0, 10.0])]))
        out.append((f"{room}_north", f"{room}_north", [([x0, 0.0, -5.0], [w, 0, 0], [0, H, 0])]))
        out.append((f"{room}_south", f"{room}_south", [([x1, 0.0, 5.0], [-w, 0, 0], [0, H, 0])]))
    out.append(("a_west", "a_west", [([-5.0, 0.0, 5.0], [0, 0, -10.0], [0, H, 0])]))
    out.append(("b_east", "b_east", [([5.0, 0.0, -5.0], [0, 0, 10.0], [0, H, 0])]))
    # The dividing wall, either side of the doorway (|z| < 1.5).
    out.append(("a_east", "a_east", [([0.0, 0.0, -5.0], [0, 0, 3.5], [0, H, 0]), ([0.0, 0.0, 1.5], [0, 0, 3.5], [0, H, 0])]))
    out.append(("b_west", "b_west", [([0.0, 0.0, -1.5], [0, 0, -3.5], [0, H, 0]), ([0.0, 0.0, 5.0], [0, 0, -3.5], [0, H, 0])]))
    return out


SPHERE = ([-2.6, 0.75, -1.4], 0.7)


def sphere(centre, radius, rings=24, segments=48):
    """A UV sphere: (positions, normals, indices), counter-clockwise from outside."""
    pos, nrm, idx = [], [], []
    for i in range(rings + 1):
        th = math.pi * i / rings
        for j in range(segments + 1):
            ph = 2 * math.pi * j / segments
            n = [math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph)]
            nrm.append(n)
            pos.append([centre[k] + radius * n[k] for k in range(3)])
    for i in range(rings):
        for j in range(segments):
            a, b = i * (segments + 1) + j, (i + 1) * (segments + 1) + j
            idx += [a, a + 1, b, a + 1, b + 1, b]
    return pos, nrm, idx


def main():
    materials = [
        {"name": "mirror", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 1.0, "roughnessFactor": 0.0}},
        {"name": "chrome", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 1.0, "roughnessFactor": 0.0}},
    ]
    index = {"mirror": 0, "chrome": 1}
    for name, c in COLOURS.items():
        index[name] = len(materials)
        materials.append(
            {
                "name": name,
                "pbrMetallicRoughness": {"baseColorFactor": [0, 0, 0, 1], "metallicFactor": 0.0, "roughnessFactor": 1.0},
                "emissiveFactor": c,
                "extras": {"refllab": {"reflection": 0.0}},
            }
        )
    blob = bytearray()
    views, accessors, meshes, nodes = [], [], [], []
    geometry = []
    for name, mat, quads in walls():
        pos, nrm, idx = [], [], []
        for origin, u, v in quads:
            p, n, i = quad(origin, u, v)
            idx += [len(pos) + k for k in i]
            pos += p
            nrm += n
        geometry.append((name, mat, pos, nrm, idx))
    geometry.append(("a_sphere", "chrome", *sphere(*SPHERE)))
    for name, mat, pos, nrm, idx in geometry:
        attrs = {}
        for key, data in (("POSITION", pos), ("NORMAL", nrm)):
            off = len(blob)
            for vtx in data:
                blob += struct.pack("<3f", *vtx)
            views.append({"buffer": 0, "byteOffset": off, "byteLength": len(data) * 12, "target": 34962})
            acc = {"bufferView": len(views) - 1, "componentType": 5126, "count": len(data), "type": "VEC3"}
            if key == "POSITION":
                acc["min"] = [min(v[i] for v in data) for i in range(3)]
                acc["max"] = [max(v[i] for v in data) for i in range(3)]
            accessors.append(acc)
            attrs[key] = len(accessors) - 1
        off = len(blob)
        for i in idx:
            blob += struct.pack("<H", i)
        while len(blob) % 4:
            blob += b"\0"
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(idx) * 2, "target": 34963})
        accessors.append({"bufferView": len(views) - 1, "componentType": 5123, "count": len(idx), "type": "SCALAR"})
        meshes.append({"name": name, "primitives": [{"attributes": attrs, "indices": len(accessors) - 1, "material": index[mat]}]})
        nodes.append({"name": name, "mesh": len(meshes) - 1})
    for room, x0, x1 in (("a", -5.0, 0.0), ("b", 0.0, 5.0)):
        probe = {"box_min": [x0, 0.0, -5.0], "box_max": [x1, H, 5.0], "size": 128}
        nodes.append({"name": f"probe_{room}", "translation": [(x0 + x1) / 2, H / 2, 0.0], "extras": {"refllab": {"probe": probe}}})
    # Camera in room A looking through the doorway (+X), a little down at the floor.
    eye, target = [-4.7, 2.1, 1.9], [0.8, 0.35, -0.5]
    f = [target[i] - eye[i] for i in range(3)]
    ln = math.sqrt(sum(c * c for c in f))
    f = [c / ln for c in f]
    yaw = math.atan2(-f[0], -f[2])
    pitch = math.asin(f[1])
    qy = [0.0, math.sin(yaw / 2), 0.0, math.cos(yaw / 2)]
    qx = [math.sin(pitch / 2), 0.0, 0.0, math.cos(pitch / 2)]
    # q = qy * qx (yaw about world Y, then pitch about the camera's X).
    q = [
        qy[3] * qx[0] + qy[0] * qx[3] + qy[1] * qx[2] - qy[2] * qx[1],
        qy[3] * qx[1] - qy[0] * qx[2] + qy[1] * qx[3] + qy[2] * qx[0],
        qy[3] * qx[2] + qy[0] * qx[1] - qy[1] * qx[0] + qy[2] * qx[3],
        qy[3] * qx[3] - qy[0] * qx[0] - qy[1] * qx[1] - qy[2] * qx[2],
    ]
    nodes.append({"name": "camera", "camera": 0, "translation": eye, "rotation": q})
    gltf = {
        "asset": {"version": "2.0", "generator": "refllab tests/data/doorway.py: two rooms, a doorway, a probe per room"},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": 1.1, "znear": 0.05}}],
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(blob), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(blob)).decode()}],
    }
    with open("tests/data/doorway.gltf", "w") as out:
        json.dump(gltf, out, indent=1)
        out.write("\n")


if __name__ == "__main__":
    main()
