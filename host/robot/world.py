"""Worlds for the Khepera experiment: the JSON format, its validation and the packaged worlds.

A world is a flat arena in millimetres, y up, angles counter-clockwise from +x:

- ``boundary``: one closed polygon, the outer wall; the robot lives inside it;
- ``obstacles``: solid closed polygons (the central block, boxes) and thin ``segment`` walls;
- ``centre``: the point O that the fitness measures the clockwise angle around;
- ``start``: the robot's start pose (``x``, ``y`` in mm, ``heading_deg``).

Polygons are written closed (the last point repeats the first), so an unclosed outline is
caught as an error.  Every error is a ``WorldError`` whose message names the field.
"""

import math
import os
from dataclasses import dataclass
from importlib import resources

import numpy as np

from machine.checks import check_finite
from machine.errors import FileFormatError
from machine.files import json_bytes, parse_json, read_json

__all__ = ["WorldError", "World", "load_world", "default_world", "world_names",
           "DEFAULT_WORLD", "FORMAT", "FORMAT_VERSION", "ROBOT_RADIUS_MM",
           "MIN_WORLD_MM", "MAX_WORLD_MM", "MIN_FEATURE_MM", "MAX_WORLD_POINTS", "WORLD_FILE_BYTES"]

FORMAT = "cbm-world"
FORMAT_VERSION = 1
DEFAULT_WORLD = "baffles"
#: the Khepera's radius; a start pose closer than this to a wall is inside the wall
ROBOT_RADIUS_MM = 27.5
#: plausible world extent; catches coordinates given in metres (or in micrometres)
MIN_WORLD_MM = 200.0
MAX_WORLD_MM = 50_000.0
#: the smallest wall length or obstacle extent accepted (again a unit check)
MIN_FEATURE_MM = 1.0
#: the points a world's walls are drawn with, at most: the outline of the largest world at
#: the finest feature (its perimeter, ``4 * MAX_WORLD_MM``, in steps of ``MIN_FEATURE_MM``)
MAX_WORLD_POINTS = int(4 * MAX_WORLD_MM / MIN_FEATURE_MM)
#: the most bytes a world file can take: two coordinates a point, and the header (name,
#: description, size, centre, start)
WORLD_FILE_BYTES = json_bytes(2 * MAX_WORLD_POINTS)

_TOP_FIELDS = {"format", "version", "name", "units", "size", "centre", "boundary",
               "obstacles", "start", "description"}
_REQUIRED = ("format", "version", "name", "units", "size", "centre", "boundary", "start")
_START_FIELDS = {"x", "y", "heading_deg"}


class WorldError(FileFormatError):
    """A world file or world description that is malformed or physically impossible."""


# geometry helpers ---------------------------------------------------------------------------
def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def _orient(p, q, r):
    v = _cross(q[0] - p[0], q[1] - p[1], r[0] - p[0], r[1] - p[1])
    return (v > 0) - (v < 0)


def _on_segment(p, q, r):
    """r collinear with p-q lies within its bounding box."""
    return min(p[0], q[0]) <= r[0] <= max(p[0], q[0]) and min(p[1], q[1]) <= r[1] <= max(p[1], q[1])


def segments_intersect(p1, p2, q1, q2):
    """Whether closed segments p1-p2 and q1-q2 share a point."""
    o1, o2 = _orient(p1, p2, q1), _orient(p1, p2, q2)
    o3, o4 = _orient(q1, q2, p1), _orient(q1, q2, p2)
    if o1 != o2 and o3 != o4:
        return True
    return (o1 == 0 and _on_segment(p1, p2, q1)) or (o2 == 0 and _on_segment(p1, p2, q2)) or \
        (o3 == 0 and _on_segment(q1, q2, p1)) or (o4 == 0 and _on_segment(q1, q2, p2))


