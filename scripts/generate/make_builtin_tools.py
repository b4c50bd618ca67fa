"""
Write the built-in tool files (lifespan_tools/data/tools/*.yaml) from rod layouts.

Each tool is a frame of rectangular rods (convex regions with their own thickness). Every
re-entrant corner of the rods' union gets a fillet of radius FILLET_M, written as a fan of
small convex triangles from the corner to the arc, so the files keep to the schema (convex
regions) while the FEA does not see sharp re-entrant corners, whose stress is singular and
would make the RUL depend on the mesh. The notched variants add V-notches as cutouts (the
notch tips are meant to concentrate stress and get no fillet).

Run from the repository root: python scripts/generate/make_builtin_tools.py [OUT_DIR]
"""

import math
import pathlib
import sys

import numpy as np
from shapely.geometry import box, Point, Polygon
from shapely.ops import unary_union

OUT = (pathlib.Path(__file__).resolve().parents[2] / 'ros_ws' / 'src' / 'lifespan_tools'
       / 'lifespan_tools' / 'data' / 'tools')
FILLET_M = 0.004            # fillet radius, m (smaller where an edge is short)
FAN = 12
MOUNT_Y = (-0.020, 0.020)   # the clamp covers the handle's width over this span of y, m

# name: (description, default thickness, [(label, xmin, ymin, xmax, ymax, thickness)])
TOOLS = {
    'tool1': ('Tool1: a broad handle with a rectangular top section (a frame), narrower at '
              'the bottom and right sides.', 0.006, [
                  ('handle', -0.020, -0.020, 0.020, 0.060, None),
                  ('bottom rod (narrow)', -0.060, 0.060, 0.060, 0.066, None),
                  ('left rod', -0.060, 0.060, -0.046, 0.170, None),
                  ('right rod (narrow)', 0.054, 0.060, 0.060, 0.170, None),
                  ('top rod', -0.060, 0.156, 0.060, 0.170, None)]),
    'tool2': ('Tool2: a broad handle with a rectangular top section (a frame), narrower at '
              'the upper and right sides.', 0.006, [
                  ('handle', -0.020, -0.020, 0.020, 0.060, None),
                  ('bottom rod', -0.060, 0.060, 0.060, 0.074, None),
                  ('left rod', -0.060, 0.060, -0.046, 0.170, None),
                  ('right rod (narrow)', 0.054, 0.060, 0.060, 0.170, None),
                  ('top rod (narrow)', -0.060, 0.164, 0.060, 0.170, None)]),
    'tool3': ('Tool3: a double-T (a top and a bottom cross-bar joined by a stem) with the '
              'handle offset from the stem axis.', 0.006, [
                  ('handle', -0.015, -0.020, 0.015, 0.060, None),
                  ('bottom bar', -0.085, 0.060, 0.020, 0.072, None),
                  ('stem', -0.040, 0.072, -0.028, 0.156, None),
                  ('top bar', -0.105, 0.156, 0.035, 0.170, None)]),
    'tool4': ('Tool4: an inverted F (a spine with a long arm at its far end and a short arm '
              'halfway, both to the -x side) with a thicker handle region.', 0.005, [
                  ('handle', -0.015, -0.020, 0.015, 0.070, 0.010),
                  ('spine', -0.007, 0.070, 0.007, 0.170, None),
                  ('long arm', -0.090, 0.156, -0.007, 0.170, None),
                  ('short arm', -0.055, 0.110, -0.007, 0.120, None)]),
}


