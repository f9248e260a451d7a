#!/usr/bin/env python3
"""Writes the peer-comparison room twice, from one description: room.gltf for
refllab and godot/ (a Godot 3 GLES2 project with a box-projected
ReflectionProbe) for the peer. A 10 x 4 x 10 m box room, five flat-coloured
walls (four sides and the ceiling), a metallic roughness-0 floor, two
untextured boxes, one directional light, one probe whose box is the room, the
camera at (0, 1.7, 4.5) looking down -Z. Run: python3 make_room.py (no deps)."""
import base64, json, os, struct

HERE = os.path.dirname(os.path.abspath(__file__))
ROOM = ((-5.0, 0.0, -5.0), (5.0, 4.0, 5.0))
CAPTURE = (0.0, 1.5, 0.0)
CAMERA = (0.0, 1.7, 4.5)
PITCH = -0.12  # radians, a little down
YFOV = 1.0
LIGHT_DIR_QUAT = tuple(c / 0.99**0.5 for c in (-0.5, 0.3, 0.1, 0.8))  # turns the light (along -Z) down and across
WALLS = {  # name: (centre, normal into the room, half_u, half_v, colour)
    "wall_north": ((0, 2, -5), (0, 0, 1), (5, 0, 0), (0, 2, 0), (0.8, 0.1, 0.1)),
    "wall_south": ((0, 2, 5), (0, 0, -1), (-5, 0, 0), (0, 2, 0), (0.1, 0.6, 0.1)),
    "wall_west": ((-5, 2, 0), (1, 0, 0), (0, 0, 5), (0, 2, 0), (0.1, 0.2, 0.8)),
    "wall_east": ((5, 2, 0), (-1, 0, 0), (0, 0, -5), (0, 2, 0), (0.9, 0.8, 0.1)),
    "ceiling": ((0, 4, 0), (0, -1, 0), (5, 0, 0), (0, 0, -5), (0.9, 0.9, 0.9)),
}
FLOOR = ((0, 0, 0), (0, 1, 0), (5, 0, 0), (0, 0, 5), (0.9, 0.9, 0.9))
BOXES = {"box_orange": ((-1.8, 0.5, -1.5), (0.5, 0.5, 0.5), (1.0, 0.5, 0.0)), "box_teal": ((1.6, 0.75, -2.5), (0.6, 0.75, 0.6), (0.0, 0.6, 0.6))}


def quad(c, n, u, v):
    pos = [[c[i] + su * u[i] + sv * v[i] for i in range(3)] for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    # Counter-clockwise seen from the side the normal points to.
    cross = [u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]]
    idx = [0, 1, 2, 0, 2, 3] if sum(cross[i] * n[i] for i in range(3)) > 0 else [0, 2, 1, 0, 3, 2]
    return pos, [list(n)] * 4, idx


def cuboid(c, h):
    pos, nor, idx = [], [], []
    for axis in range(3):
        for sign in (-1, 1):
            n = [0, 0, 0]
            n[axis] = sign
            u = [0, 0, 0]
            v = [0, 0, 0]
            u[(axis + 1) % 3] = h[(axis + 1) % 3]
            v[(axis + 2) % 3] = h[(axis + 2) % 3]
            centre = list(c)
            centre[axis] += sign * h[axis]
            p, q, i = quad(centre, n, u, v)
            idx += [len(pos) + k for k in i]
            pos += p
            nor += q
    return pos, nor, idx


