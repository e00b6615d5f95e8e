#!/usr/bin/env python3
"""Writes the process scenes of docs/SCENES.md#process-scenes: scenes/silo_{30,60,90}.json,
scenes/ball_mill.json, scenes/hopper_discharge.json, and scenes/ball_mill_lifters.stl (the
mill's lifter bars as a mesh: no longer used by the mill, whose lifters are prism objects
attached to the drum, but by scenes/cubes_on_edges.json and the mesh-edge tests).

Rerun after changing a parameter here: `python3 scripts/process_scenes.py`. The files it
writes are committed; this script is how they were made (geometry is computed, not typed).
"""
import json
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
SCENES = os.path.join(HERE, "..", "scenes")


def write(name, scene):
    with open(os.path.join(SCENES, name), "w") as f:
        json.dump(scene, f, indent=1)
        f.write("\n")


def r6(x):
    return round(x, 9)


# --- silos: 0.14 (x) x 0.05 (y) x 0.98 (z) m, slot orifice 0.04 x 0.05 m at z = 0.30 m
W, DEPTH, HEIGHT, ORIFICE, Z0 = 0.14, 0.05, 0.98, 0.04, 0.30


def silo(angle):
    """`angle`: the floor's angle from the vertical (the hopper half-angle), 90 = flat."""
    a, b = 0.5 * (W - ORIFICE), 0.5 * (W + ORIFICE)
    rise = 0.0 if angle >= 90 else a / math.tan(math.radians(angle))
    top = Z0 + rise
    left = [[a, 0, Z0], [a, DEPTH, Z0], [0, DEPTH, top], [0, 0, top]]
    right = [[b, 0, Z0], [W, 0, top], [W, DEPTH, top], [b, DEPTH, Z0]]
    hatch = [[a, 0, Z0], [b, 0, Z0], [b, DEPTH, Z0], [a, DEPTH, Z0]]
    pts = lambda v: [[r6(c) for c in p] for p in v]
    z_fill = top + 0.01
    return {
        "name": f"silo_{angle}",
        "description": (
            f"Quasi-2D silo discharge: 1,950 glass beads of 8 mm (2500 kg/m^3; linear spring k = 3.2e5 N/m, "
            f"e = 0.45, mu = 0.30 against each other and the walls) settle in a silo 0.14 x 0.05 x 0.98 m whose "
            f"floor makes {angle} degrees with the vertical ({'flat' if angle >= 90 else 'a V of two inclined polygons'}) "
            f"down to a 4 cm slot orifice at z = 0.30 m. The hatch closing the orifice is removed at t = 0.6 s; "
            f"beads that fall below z = 0.20 m are removed by the sink and counted. Made by scripts/process_scenes.py."
        ),
        "gravity": [0.0, 0.0, -9.81],
        "dt": 1e-5,
        "duration": 3.0,
        "output_interval": 0.05,
        "monitor_interval": 0.005,
        "integrator": "symplectic_euler",
        "materials": [{"name": "glass", "density": 2500.0}, {"name": "steel", "density": 7800.0}],
        "particle_types": [{"name": "bead8", "shape": "sphere", "radius": 0.004, "material": "glass"}],
        "interactions": [
            {"materials": ["glass", "glass"], "stiffness": 3.2e5, "restitution": 0.45, "friction": 0.30},
            {"materials": ["glass", "steel"], "stiffness": 3.2e5, "restitution": 0.45, "friction": 0.30},
        ],
        "walls": [
            {"kind": "plane", "point": [0.0, 0.0, 0.0], "normal": [1.0, 0.0, 0.0], "material": "steel"},
            {"kind": "plane", "point": [W, 0.0, 0.0], "normal": [-1.0, 0.0, 0.0], "material": "steel"},
            {"kind": "plane", "point": [0.0, 0.0, 0.0], "normal": [0.0, 1.0, 0.0], "material": "steel"},
            {"kind": "plane", "point": [0.0, DEPTH, 0.0], "normal": [0.0, -1.0, 0.0], "material": "steel"},
            {"kind": "plane", "point": [0.0, 0.0, HEIGHT], "normal": [0.0, 0.0, -1.0], "material": "steel"},
        ],
        "objects": [
            {"kind": "polygon", "name": "floor_left", "vertices": pts(left), "material": "steel"},
            {"kind": "polygon", "name": "floor_right", "vertices": pts(right), "material": "steel"},
            {"kind": "polygon", "name": "hatch", "vertices": pts(hatch), "material": "steel", "t_off": 0.6},
        ],
        "sinks": [{"kind": "plane", "name": "outlet", "point": [0.0, 0.0, 0.20], "normal": [0.0, 0.0, 1.0]}],
        "fill": [
            {"kind": "lattice", "particle_type": "bead8", "count": 1950,
             "min": [0.001, 0.001, r6(z_fill)], "max": [W - 0.001, DEPTH - 0.001, HEIGHT - 0.01],
             "spacing": 0.0088, "jitter": 0.3, "seed": 30 + angle},
        ],
    }


