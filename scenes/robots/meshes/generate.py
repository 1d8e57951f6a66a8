#!/usr/bin/env python3
"""Writes Gantry's generated mesh fixtures (run from anywhere; standard
library only; the output is deterministic):

- lwr4/*.stl: triangle meshes of the LWR4-like arm's links (binary STL,
  about 15k triangles in all), lumpy capsules (radius 0.06 m, with a 3 %
  six-lobed ripple, so not convex) over the same spans as the capsules of
  ../lwr4.urdf, in each link's frame; the base a cylinder of radius 0.07 m;
- ../lwr4_mesh.urdf: lwr4.urdf with these meshes as collision geometry;
- fixtures/cube.{stl,obj,dae} and fixtures/cube_ascii.stl: one unit cube
  (12 triangles, corners at 0 and 1) in each format, for the loader tests.
"""
import math
import os
import re
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
SEGMENTS = 40  # around the axis
CAP_RINGS = 9  # per hemisphere
BANDS = 6  # along the cylindrical part


def ripple(theta):
    return 1.0 + 0.03 * math.sin(6.0 * theta)


def capsule(radius, center_z, half_length):
    """Vertices and triangles of a lumpy capsule along z."""
    rings = []  # (z, ring radius factor) from bottom pole to top pole
    for i in range(1, CAP_RINGS + 1):  # bottom cap, skipping the pole
        phi = -math.pi / 2 + math.pi / 2 * i / CAP_RINGS
        rings.append((center_z - half_length + radius * math.sin(phi), math.cos(phi)))
    for i in range(1, BANDS):
        rings.append((center_z - half_length + 2 * half_length * i / BANDS, 1.0))
    for i in range(0, CAP_RINGS):  # top cap, skipping the pole
        phi = math.pi / 2 * i / CAP_RINGS
        rings.append((center_z + half_length + radius * math.sin(phi), math.cos(phi)))
    vertices = [(0.0, 0.0, center_z - half_length - radius)]
    for z, factor in rings:
        for s in range(SEGMENTS):
            theta = 2 * math.pi * s / SEGMENTS
            r = radius * factor * ripple(theta)
            vertices.append((r * math.cos(theta), r * math.sin(theta), z))
    vertices.append((0.0, 0.0, center_z + half_length + radius))
    return vertices, close_rings(len(rings), len(vertices))


def cylinder(radius, z0, z1):
    """Vertices and triangles of a cylinder along z with flat caps."""
    rings = [(z0, f) for f in (0.25, 0.5, 0.75)]
    rings += [(z0 + (z1 - z0) * i / 20, 1.0) for i in range(21)]
    rings += [(z1, f) for f in (0.75, 0.5, 0.25)]
    vertices = [(0.0, 0.0, z0)]
    for z, f in rings:
        for s in range(SEGMENTS):
            theta = 2 * math.pi * s / SEGMENTS
            vertices.append((radius * f * math.cos(theta), radius * f * math.sin(theta), z))
    vertices.append((0.0, 0.0, z1))
    return vertices, close_rings(len(rings), len(vertices))


def close_rings(ring_count, vertex_count):
    """Triangles (outward, counter-clockwise) of a pole, rings, pole mesh."""
    n, top = SEGMENTS, vertex_count - 1
    ring = lambda r, s: 1 + r * n + s % n
    triangles = [(0, ring(0, s + 1), ring(0, s)) for s in range(n)]
    for r in range(ring_count - 1):
        for s in range(n):
            a, b, c, d = ring(r, s), ring(r, s + 1), ring(r + 1, s + 1), ring(r + 1, s)
            triangles += [(a, b, c), (a, c, d)]
    triangles += [(top, ring(ring_count - 1, s), ring(ring_count - 1, s + 1)) for s in range(n)]
    return triangles


def normal(a, b, c):
    u = [b[i] - a[i] for i in range(3)]
    v = [c[i] - a[i] for i in range(3)]
    n = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    length = math.sqrt(sum(x * x for x in n)) or 1.0
    return tuple(x / length for x in n)


def write_binary_stl(path, vertices, triangles):
    with open(path, "wb") as f:
        f.write(b"Gantry generated mesh".ljust(80, b" "))
        f.write(struct.pack("<I", len(triangles)))
        for t in triangles:
            a, b, c = (vertices[i] for i in t)
            f.write(struct.pack("<12fH", *normal(a, b, c), *a, *b, *c, 0))