def gltf():
    buf = bytearray()
    views, accessors, meshes, nodes, materials = [], [], [], [], []

    def add(data, fmt, target, count, kind, mn=None, mx=None):
        while len(buf) % 4:
            buf.append(0)
        off = len(buf)
        buf.extend(b"".join(struct.pack(fmt, *x) if isinstance(x, (list, tuple)) else struct.pack(fmt, x) for x in data))
        views.append({"buffer": 0, "byteOffset": off, "byteLength": len(buf) - off, "target": target})
        a = {"bufferView": len(views) - 1, "componentType": 5126 if "f" in fmt else 5125, "count": count, "type": kind}
        if mn is not None:
            a["min"], a["max"] = mn, mx
        accessors.append(a)
        return len(accessors) - 1

    def mesh(name, geom, colour, metallic, roughness):
        pos, nor, idx = geom
        materials.append({"name": name, "pbrMetallicRoughness": {"baseColorFactor": list(colour) + [1.0], "metallicFactor": metallic, "roughnessFactor": roughness}})
        p = add(pos, "<3f", 34962, len(pos), "VEC3", [min(x[i] for x in pos) for i in range(3)], [max(x[i] for x in pos) for i in range(3)])
        n = add(nor, "<3f", 34962, len(nor), "VEC3")
        i = add(idx, "<I", 34963, len(idx), "SCALAR")
        meshes.append({"name": name, "primitives": [{"attributes": {"POSITION": p, "NORMAL": n}, "indices": i, "material": len(materials) - 1}]})
        nodes.append({"name": name, "mesh": len(meshes) - 1})

    for name, (c, n, u, v, col) in WALLS.items():
        mesh(name, quad(c, n, u, v), col, 0.0, 0.9)
    mesh("floor_mirror", quad(*FLOOR[:4]), FLOOR[4], 1.0, 0.0)
    for name, (c, h, col) in BOXES.items():
        mesh(name, cuboid(c, h), col, 0.0, 0.5)
    import math
    cam_q = [math.sin(PITCH / 2), 0.0, 0.0, math.cos(PITCH / 2)]
    nodes.append({"name": "camera", "camera": 0, "translation": list(CAMERA), "rotation": cam_q})
    nodes.append({"name": "sun", "rotation": list(LIGHT_DIR_QUAT), "extensions": {"KHR_lights_punctual": {"light": 0}}})
    nodes.append({"name": "probe", "translation": list(CAPTURE), "extras": {"refllab": {"probe": {"box_min": list(ROOM[0]), "box_max": list(ROOM[1]), "size": 256}}}})
    doc = {
        "asset": {"version": "2.0", "generator": "refllab tests/data/peer_room/make_room.py: the Godot peer's room"},
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "color": [1.0, 0.97, 0.9], "intensity": 3.0}]}},
        "scene": 0,
        "scenes": [{"nodes": list(range(len(nodes)))}],
        "nodes": nodes,
        "cameras": [{"type": "perspective", "perspective": {"yfov": YFOV, "znear": 0.05, "zfar": 100.0, "aspectRatio": 16 / 9}}],
        "meshes": meshes,
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": len(buf), "uri": "data:application/octet-stream;base64," + base64.b64encode(bytes(buf)).decode()}],
    }
    with open(os.path.join(HERE, "room.gltf"), "w") as f:
        json.dump(doc, f, indent=1)


