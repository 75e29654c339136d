"""World files: the packaged worlds, the format, and every kind of bad input."""

import copy
import json
import math

import pytest

from machine.errors import FileFormatError
from host.robot.world import (World, WorldError, load_world, default_world, world_names, DEFAULT_WORLD, point_in_polygon)


def base_dict():
    return {
        "format": "cbm-world", "version": 1, "name": "t", "units": "mm",
        "size": [1000, 1000], "centre": [500, 500],
        "start": {"x": 500, "y": 150, "heading_deg": 180},
        "boundary": [[0, 0], [1000, 0], [1000, 1000], [0, 1000], [0, 0]],
        "obstacles": [{"polygon": [[300, 300], [700, 300], [700, 700], [300, 700], [300, 300]]},
                      {"segment": [[500, 1000], [500, 900]]}],
    }


def error_of(d):
    with pytest.raises(WorldError) as e:
        World.from_dict(d, "w.json")
    return str(e.value)


def test_packaged_worlds_load_and_there_are_at_least_two():
    names = world_names()
    assert DEFAULT_WORLD in names and len(names) >= 2
    for n in names:
        w = load_world(n)
        assert w.name == n
        assert w.is_free(*w.start[:2])


def test_default_world_follows_the_paper():
    w = default_world()
    assert w.size == (1000.0, 1000.0)
    ox, oy = w.centre
    sx, sy, h = w.start
    assert sy < oy and abs(sx - ox) < 1e-9                       # below the centre
    # straight ahead is clockwise round O: r x v < 0
    assert (sx - ox) * math.sin(h) - (sy - oy) * math.cos(h) < 0
    # a central block makes a corridor: O is inside an obstacle, the start is not
    assert any(k == "polygon" and point_in_polygon(ox, oy, p) for k, p in w.obstacles)
    assert len(w.obstacles) >= 3                                # block + obstacles to avoid


def test_every_packaged_world_starts_heading_clockwise():
    for n in world_names():
        w = load_world(n)
        (ox, oy), (sx, sy, h) = w.centre, w.start
        assert (sx - ox) * math.sin(h) - (sy - oy) * math.cos(h) < 0, n


#: the middle of elbow's corridor, by hand: west below the block, north on the left, east at
#: the top, south beside the upper arm, east over the lower arm, south at the right end and
#: west again, a little past the start
ELBOW_MIDLINE = [(560, 130), (75, 130), (75, 925), (485, 925), (485, 470), (890, 470), (890, 130),
                 (540, 130)]