for angle in (30, 60, 90):
    write(f"silo_{angle}.json", silo(angle))

# --- ball mill: drum 0.90 m diameter, 0.151 m long, axis along y, 8 lifters 4 x 4 cm, 22 rpm
R, L, LIFTER, RPM = 0.45, 0.151, 0.04, 22.0


def lifter_triangles():
    """Three faces (two sides and the top) of each lifter bar, as triangles facing out of
    the bar (into the drum). Bars run the drum's full length; their base is sunk 5 mm into
    the shell so no gap opens between bar and wall."""
    tris = []
    for k in range(8):
        phi = math.radians(22.5 + 45.0 * k)
        er = (math.cos(phi), math.sin(phi))  # radial (x, z)
        et = (-math.sin(phi), math.cos(phi))  # tangential (x, z)
        h = 0.5 * LIFTER

        def p(r, t, y):
            return (r * er[0] + t * et[0], y, r * er[1] + t * et[1])

        r_in, r_out = R - LIFTER, R + 0.005
        # Top face (normal -er), side at t = +h (normal +et), side at t = -h (normal -et).
        faces = [
            [p(r_in, -h, 0), p(r_in, h, 0), p(r_in, h, L), p(r_in, -h, L)],
            [p(r_in, h, 0), p(r_out, h, 0), p(r_out, h, L), p(r_in, h, L)],
            [p(r_out, -h, 0), p(r_in, -h, 0), p(r_in, -h, L), p(r_out, -h, L)],
        ]
        normals = [(-er[0], 0, -er[1]), (et[0], 0, et[1]), (-et[0], 0, -et[1])]
        for quad, n in zip(faces, normals):
            for tri in ([quad[0], quad[1], quad[2]], [quad[0], quad[2], quad[3]]):
                a, b, c = tri
                u = [b[i] - a[i] for i in range(3)]
                v = [c[i] - a[i] for i in range(3)]
                cr = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
                if sum(cr[i] * n[i] for i in range(3)) < 0:
                    tri = [a, c, b]
                tris.append((n, tri))
    return tris


def lifter_prisms():
    """The same 8 bars as closed prisms attached to the drum: the bar's cross-section at
    y = 0 (the corners of lifter_triangles) extruded along the drum's length. The bottom
    face (5 mm outside the shell) and the end faces (on the caps) face out of the drum,
    where no ball comes."""
    out = []
    for k in range(8):
        phi = math.radians(22.5 + 45.0 * k)
        er = (math.cos(phi), math.sin(phi))
        et = (-math.sin(phi), math.cos(phi))
        h = 0.5 * LIFTER

        def p(r, t):
            return [r * er[0] + t * et[0], 0.0, r * er[1] + t * et[1]]

        r_in, r_out = R - LIFTER, R + 0.005
        out.append({"kind": "prism", "name": f"lifter{k}", "vertices": [p(r_in, -h), p(r_in, h), p(r_out, h), p(r_out, -h)],
                    "extrude": [0.0, L, 0.0], "material": "liner", "attach_to": "drum"})
    return out


with open(os.path.join(SCENES, "ball_mill_lifters.stl"), "w") as f:
    f.write("solid lifters\n")
    for n, tri in lifter_triangles():
        f.write(f"  facet normal {n[0]:.9e} {n[1]:.9e} {n[2]:.9e}\n    outer loop\n")
        for v in tri:
            f.write(f"      vertex {v[0]:.9e} {v[1]:.9e} {v[2]:.9e}\n")
        f.write("    endloop\n  endfacet\n")
    f.write("endsolid lifters\n")

# 242 balls: the lowest points of a square grid (5.5 cm) inside r <= 0.375 m, two layers in y.
spots = []
n_side = 15
for i in range(-n_side, n_side + 1):
    for j in range(-n_side, n_side + 1):
        x, z = 0.055 * i, 0.055 * j
        if math.hypot(x, z) <= 0.375:
            spots.append((z, x))
spots.sort()
balls = []
for z, x in spots[:121]:
    for y in (0.0375, 0.1135):
        balls.append({"particle_type": "ball", "position": [r6(x), y, r6(z)]})
