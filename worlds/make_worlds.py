#!/usr/bin/env python3
"""Regenerates the bundled bitmap worlds (standard library only).

Each world is drawn from primitives in metres (rectangles, discs, polygons), rasterised at
its resolution (a pixel is an obstacle when its centre is inside a shape), and written as
an 8-bit RGB PNG (python/formation/png.py) with the palette of worlds/README.md. Run from
anywhere:

    python3 worlds/make_worlds.py
"""
import importlib.util
import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))


def _load_write_png():
    """formation.png.write_png, the package's one PNG writer, loaded from its file: importing
    it as `formation.png` would run python/formation/__init__.py, which imports the compiled
    `formation._formation`, absent on a fresh clone (and an installed package may be older
    than this checkout). png.py imports only the standard library."""
    path = os.path.join(HERE, os.pardir, "python", "formation", "png.py")
    spec = importlib.util.spec_from_file_location("_formation_png", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.write_png


write_png = _load_write_png()

BLACK, WHITE, RED, GREEN = (0, 0, 0), (255, 255, 255), (255, 0, 0), (0, 255, 0)
# Group colours of a hierarchy (Test 6): each group's first pixel in row-major order leads it.
BLUE, YELLOW, CYAN = (0, 0, 255), (255, 255, 0), (0, 255, 255)


def rect(x0, y0, x1, y1):
    return lambda x, y: x0 <= x <= x1 and y0 <= y <= y1


def disc(cx, cy, r):
    return lambda x, y: (x - cx) ** 2 + (y - cy) ** 2 <= r * r


def polygon(*pts):
    def inside(x, y):
        c = False
        for (ax, ay), (bx, by) in zip(pts, pts[1:] + pts[:1]):
            if (ay > y) != (by > y) and x < (bx - ax) * (y - ay) / (by - ay) + ax:
                c = not c
        return c

    return inside


def world(name, width_m, height_m, res, shapes, leader, followers, folder="thesis"):
    """Draws a world; `leader` and `followers` are positions in metres (y up)."""
    w, h = round(width_m / res), round(height_m / res)
    pixels = []
    for row in range(h):
        y = (h - row - 0.5) * res
        pixels.append([BLACK if any(s((col + 0.5) * res, y) for s in shapes) else WHITE for col in range(w)])

    def put(p, colour):
        col, row = int(p[0] / res), h - 1 - int(p[1] / res)
        assert pixels[row][col] == WHITE, f"{name}: robot at {p} is not on free space"
        pixels[row][col] = colour

    if leader is not None:
        put(leader, RED)
    for p in followers:
        # A follower is (x, y), green, or (x, y, colour) for a group of a hierarchy.
        put(p[:2], p[2] if len(p) > 2 else GREEN)
    os.makedirs(os.path.join(HERE, folder), exist_ok=True)
    write_png(os.path.join(HERE, folder, name + ".png"), pixels)


def ring(center, radius, count, phase=0.0):
    return [
        (center[0] + radius * math.cos(phase + 2 * math.pi * k / count),
         center[1] + radius * math.sin(phase + 2 * math.pi * k / count))
        for k in range(count)
    ]


def main():
    # Tests 1-5: open 30 m x 30 m arenas, the leader in the middle.
    c = (15.0, 15.0)
    world("open7", 30, 30, 0.1, [], c, ring(c, 4.0, 4, 0.3) + ring(c, 7.5, 3, 1.0))
    world("open12", 30, 30, 0.1, [], (6.0, 15.0), ring((6.0, 15.0), 3.0, 5, 0.2) + ring((6.0, 15.0), 5.5, 7, 0.5))
    world("open2", 30, 30, 0.1, [], c, [(19.0, 15.0), (15.0, 21.0)])
    world("open22", 30, 30, 0.1, [], c, ring(c, 3.5, 7, 0.1) + ring(c, 7.0, 15, 0.4))
    # Test 8: a 40 m x 20 m obstacle field with three shapes (Figure 4.3).
    field = [
        rect(13.0, 11.5, 17.0, 16.0),
        disc(25.0, 6.0, 2.5),
        polygon((29.0, 20.0), (33.0, 20.0), (31.0, 13.5)),
    ]
    lead = (6.0, 10.0)
    world("test08", 40, 20, 0.1, field, lead, [(2.0, 7.0), (2.0, 13.0), (4.0, 4.5), (4.0, 15.5)])
    world("test08_single", 40, 20, 0.1, field, lead, [(2.0, 10.0)])
    world("test12", 40, 20, 0.1, field, lead, [(2.0, 7.0), (2.0, 13.0), (3.0, 10.0)])
    # Test 7: differential teams in the open, 20 + 1 and 6 + 1.
    world("open21", 40, 40, 0.1, [], (20.0, 20.0), ring((20.0, 20.0), 5.0, 6, 0.2) + ring((20.0, 20.0), 9.5, 14, 0.5))
    world("open6", 30, 30, 0.1, [], (8.0, 15.0), ring((8.0, 15.0), 4.0, 6, 0.3))
    # Test 2: 24 followers (N = 25) scattered around the leader.
    world("open24", 30, 30, 0.1, [], c, ring(c, 6.0, 9, 0.2) + ring(c, 9.5, 15, 0.45))
    # Test 6: 29 robots in 4 groups; C1 is the leader (red) and 6 greens, C2-C4 blue, yellow
    # and cyan, each group starting as a cluster in its own quadrant (its first pixel in
    # row-major order, the topmost, is its leader).
    groups = [((-9.0, 9.0), BLUE, 7), ((9.0, 9.0), YELLOW, 7), ((9.0, -9.0), CYAN, 8)]
    c6 = (25.0, 25.0)
    test06 = [p for p in ring((c6[0] - 9.0, c6[1] - 9.0), 2.5, 6, 0.4)]
    for (dx, dy), colour, count in groups:
        g = (c6[0] + dx, c6[1] + dy)
        test06 += [(g[0], g[1] + 3.0, colour)] + [(x, y, colour) for x, y in ring(g, 2.0, count - 1, 0.3)]
    world("test06", 50, 50, 0.1, [], c6, test06)
    # Test 9: Test 8's obstacles in a 40 m x 40 m arena, with 1, 5 and 10 followers.
    field9 = [
        rect(14.0, 22.0, 18.0, 28.0),
        disc(24.0, 14.0, 3.0),
        polygon((30.0, 40.0), (35.0, 40.0), (32.5, 27.0)),
        rect(26.0, 26.0, 28.0, 29.0),
    ]
    lead9 = (6.0, 20.0)
    rows = ring(lead9, 4.5, 10, 1.6)
    world("test09_1", 40, 40, 0.1, field9, lead9, [(2.0, 20.0)])
    world("test09_5", 40, 40, 0.1, field9, lead9, ring(lead9, 4.0, 5, 1.9))
    world("test09_10", 40, 40, 0.1, field9, lead9, rows)
    thesis_obstacle_fields()
    thesis_track_log()
    traps()
    fences()
    swarm()


def walls(*segments, t=0.6):
    """Axis-aligned wall rectangles from segments ((x0, y0), (x1, y1)) of thickness t."""
    out = []
    for (x0, y0), (x1, y1) in segments:
        out.append(rect(min(x0, x1) - t / 2, min(y0, y1) - t / 2, max(x0, x1) + t / 2, max(y0, y1) + t / 2))
    return out


def thesis_obstacle_fields():
    """Test 8's team (a leader and four followers, Tables 4.9 and 4.10) in three obstacle
    fields of our own for Figures 5.11 and 5.12 (worlds/thesis/test08_trap, _split, _held)."""

    def bar(a, b, t=0.6):
        # A straight wall of thickness t from a to b (any direction).
        dx, dy = b[0] - a[0], b[1] - a[1]
        n = math.hypot(dx, dy)
        nx, ny = -dy / n * t / 2, dx / n * t / 2
        return polygon((a[0] + nx, a[1] + ny), (b[0] + nx, b[1] + ny), (b[0] - nx, b[1] - ny), (a[0] - nx, a[1] - ny))

    # Figure 5.12: a V (two 17 m walls at +-45 deg, a 90 deg apex at (34, 20)) open toward the
    # start. The leader starts 6 m west of and 3 m above its upper tip, goes over it and down
    # behind the apex; one follower is drawn inside and ends in the apex with the leader straight behind it.
    apex, arm, half = (34.0, 20.0), 17.0, math.radians(45.0)
    tips = [(apex[0] - arm * math.cos(half), apex[1] + s * arm * math.sin(half)) for s in (1, -1)]
    vee = [bar(apex, tips[0]), bar(apex, tips[1]), disc(apex[0], apex[1], 0.3)]
    world("test08_trap", 60, 40, 0.1, vee, (16.0, 35.0), [(6.0, 17.0), (6.0, 23.0), (8.0, 14.5), (8.0, 25.5)])
    # Figure 5.11, the split: one disc (r 1.5 m) inside the leader's 90 deg turn; the formation,
    # cutting the corner behind the leader, passes it on both sides.
    world("test08_split", 40, 40, 0.1, [disc(24.5, 15.0, 1.5)], (8.0, 10.0),
          [(4.0, 7.0), (4.0, 13.0), (6.0, 4.5), (6.0, 15.5)])
    # Figure 5.11(d): an L of walls (18 m along y = 28, 20 m down x = 32). Two followers start
    # under its top arm and end pressed on its east wall, the leader straight behind it; the two
    # that got round have a clear line to the leader but are held by their links.
    ell = walls(((14.0, 28.0), (32.0, 28.0)), ((32.0, 8.0), (32.0, 28.0)))
    world("test08_held", 60, 40, 0.1, ell, (12.0, 34.5), [(8.0, 16.0), (8.0, 22.0), (16.0, 14.0), (16.0, 22.0)])


def thesis_track_log():
    """Three 0.1 m worlds with one follower each (positions in metres, y up)."""
    # Test 10 (Figure 5.16(a,b)): a 5 m x 18 m block across the arena. The leader starts above
    # its north-east corner and drives down behind it; the follower, coming from the west, falls
    # back against the block's middle and the track log takes it round the north end.
    world("test10", 50, 30, 0.1, [rect(24.5, 3.0, 29.5, 21.0)], (33.5, 24.0), [(14.0, 12.0)])
    # Figures 5.16(c,d), 5.17: a cup open to the west (wall x 24.5-25.5, y 12-28; a 9.5 m
    # floor at y 12-13 and a 5.5 m lip at y 27-28). The leader goes over the lip and down the
    # far side to the south-east; the follower starts inside the cup.
    world("test10_fooled", 50, 40, 0.1,
          [rect(24.5, 12.0, 25.5, 28.0), rect(16.0, 12.0, 25.5, 13.0), rect(20.0, 27.0, 25.5, 28.0)],
          (22.0, 33.0), [(21.0, 19.0)])
    # Section 5.2.2's cycle: one 20 m wall (x 24.5-25.5, y 10-30). The leader starts just
    # beyond its north end and stops behind its middle; the follower comes from the west.
    world("test11_cycle", 50, 40, 0.1, [rect(24.5, 10.0, 25.5, 30.0)], (29.5, 32.0), [(14.0, 20.0)])


def traps():
    """Six 40 m x 30 m trap worlds (worlds/traps/): the start on the left, four followers."""
    start = (5.0, 15.0)
    team = [(2.0, 12.5), (2.0, 17.5), (3.5, 10.0), (3.5, 20.0)]
    worlds = {
        # A deep cup open toward the start (16 m deep, 20 m wide): followers pulled straight at
        # the leader, who goes round its top, fall in and stay at its back wall.
        "cup": walls(((26.0, 5.0), (26.0, 25.0)), ((10.0, 5.0), (26.0, 5.0)), ((10.0, 25.0), (26.0, 25.0))),
        # A wall across the arena with one 3 m gap near the top.
        "gap": walls(((20.0, 0.0), (20.0, 23.5)), ((20.0, 27.0), (20.0, 30.0))),
        # An S: two walls from opposite sides.
        "s_corridor": walls(((13.0, 0.0), (13.0, 21.0)), ((27.0, 9.0), (27.0, 30.0))),
        # A field of pillars.
        "pillars": [disc(x, y, 1.2) for x in (12.0, 17.0, 22.0, 27.0, 32.0) for y in (5.0, 10.0, 15.0, 20.0, 25.0)
                    if (x + y) % 10 != 2],
        # Three rooms joined by 2.4 m doors (clear width) at opposite ends.
        "rooms": walls(((14.0, 0.0), (14.0, 4.0)), ((14.0, 7.0), (14.0, 30.0)),
                       ((27.0, 0.0), (27.0, 23.0)), ((27.0, 26.0), (27.0, 30.0))),
        # A two-turn square spiral with the goal at its centre, entered through 2.9 m doors.
        "spiral": walls(((7.0, 3.0), (35.0, 3.0)), ((7.0, 27.0), (35.0, 27.0)), ((7.0, 3.0), (7.0, 27.0)),
                        ((35.0, 3.0), (35.0, 13.25)), ((35.0, 16.75), (35.0, 27.0)),
                        ((13.0, 8.5), (29.0, 8.5)), ((13.0, 21.5), (29.0, 21.5)), ((29.0, 8.5), (29.0, 21.5)),
                        ((13.0, 8.5), (13.0, 13.25)), ((13.0, 16.75), (13.0, 21.5))),
    }
    for name, shapes in worlds.items():
        world(name, 40, 30, 0.1, shapes, start, team, folder="traps")


def fences():
    """worlds/maps/fences: one-pixel diagonal fences (0.05 m cells, cells touching only at
    their corners) with narrow gaps, and a diagonal post between them: the world where single
    sonar rays slip between the cells and bodies without contacts walk through walls."""
    res = 0.05

    def fence(x0, slope, gaps, y_range=(0.0, 8.0)):
        # The pixels whose centre is within half a pixel (along x) of x = x0 + slope y.
        def inside(x, y):
            return (y_range[0] <= y <= y_range[1] and abs(x - (x0 + slope * y)) < res / 2
                    and not any(a <= y <= b for a, b in gaps))
        return inside

    shapes = [
        fence(3.0, 1.0, [(5.2, 6.6)]),                  # "/" from (3, 0) to (11, 8)
        fence(21.0, -1.0, [(1.2, 2.6)]),                # "\" from (21, 0) to (13, 8)
        fence(9.0, 1.0, [], y_range=(3.0, 4.6)),        # a diagonal post between them
    ]
    leader = (1.5, 4.0)
    followers = [(0.7, 4.0), (1.1, 4.8), (1.1, 3.2), (0.7, 5.6)]
    world("fences", 24, 8, res, shapes, leader, followers, folder="maps")


def swarm():
    """worlds/scale/swarm10k: 10 000 robots in a two-level hierarchy (2.5) of 100 groups of
    100 (a group leader and 99 members on a hex patch), the group leaders on a 10 x 10
    lattice 18 m apart around a virtual leader; a 320 m x 200 m field at 0.2 m per pixel with
    a grove of 2 m pillars to the east. Writes the bitmap and the scenario."""
    grove = [disc(x, y, 1.0) for x in range(220, 306, 12) for y in range(30, 176, 12)]
    world("swarm10k", 320, 200, 0.2, grove, None, [], folder="scale")
    top, pitch, spacing = (100.0, 100.0), 18.0, 1.4
    patch = sorted(
        ((i + 0.5 * (j % 2)) * spacing, j * spacing * math.sqrt(3) / 2)
        for i in range(-8, 9) for j in range(-8, 9)
    )
    patch = sorted(patch, key=lambda p: (p[0] ** 2 + p[1] ** 2, p))[1:100]
    followers, groups = [], []
    for gy in range(10):
        for gx in range(10):
            c = (top[0] + (gx - 4.5) * pitch, top[1] + (gy - 4.5) * pitch)
            lead = len(followers) + 1
            followers.append(c)
            followers += [(c[0] + dx, c[1] + dy) for dx, dy in patch]
            groups.append((lead, list(range(lead + 1, lead + 100))))
    leaders = [g[0] for g in groups]
    lines = [
        "# 10 000 robots in a two-level hierarchy (thesis 2.5; written by worlds/make_worlds.py):",
        "# 100 groups, each a group leader and 99 members that follow it (level 1), the group",
        "# leaders a level-2 formation around a virtual leader that crosses the field into a grove",
        "# of pillars. Vehicle links reach only the first shell (a bump to d1 = 1.5 d0), so the pair",
        "# pass runs on the neighbour grid. Run and record it:",
        "#",
        "#   cargo run --release -p formation-cli -- run worlds/scale/swarm10k.toml \\",
        "#       --metrics m.json --record swarm.mcap --every 50 --png swarm.png",
        "[world]",
        'map = "swarm10k.png"',
        "resolution = 0.2",
        "",
        "[leader]",
        'kind = "virtual"',
        f"path = [[{top[0]}, {top[1]}], [290.0, {top[1]}]]",
        "speed = 0.3",
        "",
        "# Level 1: a member to its group leader and to its fellow members. The leader link is a",
        "# weak spring: a stronger or constant pull (conic) packs a group of 100 until its members",
        "# touch, the pressure at a group's centre growing with the pull times its radius.",
        "[links.leader]",
        'potential = "quadratic"',
        "xi = 0.1",
        "d0 = 2.0",
        "d1 = 30.0",
        "",
        "[links.vehicle]",
        "xi = 2.0",
        "d0 = 1.5",
        "d1 = 2.25",
        "bump = { a = 1.9, b = 2.25 }",
        "",
        "# Level 2: a group leader to the leader and to its lattice neighbours.",
        "[[links.levels]]",
        'leader = { potential = "conic", xi = 1.0, d0 = 2.0, d1 = 400.0 }',
        "vehicle = { xi = 0.05, d0 = 18.0, d1 = 20.0, bump = { a = 19.0, b = 20.0 } }",
        "",
        "[sim]",
        "steps = 6000",
        "",
        "[metrics]",
        "trap_distance = 150.0",
        "",
        "[team]",
        f"leader = [{top[0]}, {top[1]}]",
        "followers = [" + ", ".join(f"[{x:.3f}, {y:.3f}]" for x, y in followers) + "]",
        "",
        "[[groups]]",
        "leader = 0",
        "members = [" + ", ".join(map(str, leaders)) + "]",
        "level = 2",
    ]
    for lead, members in groups:
        lines += ["", "[[groups]]", f"leader = {lead}", "members = [" + ", ".join(map(str, members)) + "]"]
    with open(os.path.join(HERE, "scale", "swarm10k.toml"), "w") as f:
        f.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