CUBE_VERTICES = [(x, y, z) for z in (0.0, 1.0) for y in (0.0, 1.0) for x in (0.0, 1.0)]
CUBE_TRIANGLES = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4),
                  (2, 6, 3), (3, 6, 7), (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5)]


def write_cube_fixtures(folder):
    os.makedirs(folder, exist_ok=True)
    v, t = CUBE_VERTICES, CUBE_TRIANGLES
    write_binary_stl(os.path.join(folder, "cube.stl"), v, t)
    with open(os.path.join(folder, "cube_ascii.stl"), "w") as f:
        f.write("solid cube\n")
        for tri in t:
            a, b, c = (v[i] for i in tri)
            f.write(" facet normal %g %g %g\n  outer loop\n" % normal(a, b, c))
            for p in (a, b, c):
                f.write("   vertex %g %g %g\n" % p)
            f.write("  endloop\n endfacet\n")
        f.write("endsolid cube\n")
    with open(os.path.join(folder, "cube.obj"), "w") as f:
        f.write("# unit cube\n")
        f.writelines("v %g %g %g\n" % p for p in v)
        f.writelines("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in t)
    positions = " ".join("%g %g %g" % p for p in v)
    indices = " ".join("%d %d %d" % tri for tri in t)
    with open(os.path.join(folder, "cube.dae"), "w") as f:
        f.write(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="cube" name="cube"><mesh>
      <source id="cube-positions">
        <float_array id="cube-positions-array" count="24">{positions}</float_array>
        <technique_common><accessor source="#cube-positions-array" count="8" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="cube-vertices"><input semantic="POSITION" source="#cube-positions"/></vertices>
      <triangles count="12"><input semantic="VERTEX" source="#cube-vertices" offset="0"/><p>{indices}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="scene"><node id="cube-node"><instance_geometry url="#cube"/></node></visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
""")


def main():
    urdf = open(os.path.join(HERE, "..", "lwr4.urdf")).read()
    folder = os.path.join(HERE, "lwr4")
    os.makedirs(folder, exist_ok=True)
    total = 0

    total_links = 0
    link_re = re.compile(r'(<link name="(\w+)">)(.*?)(<collision><origin xyz="0 0 ([\d.]+)"/><geometry>(.*?)</geometry></collision>)', re.S)

    def swap(m):
        nonlocal total, total_links
        head, link, between, z, geometry = m.group(1), m.group(2), m.group(3), float(m.group(5)), m.group(6)
        capsule_match = re.search(r'<capsule radius="([\d.]+)" length="([\d.]+)"/>', geometry)
        if capsule_match:
            r, length = float(capsule_match.group(1)), float(capsule_match.group(2))
            vertices, triangles = capsule(r, z, length / 2)
        else:
            cyl = re.search(r'<cylinder radius="([\d.]+)" length="([\d.]+)"/>', geometry)
            r, length = float(cyl.group(1)), float(cyl.group(2))
            vertices, triangles = cylinder(r, z - length / 2, z + length / 2)
        write_binary_stl(os.path.join(folder, f"{link}.stl"), vertices, triangles)
        total += len(triangles)
        total_links += 1
        return (f'{head}{between}<collision><geometry>'
                f'<mesh filename="meshes/lwr4/{link}.stl"/></geometry></collision>')

    meshed = link_re.sub(swap, urdf)
    meshed = meshed.replace('<robot name="lwr4">', '<robot name="lwr4_mesh">')
    meshed = meshed.replace("<!-- A 7-DOF KUKA LWR4-like arm written for Gantry.",
                            "<!-- GENERATED by meshes/generate.py from lwr4.urdf: the same arm with triangle-mesh\n"
                            "     collision geometry (meshes/lwr4/*.stl, %d triangles in all).\n"
                            "     A 7-DOF KUKA LWR4-like arm written for Gantry." % total)
    with open(os.path.join(HERE, "..", "lwr4_mesh.urdf"), "w") as f:
        f.write(meshed)
    write_cube_fixtures(os.path.join(HERE, "fixtures"))
    print(f"{total_links} link meshes, {total} triangles; cube fixtures written")


if __name__ == "__main__":
    main()