def godot():
    d = os.path.join(HERE, "godot")
    os.makedirs(d, exist_ok=True)
    with open(os.path.join(d, "project.godot"), "w") as f:
        f.write('config_version=4\n\n[application]\nconfig/name="refllab peer room"\nrun/main_scene="res://room.tscn"\n\n'
                '[display]\nwindow/size/width=1280\nwindow/size/height=720\nwindow/vsync/use_vsync=false\n\n'
                '[rendering]\nquality/driver/driver_name="GLES2"\nquality/driver/fallback_to_gles2=true\n'
                'environment/default_clear_color=Color( 0, 0, 0, 1 )\n')
    res, sub, body = [], [], []
    n = 0

    def material(col, metallic, roughness):
        nonlocal n
        n += 1
        sub.append(f'[sub_resource type="SpatialMaterial" id={n}]\nalbedo_color = Color( {col[0]}, {col[1]}, {col[2]}, 1 )\nmetallic = {metallic}\nroughness = {roughness}\n')
        return n

    def plane(name, c, nrm, u, v, col, metallic, roughness):
        # A thin axis-aligned box behind the plane: no facing to get wrong.
        nonlocal n
        m = material(col, metallic, roughness)
        n += 1
        t = 0.02
        size = [2 * abs(u[i]) + 2 * abs(v[i]) + (t if nrm[i] else 0) for i in range(3)]
        centre = [c[i] - nrm[i] * t / 2 for i in range(3)]
        sub.append(f'[sub_resource type="CubeMesh" id={n}]\nsize = Vector3( {size[0]}, {size[1]}, {size[2]} )\n')
        body.append(f'[node name="{name}" type="MeshInstance" parent="."]\ntransform = Transform( 1, 0, 0, 0, 1, 0, 0, 0, 1, {centre[0]}, {centre[1]}, {centre[2]} )\nmesh = SubResource( {n} )\nmaterial/0 = SubResource( {m} )\n')

    for name, (c, nrm, u, v, col) in WALLS.items():
        plane(name, c, nrm, u, v, col, 0.0, 0.9)
    plane("floor_mirror", *FLOOR, 1.0, 0.0)
    for name, (c, h, col) in BOXES.items():
        m = material(col, 0.0, 0.5)
        n += 1
        sub.append(f'[sub_resource type="CubeMesh" id={n}]\nsize = Vector3( {2*h[0]}, {2*h[1]}, {2*h[2]} )\n')
        body.append(f'[node name="{name}" type="MeshInstance" parent="."]\ntransform = Transform( 1, 0, 0, 0, 1, 0, 0, 0, 1, {c[0]}, {c[1]}, {c[2]} )\nmesh = SubResource( {n} )\nmaterial/0 = SubResource( {m} )\n')
    import math
    cp, sp = math.cos(PITCH), math.sin(PITCH)
    body.append(f'[node name="camera" type="Camera" parent="."]\ntransform = Transform( 1, 0, 0, 0, {cp}, {-sp}, 0, {sp}, {cp}, {CAMERA[0]}, {CAMERA[1]}, {CAMERA[2]} )\nfov = {math.degrees(YFOV)}\nnear = 0.05\nfar = 100.0\ncurrent = true\n')
    x, y, z, w = LIGHT_DIR_QUAT
    r = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    cols = ", ".join(f"{r[i][0]}, {r[i][1]}, {r[i][2]}" for i in range(3))
    body.append(f'[node name="sun" type="DirectionalLight" parent="."]\ntransform = Transform( {cols}, 0, 3, 0 )\nlight_color = Color( 1, 0.97, 0.9, 1 )\nlight_energy = 3.0\n')
    centre = [(ROOM[0][i] + ROOM[1][i]) / 2 for i in range(3)]
    ext = [(ROOM[1][i] - ROOM[0][i]) / 2 for i in range(3)]
    off = [CAPTURE[i] - centre[i] for i in range(3)]
    body.append(f'[node name="probe" type="ReflectionProbe" parent="."]\ntransform = Transform( 1, 0, 0, 0, 1, 0, 0, 0, 1, {centre[0]}, {centre[1]}, {centre[2]} )\n'
                f'update_mode = 0\nextents = Vector3( {ext[0]}, {ext[1]}, {ext[2]} )\norigin_offset = Vector3( {off[0]}, {off[1]}, {off[2]} )\nbox_projection = true\ninterior_enable = true\n')
    with open(os.path.join(d, "room.tscn"), "w") as f:
        f.write(f'[gd_scene load_steps={n + 2} format=2]\n\n[ext_resource path="res://bench.gd" type="Script" id=1]\n\n')
        f.write("\n".join(sub) + "\n")
        f.write('[node name="room" type="Spatial"]\nscript = ExtResource( 1 )\n\n')
        f.write("\n".join(body))
    with open(os.path.join(d, "bench.gd"), "w") as f:
        f.write('''# Frame timing for the peer comparison: after WARMUP frames, the wall time
# of each of FRAMES frames (OS ticks between _process calls, vsync off), then
# the median and the 10th/90th percentiles, printed on one line, and quit.
extends Spatial

const WARMUP = 30
const FRAMES = 120
var frame = 0
var last = 0
var times = []

func _process(_delta):
\tvar now = OS.get_ticks_usec()
\tif frame > WARMUP:
\t\ttimes.append((now - last) / 1000.0)
\tlast = now
\tframe += 1
\tif times.size() >= FRAMES:
\t\ttimes.sort()
\t\tvar n = times.size()
\t\tprint("godot frame ms: median %.2f p10 %.2f p90 %.2f n %d driver %s" % [times[n / 2], times[n / 10], times[n * 9 / 10], n, OS.get_current_video_driver()])
\t\tif OS.get_environment("PEER_SHOT") != "":
\t\t\tget_viewport().get_texture().get_data().save_png(OS.get_environment("PEER_SHOT"))
\t\tget_tree().quit()
''')


if __name__ == "__main__":
    gltf()
    godot()