def point_segment_distance(px, py, segs):
    """Distance from a point to each segment of ``segs`` ``(S, 2, 2)``."""
    a, b = segs[:, 0], segs[:, 1]
    e = b - a
    ee = (e * e).sum(1)
    t = np.clip(((px - a[:, 0]) * e[:, 0] + (py - a[:, 1]) * e[:, 1]) / np.where(ee > 0, ee, 1), 0, 1)
    dx = a[:, 0] + t * e[:, 0] - px
    dy = a[:, 1] + t * e[:, 1] - py
    return np.sqrt(dx * dx + dy * dy)


def point_in_polygon(px, py, poly):
    """Even-odd test; ``poly`` is ``(n, 2)`` without the repeated closing point."""
    inside = False
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        if (y1 > py) != (y2 > py):
            xc = x1 + (py - y1) * (x2 - x1) / (y2 - y1)
            if px < xc:
                inside = not inside
    return inside


# parsing ------------------------------------------------------------------------------------
def _number(v, field):
    return check_finite(v, field, WorldError)


def _point(v, field):
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise WorldError(f"{field} must be an [x, y] pair in mm, not {v!r}")
    return (_number(v[0], f"{field}[0]"), _number(v[1], f"{field}[1]"))


def _check_in_size(p, size, field):
    W, H = size
    if not (0 <= p[0] <= W and 0 <= p[1] <= H):
        raise WorldError(f"{field} ({p[0]:g}, {p[1]:g}) lies outside the world's size "
                         f"0..{W:g} x 0..{H:g} mm")


def _polygon(v, field, size):
    """A closed, simple polygon: returns its vertices without the closing repeat."""
    if not isinstance(v, list) or len(v) < 4:
        raise WorldError(f"{field} must list at least 3 corners and repeat the first at the end")
    pts = [_point(p, f"{field}[{i}]") for i, p in enumerate(v)]
    for i, p in enumerate(pts):
        _check_in_size(p, size, f"{field}[{i}]")
    if pts[0] != pts[-1]:
        raise WorldError(f"{field} is open: its last point ({pts[-1][0]:g}, {pts[-1][1]:g}) does "
                         f"not repeat its first ({pts[0][0]:g}, {pts[0][1]:g})")
    pts = pts[:-1]
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        if math.dist(a, b) < MIN_FEATURE_MM:
            raise WorldError(f"{field}: edge {i} is {math.dist(a, b):g} mm long (under "
                             f"{MIN_FEATURE_MM:g} mm); coordinates are in millimetres")
    for i in range(n):
        a1, a2 = pts[i], pts[(i + 1) % n]
        for j in range(i + 1, n):
            b1, b2 = pts[j], pts[(j + 1) % n]
            if j == i + 1 or (i == 0 and j == n - 1):
                # neighbours share one corner; they must not fold back onto each other
                shared = a2 if j == i + 1 else a1
                other_a = a1 if j == i + 1 else a2
                other_b = b2 if j == i + 1 else b1
                if _orient(other_a, shared, other_b) == 0 and \
                        ((other_b[0] - shared[0]) * (other_a[0] - shared[0])
                         + (other_b[1] - shared[1]) * (other_a[1] - shared[1])) > 0:
                    raise WorldError(f"{field} is self-intersecting: edges {i} and {j} overlap")
                continue
            if segments_intersect(a1, a2, b1, b2):
                raise WorldError(f"{field} is self-intersecting: edges {i} and {j} cross")
    area = 0.5 * sum(_cross(*pts[i], *pts[(i + 1) % n]) for i in range(n))
    if abs(area) < MIN_FEATURE_MM ** 2:
        raise WorldError(f"{field} encloses no area")
    return tuple(pts)


def _segment(v, field, size):
    if not isinstance(v, list) or len(v) != 2:
        raise WorldError(f"{field} must be two [x, y] points")
    a, b = (_point(p, f"{field}[{i}]") for i, p in enumerate(v))
    for i, p in enumerate((a, b)):
        _check_in_size(p, size, f"{field}[{i}]")
    if math.dist(a, b) < MIN_FEATURE_MM:
        raise WorldError(f"{field} is {math.dist(a, b):g} mm long (under {MIN_FEATURE_MM:g} mm); "
                         f"coordinates are in millimetres")
    return (a, b)