write("ball_mill.json", {
    "name": "ball_mill",
    "description": (
        "Ball mill: 242 steel balls of 5 cm (8000 kg/m^3; linear spring k = 4e7 N/m; e = 0.725 and mu = 0.25 "
        "ball-ball, e = 0.80 and mu = 0.30 ball-wall) in a drum of 0.90 m diameter and 0.151 m length (axis y, "
        "both ends closed) with 8 square lifter bars of 4 x 4 cm along its length, turning at 22 rpm. Each "
        "lifter is a prism object (its cross-section extruded along the drum, 4 cm high, sunk 5 mm into the shell) "
        "attached to the drum, so it turns with it. dt = 1e-5 s; two revolutions. objects.csv and summary.json give "
        "the drive power of the drum and each lifter per revolution. Made by scripts/process_scenes.py."
    ),
    "gravity": [0.0, 0.0, -9.81],
    "dt": 1e-5,
    "duration": 5.46,
    "output_interval": 0.05,
    "monitor_interval": 0.001,
    "integrator": "symplectic_euler",
    "materials": [{"name": "ball_steel", "density": 8000.0}, {"name": "liner", "density": 7800.0}],
    "particle_types": [{"name": "ball", "shape": "sphere", "radius": 0.025, "material": "ball_steel"}],
    "interactions": [
        {"materials": ["ball_steel", "ball_steel"], "stiffness": 4e7, "restitution": 0.725, "friction": 0.25},
        {"materials": ["ball_steel", "liner"], "stiffness": 4e7, "restitution": 0.80, "friction": 0.30},
    ],
    "objects": [
        {"kind": "cylinder", "name": "drum", "base": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "length": L,
         "radius": R, "caps": "both", "material": "liner",
         "rotation": {"axis_point": [0.0, 0.0, 0.0], "axis": [0.0, 1.0, 0.0], "rpm": RPM}},
    ] + lifter_prisms(),
    "fill": [{"kind": "explicit", "particles": balls}],
})

# --- conical hopper: cone from a 5 cm orifice (z = 0) to 0.20 m diameter at z = 0.14 m,
# a cylinder above; a hatch under the orifice until t = 0.5 s; a sink plane at z = -0.1 m.
write("hopper_discharge.json", {
    "name": "hopper_discharge",
    "description": (
        "Conical hopper discharge: 1,500 glass beads of 8 mm (2500 kg/m^3, k = 3.2e5 N/m, e = 0.45, mu = 0.30) "
        "in a cone from a 5 cm orifice at z = 0 to 0.20 m diameter at z = 0.14 m (half-angle 28.2 degrees) under "
        "a cylinder of 0.20 m diameter. A square hatch under the orifice is removed at t = 0.5 s; beads below "
        "z = -0.1 m are removed by the sink. Made by scripts/process_scenes.py."
    ),
    "gravity": [0.0, 0.0, -9.81],
    "dt": 1e-5,
    "duration": 2.5,
    "output_interval": 0.05,
    "monitor_interval": 0.005,
    "integrator": "symplectic_euler",
    "materials": [{"name": "glass", "density": 2500.0}, {"name": "steel", "density": 7800.0}],
    "particle_types": [{"name": "bead8", "shape": "sphere", "radius": 0.004, "material": "glass"}],
    "interactions": [
        {"materials": ["glass", "glass"], "stiffness": 3.2e5, "restitution": 0.45, "friction": 0.30},
        {"materials": ["glass", "steel"], "stiffness": 3.2e5, "restitution": 0.45, "friction": 0.30},
    ],
    "objects": [
        {"kind": "cone", "name": "cone", "base": [0.0, 0.0, 0.0], "axis": [0.0, 0.0, 1.0], "length": 0.14,
         "radius_start": 0.025, "radius_end": 0.10, "material": "steel"},
        {"kind": "cylinder", "name": "bin", "base": [0.0, 0.0, 0.14], "axis": [0.0, 0.0, 1.0], "length": 0.4,
         "radius": 0.10, "material": "steel"},
        {"kind": "polygon", "name": "hatch", "vertices": [[-0.04, -0.04, 0.0], [0.04, -0.04, 0.0], [0.04, 0.04, 0.0],
                                                           [-0.04, 0.04, 0.0]], "material": "steel", "t_off": 0.5},
    ],
    "sinks": [{"kind": "plane", "name": "outlet", "point": [0.0, 0.0, -0.1], "normal": [0.0, 0.0, 1.0]}],
    "fill": [
        {"kind": "lattice", "particle_type": "bead8", "count": 1500,
         "min": [-0.07, -0.07, 0.15], "max": [0.07, 0.07, 0.5], "spacing": 0.0088, "jitter": 0.3, "seed": 5},
    ],
})
print("wrote silo_30/60/90.json, ball_mill.json, ball_mill_lifters.stl, hopper_discharge.json")