def fillets(rods, default_t):
    """Convex fan triangles filling every re-entrant corner of the rods' union."""
    union = unary_union([box(*r[1:5]) for r in rods])
    out = []
    rings = [union.exterior] + list(union.interiors)
    for ring in rings:
        pts = np.asarray(ring.coords)[:-1]
        n = len(pts)
        for i in range(n):
            v, prev, nxt = pts[i], pts[i - 1], pts[(i + 1) % n]
            d1 = (prev - v) / np.linalg.norm(prev - v)
            d2 = (nxt - v) / np.linalg.norm(nxt - v)
            bis = d1 + d2
            if np.linalg.norm(bis) < 1e-9:
                continue
            bis /= np.linalg.norm(bis)
            probe = Point(*(v + 1e-4 * bis))
            if union.contains(probe):
                continue   # convex corner: the wedge between the edges is material
            half = 0.5 * math.acos(float(np.clip(np.dot(d1, d2), -1.0, 1.0)))
            # The radius shrinks where an edge is short, so fillets never overlap.
            shortest = min(np.linalg.norm(prev - v), np.linalg.norm(nxt - v))
            radius = min(FILLET_M, 0.45 * shortest * math.tan(half))
            tan_len = radius / math.tan(half)
            centre = v + bis * radius / math.sin(half)
            t1, t2 = v + d1 * tan_len, v + d2 * tan_len
            a1 = math.atan2(*(t1 - centre)[::-1])
            a2 = math.atan2(*(t2 - centre)[::-1])
            da = (a2 - a1 + math.pi) % (2 * math.pi) - math.pi
            angles = a1 + da * np.arange(FAN + 1) / FAN
            arc = [centre + radius * np.array([math.cos(a), math.sin(a)]) for a in angles]
            touching = [r[5] or default_t for r in rods
                        if box(*r[1:5]).buffer(1e-9).contains(Point(*v))]
            thickness = min(touching) if touching else default_t
            for a, b in zip(arc[:-1], arc[1:]):
                tri = Polygon([tuple(v), tuple(a), tuple(b)])
                if tri.area > 1e-12:
                    out.append((tri, thickness))
    return out


def notches(edge, start, stop, fixed, inward, step=0.015, half=0.0012, depth=0.0015):
    """V-notch cutouts along a horizontal ('h') or vertical ('v') outer edge."""
    out = []
    for c in np.arange(start, stop + 1e-9, step):
        base, tip = fixed - 0.0005 * inward, fixed + depth * inward
        if edge == 'h':
            out.append([[c - half, base], [c + half, base], [c, tip]])
        else:
            out.append([[base, c - half], [base, c + half], [tip, c]])
    return out


def fmt(points):
    return '[%s]' % ', '.join('[%.5f, %.5f]' % (x, y) for x, y in points)


def write(name, description, default_t, rods, cutouts=(), out: pathlib.Path = OUT):
    lines = ['# %s' % description,
             '# Tool frame: origin at the centre of the mount (the flange clamp), the plate in',
             '# x-y, +y from the handle towards the head. Units: m. Generated by',
             '# scripts/generate/make_builtin_tools.py (rods, then fillets of up to %.0f mm at'
             % (FILLET_M * 1e3),
             '# re-entrant corners as fans of convex triangles%s).'
             % (', then notches' if cutouts else ''),
             'name: %s' % name, 'thickness: %g' % default_t, 'material: asa', 'regions:']
    for label, x0, y0, x1, y1, t in rods:
        lines.append('  - polygon: %s   # %s' % (fmt([(x0, y0), (x1, y0), (x1, y1), (x0, y1)]),
                                                 label))
        if t is not None:
            lines.append('    thickness: %g' % t)
    for tri, t in fillets(rods, default_t):
        lines.append('  - polygon: %s   # fillet' % fmt(list(tri.exterior.coords)[:-1]))
        if t != default_t:
            lines.append('    thickness: %g' % t)
    if cutouts:
        lines.append('cutouts:')
        lines += ['  - polygon: %s' % fmt(c) for c in cutouts]
    x0, x1 = next((r[1], r[3]) for r in rods if r[0] == 'handle')
    y0, y1 = MOUNT_Y
    lines += ['mount:', '  polygon: %s' % fmt([(x0, y0), (x1, y0), (x1, y1), (x0, y1)])]
    (out / ('%s.yaml' % name)).write_text('\n'.join(lines) + '\n')


def main(out: pathlib.Path = OUT):
    """Write every built-in tool file into ``out`` (default: the shipped folder)."""
    for name, (desc, t, rods) in TOOLS.items():
        write(name, desc, t, rods, out=out)
    cuts = (notches('h', -0.045, 0.045, 0.170, -1) + notches('v', 0.075, 0.155, 0.060, -1)
            + notches('v', 0.075, 0.155, -0.060, 1))
    for name in ('tool1', 'tool2'):
        desc, t, rods = TOOLS[name]
        write(name + '_notched', desc.replace(name.capitalize(), name.capitalize()
                                              + ' notched', 1)
              + ' V-notches 1.5 mm deep every 15 mm along the outer edges of the top, left '
              'and right rods, like the printed tools.', t, rods, cuts, out=out)


if __name__ == '__main__':
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else OUT)