@dataclass(frozen=True)
class World:
    """A validated world.  Build one with ``World.from_dict`` or ``load_world``."""

    name: str
    size: tuple                 # (width, height) mm; the world spans 0..W x 0..H
    centre: tuple               # O, (x, y) mm
    start: tuple                # (x, y, heading in radians)
    boundary: tuple             # polygon corners ((x, y), ...), not repeated
    obstacles: tuple            # each ("polygon", corners) or ("segment", (a, b))
    description: str = ""

    # geometry ----------------------------------------------------------------------------
    @property
    def segments(self):
        """Every wall as a segment: ``(S, 2, 2)`` float array (the boundary first)."""
        out = []
        for poly in [self.boundary] + [pts for kind, pts in self.obstacles if kind == "polygon"]:
            n = len(poly)
            out += [(poly[i], poly[(i + 1) % n]) for i in range(n)]
        out += [pts for kind, pts in self.obstacles if kind == "segment"]
        return np.array(out, np.float64).reshape(-1, 2, 2)

    def segment_owner(self):
        """For each row of ``segments``: ``"boundary"`` or ``"obstacles[i]"``."""
        own = ["boundary"] * len(self.boundary)
        for i, (kind, pts) in enumerate(self.obstacles):
            if kind == "polygon":
                own += [f"obstacles[{i}]"] * len(pts)
        own += [f"obstacles[{i}]" for i, (kind, _) in enumerate(self.obstacles) if kind == "segment"]
        return own

    def clearance(self, x, y):
        """Distance from (x, y) to the nearest wall, in mm."""
        return float(point_segment_distance(x, y, self.segments).min())

    def is_free(self, x, y, radius=ROBOT_RADIUS_MM):
        """Whether a disc of ``radius`` at (x, y) lies inside the boundary touching nothing."""
        if not point_in_polygon(x, y, self.boundary):
            return False
        if any(kind == "polygon" and point_in_polygon(x, y, pts) for kind, pts in self.obstacles):
            return False
        return self.clearance(x, y) > radius

    # files -------------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d, source="world"):
        """Validate a world description (the parsed JSON); errors name ``source`` and the field."""
        try:
            return cls._from_dict(d)
        except WorldError as e:
            raise WorldError(f"{source}: {e}") from None

    @classmethod
    def _from_dict(cls, d):
        if not isinstance(d, dict):
            raise WorldError("a world must be a JSON object")
        if d.get("format") != FORMAT:
            raise WorldError(f"format must be {FORMAT!r}, not {d.get('format')!r}")
        for key in _REQUIRED:
            if key not in d:
                raise WorldError(f"missing field {key!r}")
        unknown = sorted(set(d) - _TOP_FIELDS)
        if unknown:
            raise WorldError(f"unknown field {unknown[0]!r}")
        if not isinstance(d["version"], int) or isinstance(d["version"], bool) or d["version"] != FORMAT_VERSION:
            raise WorldError(f"version {d['version']!r} is not supported (this toolkit reads "
                             f"version {FORMAT_VERSION})")
        name = d["name"]
        if not isinstance(name, str) or not name:
            raise WorldError("name must be a non-empty string")
        if d["units"] != "mm":
            raise WorldError(f"units must be 'mm', not {d['units']!r}")
        desc = d.get("description", "")
        if not isinstance(desc, str):
            raise WorldError("description must be a string")
        size = _point(d["size"], "size")
        for i, v in enumerate(size):
            if not MIN_WORLD_MM <= v <= MAX_WORLD_MM:
                raise WorldError(
                    f"size[{i}] is {v:g} mm, outside the plausible {MIN_WORLD_MM:g}..{MAX_WORLD_MM:g} "
                    f"mm; world coordinates are in millimetres (metres given?)")
        centre = _point(d["centre"], "centre")
        _check_in_size(centre, size, "centre")
        boundary = _polygon(d["boundary"], "boundary", size)
        obs_in = d.get("obstacles", [])
        if not isinstance(obs_in, list):
            raise WorldError("obstacles must be a list")
        obstacles = []
        for i, ob in enumerate(obs_in):
            f = f"obstacles[{i}]"
            if not isinstance(ob, dict) or len(ob) != 1 or next(iter(ob)) not in ("polygon", "segment"):
                raise WorldError(f"{f} must be an object with exactly one of 'polygon' or 'segment'")
            kind, pts = next(iter(ob.items()))
            if kind == "polygon":
                obstacles.append(("polygon", _polygon(pts, f"{f}.polygon", size)))
            else:
                obstacles.append(("segment", _segment(pts, f"{f}.segment", size)))
        st = d["start"]
        if not isinstance(st, dict):
            raise WorldError("start must be an object with x, y and heading_deg")
        for key in ("x", "y", "heading_deg"):
            if key not in st:
                raise WorldError(f"missing field 'start.{key}'")
        unknown = sorted(set(st) - _START_FIELDS)
        if unknown:
            raise WorldError(f"unknown field 'start.{unknown[0]}'")
        sx, sy = _number(st["x"], "start.x"), _number(st["y"], "start.y")
        heading = math.radians(_number(st["heading_deg"], "start.heading_deg"))
        world = cls(name, size, centre, (sx, sy, heading), boundary, tuple(obstacles), desc)
        world._check_start()
        return world

    def _check_start(self):
        x, y, _ = self.start
        W, H = self.size
        if not (0 <= x <= W and 0 <= y <= H) or not point_in_polygon(x, y, self.boundary):
            raise WorldError(f"start ({x:g}, {y:g}) is outside the world (not inside 'boundary')")
        for i, (kind, pts) in enumerate(self.obstacles):
            if kind == "polygon" and point_in_polygon(x, y, pts):
                raise WorldError(f"start ({x:g}, {y:g}) is inside obstacles[{i}]")
        dist = point_segment_distance(x, y, self.segments)
        k = int(np.argmin(dist))
        if dist[k] <= ROBOT_RADIUS_MM:
            raise WorldError(
                f"start ({x:g}, {y:g}): the {2 * ROBOT_RADIUS_MM:g} mm robot overlaps "
                f"{self.segment_owner()[k]} ({dist[k]:.1f} mm from its centre)")

    def to_dict(self):
        def pts(p):
            return [[float(a), float(b)] for a, b in p]
        obs = []
        for kind, p in self.obstacles:
            obs.append({"polygon": pts(list(p) + [p[0]])} if kind == "polygon" else {"segment": pts(p)})
        d = {"format": FORMAT, "version": FORMAT_VERSION, "name": self.name, "units": "mm",
             "size": list(self.size), "centre": list(self.centre),
             "start": {"x": self.start[0], "y": self.start[1],
                       "heading_deg": math.degrees(self.start[2])},
             "boundary": pts(list(self.boundary) + [self.boundary[0]]), "obstacles": obs}
        if self.description:
            d["description"] = self.description
        return d


def _packaged_dir():
    return resources.files("host.robot") / "worlds"


def world_names():
    """Names of the worlds shipped with the toolkit."""
    return sorted(p.name[:-5] for p in _packaged_dir().iterdir() if p.name.endswith(".json"))


def load_world(spec=None):
    """A ``World`` from a packaged world's name, a file path, or a ``World`` (returned as is).

    ``None`` gives the default world.
    """
    if isinstance(spec, World):
        return spec
    if spec is None:
        spec = DEFAULT_WORLD
    spec = os.fspath(spec)
    is_path = os.sep in spec or spec.endswith(".json") or os.path.exists(spec)
    if not is_path:
        if spec not in world_names():
            raise WorldError(f"no world named {spec!r} (packaged worlds: {', '.join(world_names())}; "
                             f"or give a .json file)")
        source = f"world {spec!r}"
        d = parse_json((_packaged_dir() / f"{spec}.json").read_text(), source, mapping=False,
                       error=WorldError)
    else:
        source = spec
        d = read_json(spec, "world", mapping=False, error=WorldError, limit=WORLD_FILE_BYTES)
    return World.from_dict(d, source)


def default_world():
    """The paper's world: a walled square with a central block and obstacles."""
    return load_world(DEFAULT_WORLD)