def test_elbow_is_lapped_along_its_corridor_clockwise_all_the_way():
    """A lap of elbow is possible in principle: the robot's disc fits everywhere along the
    corridor's middle, and every step of that path turns clockwise round O, to a full lap."""
    import numpy as np
    from host.robot.fitness import ClockwiseProgress
    w = load_world("elbow")
    assert w.size == (1000.0, 1000.0) and len(w.obstacles) == 1
    path = []
    for (ax, ay), (bx, by) in zip(ELBOW_MIDLINE, ELBOW_MIDLINE[1:]):
        n = int(math.dist((ax, ay), (bx, by)) // 5)
        path += [(ax + (bx - ax) * t / n, ay + (by - ay) * t / n) for t in range(n)]
    path.append(ELBOW_MIDLINE[-1])
    assert all(w.is_free(x, y) for x, y in path)
    progress = ClockwiseProgress(w.centre, np.array([path[0][0]]), np.array([path[0][1]]))
    before = 0.0
    for x, y in path[1:]:
        progress.update(np.array([x]), np.array([y]))
        assert progress.total[0] >= before                  # never counter-clockwise
        before = progress.total[0]
    assert progress.lap[0]
    # the narrow sections are 150 mm wide, the widest 260: the robot is 55 mm
    assert w.clearance(75, 500) == 75.0 and w.clearance(485, 700) == 75.0
    assert w.clearance(560, 130) == 130.0


def test_round_trip_through_json(tmp_path):
    w = default_world()
    p = tmp_path / "w.json"
    p.write_text(json.dumps(w.to_dict()))
    w2 = load_world(str(p))
    assert w2 == w
    assert (w2.segments == w.segments).all()


def test_segments_cover_boundary_polygons_and_thin_walls():
    w = World.from_dict(base_dict())
    assert w.segments.shape == (4 + 4 + 1, 2, 2)
    assert w.segment_owner()[-1] == "obstacles[1]"


@pytest.mark.parametrize("field", ["format", "version", "name", "units", "size", "centre",
                                   "boundary", "start"])
def test_missing_field_is_named(field):
    d = base_dict()
    del d[field]
    msg = error_of(d)
    assert field in msg and "w.json" in msg


@pytest.mark.parametrize("field", ["x", "y", "heading_deg"])
def test_missing_start_field_is_named(field):
    d = base_dict()
    del d["start"][field]
    assert f"start.{field}" in error_of(d)


def test_unknown_fields_are_refused():
    d = base_dict()
    d["colour"] = "red"
    assert "colour" in error_of(d)
    d = base_dict()
    d["start"]["speed"] = 3
    assert "start.speed" in error_of(d)
    d = base_dict()
    d["obstacles"].append({"circle": [1, 2]})
    assert "obstacles[2]" in error_of(d)


def test_open_polygon_is_refused():
    d = base_dict()
    d["obstacles"][0]["polygon"] = d["obstacles"][0]["polygon"][:-1]
    msg = error_of(d)
    assert "obstacles[0].polygon" in msg and "open" in msg
    d = base_dict()
    d["boundary"] = d["boundary"][:-1]
    assert "boundary" in error_of(d)


def test_self_intersecting_polygon_is_refused():
    d = base_dict()
    d["obstacles"][0]["polygon"] = [[300, 300], [700, 700], [700, 300], [300, 700], [300, 300]]
    msg = error_of(d)
    assert "obstacles[0].polygon" in msg and "self-intersecting" in msg
    d = base_dict()                  # an edge folding back onto its neighbour
    d["obstacles"][0]["polygon"] = [[300, 300], [700, 300], [500, 300], [500, 700], [300, 300]]
    assert "self-intersecting" in error_of(d)


def test_start_inside_an_obstacle_or_touching_a_wall_is_refused():
    d = base_dict()
    d["start"].update(x=500, y=500)
    msg = error_of(d)
    assert "start" in msg and "obstacles[0]" in msg
    d = base_dict()
    d["start"].update(x=500, y=20)               # 20 mm from the wall: the disc overlaps it
    msg = error_of(d)
    assert "start" in msg and "boundary" in msg
    d = base_dict()
    d["start"].update(x=510, y=930)              # 10 mm from the thin wall
    assert "obstacles[1]" in error_of(d)


def test_start_outside_the_world_is_refused():
    d = base_dict()
    d["boundary"] = [[0, 0], [600, 0], [600, 1000], [0, 1000], [0, 0]]
    d["obstacles"] = []
    d["start"].update(x=800, y=500)
    msg = error_of(d)
    assert "start" in msg and "outside" in msg
    d = base_dict()
    d["start"].update(x=1500)
    assert "start" in error_of(d)


def test_metres_instead_of_millimetres_are_caught():
    d = base_dict()

    def to_m(v):
        if isinstance(v, list):
            return [to_m(a) for a in v]
        if isinstance(v, dict):
            return {k: (to_m(a) if k != "heading_deg" else a) for k, a in v.items()}
        return v / 1000 if isinstance(v, (int, float)) else v
    for key in ("size", "centre", "start", "boundary", "obstacles"):
        d[key] = to_m(d[key])
    msg = error_of(d)
    assert "size" in msg and "millimetres" in msg
    d = base_dict()                              # only the obstacles in metres
    d["obstacles"] = [{"polygon": [[0.3, 0.3], [0.7, 0.3], [0.7, 0.7], [0.3, 0.7], [0.3, 0.3]]}]
    msg = error_of(d)
    assert "obstacles[0].polygon" in msg and "millimetres" in msg


def test_wrong_units_format_and_version_are_refused():
    d = base_dict()
    d["units"] = "m"
    assert "units" in error_of(d)
    d = base_dict()
    d["format"] = "something-else"
    assert "format" in error_of(d)
    d = base_dict()
    d["version"] = 99
    assert "version" in error_of(d)


def test_non_numbers_and_points_outside_the_size_are_refused():
    d = base_dict()
    d["centre"] = [500, "x"]
    assert "centre[1]" in error_of(d)
    d = base_dict()
    d["obstacles"][1]["segment"] = [[500, 1000], [500, 1200]]
    assert "obstacles[1].segment[1]" in error_of(d)
    d = base_dict()
    d["start"]["heading_deg"] = float("nan")
    assert "start.heading_deg" in error_of(d)


def test_loading_errors_are_world_errors(tmp_path):
    with pytest.raises(WorldError, match="does not exist"):
        load_world(str(tmp_path / "none.json"))
    p = tmp_path / "bad.json"
    p.write_text("{not json")
    with pytest.raises(WorldError, match="bad.json"):
        load_world(str(p))
    with pytest.raises(WorldError, match="no world named"):
        load_world("no-such-world")
    assert issubclass(WorldError, FileFormatError)


def test_mutating_the_input_dict_does_not_change_the_world():
    d = base_dict()
    w = World.from_dict(copy.deepcopy(d))
    d["start"]["x"] = 0
    assert w.start[0] == 500


def test_the_largest_world_fits_the_file_limit_and_a_larger_file_is_refused(tmp_path):
    from host.robot.world import MAX_WORLD_POINTS, WORLD_FILE_BYTES
    # the most points a world's walls hold, every coordinate the longest number Python
    # writes, one value a line: within the limit
    doc = load_world("square").to_dict()
    doc["boundary"] = [[-2.2250738585072014e-308, -2.2250738585072014e-308]] * MAX_WORLD_POINTS
    doc["description"] = "d" * 10_000
    assert len(json.dumps(doc, indent=4)) <= WORLD_FILE_BYTES
    big = tmp_path / "big.json"
    with open(big, "wb") as f:
        f.truncate(WORLD_FILE_BYTES + 1)                    # sparse: nothing to read
    with pytest.raises(WorldError, match=rf"big.json is {WORLD_FILE_BYTES + 1} bytes, more than "
                                         rf"a world file can be \({WORLD_FILE_BYTES}\)"):
        load_world(str(big))
