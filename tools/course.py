#!/usr/bin/env python3
"""Writes worlds/presets/corridor.toml, a corridor course for slope-driven trials.

Usage: python3 tools/course.py > worlds/presets/corridor.toml
       python3 tools/course.py --loop > corridor_loop.toml  (trial 5's loop, tried, not shipped)

The course is a winding corridor between smooth ridges, its floor a shallow
trough, with a few larger elliptical hills. A ridge is a dense row of small round hills
("beads", radius BEAD_R_M, spaced BEAD_STEP_M) along a line: their sum is a
smooth ridge of height about RIDGE_H_M whose foot lies BEAD_R_M from the line.
The corridor's walls are the centreline offset by CREST_M to either side.
Only the standard library; the output is plain TOML.
"""
import math
import sys

BEAD_R_M = 7.0
BEAD_STEP_M = 1.25
RIDGE_H_M = 1.6
# Distance of a wall's crest line from the route's centreline. With beads
# of 7 m the flanks reach to 1.5 m from the centreline: the floor is a
# shallow trough, not level, so a rover off the centre always sees the
# nearer flank rise (a level floor 7 m wide, with 5 m beads, let noisy
# paths wander apart by up to 3 m where nothing pulled them together).
CREST_M = 8.5
# Trial 4's hill: two ellipses of this centre x, semi-axes and height, side
# by side across y; the corridor's south wall gives way to it over its length.
T4_HILL_X_M = 84.0
T4_HILL_A_M = 20.0
T4_HILL_B_M = 7.0
T4_HILL_H_M = 3.0
# Trial 5's bay: a level floor of this radius, then a broad gentle rise.
BAY_FLOOR_R_M = 5.0
BAY_BEAD_R_M = 9.0
BAY_H_M = 2.0
BAY_NECK_M = 28.0
# With --loop (tried for trial 5 on 2026-12-20, not the shipped course; see
# scenarios/corridor/README.md): instead of the bay, an island on the
# neck's axis LOOP_NEAR_M-LOOP_FAR_M from J, lanes LOOP_LANE_M either side
# of its crest, joined by a hairpin round its far tip.
LOOP_NEAR_M = 24.0
LOOP_FAR_M = 38.0
LOOP_LANE_M = 7.5
LOOP_H_M = 1.6
LOOP_BEAD_R_M = 5.0
LOOP_WALL_H_M = 1.6

LINES = []


def hill(cx, cy, a, b, h, rot_deg=0.0):
    LINES.append("[[hills]]")
    LINES.append(f"center_m = [{cx:.2f}, {cy:.2f}]")
    LINES.append(f"semi_axes_m = [{a:.2f}, {b:.2f}]")
    LINES.append(f"height_m = {h:.3f}")
    LINES.append(f"rotation_deg = {rot_deg:.2f}")
    LINES.append("")


def ridge(points, skip=lambda x, y: False, h=RIDGE_H_M, r=BEAD_R_M):
    """Beads of radius r along the polyline `points` (the ridge's crest
    line); the ridge is about h high."""
    bead_h = h * BEAD_STEP_M / r
    carry = 0.0
    for (ax, ay), (bx, by) in zip(points[:-1], points[1:]):
        length = math.hypot(bx - ax, by - ay)
        t = carry
        while t <= length:
            x = ax + (bx - ax) * t / length
            y = ay + (by - ay) * t / length
            if not skip(x, y):
                hill(x, y, r, r, bead_h)
            t += BEAD_STEP_M
        carry = t - length


def offset(points, d):
    """The polyline offset by d to its left (miter joins)."""
    out = []
    n = len(points)
    for i in range(n):
        dirs = []
        if i > 0:
            dirs.append(math.atan2(points[i][1] - points[i - 1][1], points[i][0] - points[i - 1][0]))
        if i < n - 1:
            dirs.append(math.atan2(points[i + 1][1] - points[i][1], points[i + 1][0] - points[i][0]))
        if len(dirs) == 1:
            a = dirs[0]
            out.append((points[i][0] - math.sin(a) * d, points[i][1] + math.cos(a) * d))
        else:
            a1, a2 = dirs
            half = 0.5 * math.atan2(math.sin(a2 - a1), math.cos(a2 - a1))
            m = a1 + half
            dd = d / math.cos(half)
            out.append((points[i][0] - math.sin(m) * dd, points[i][1] + math.cos(m) * dd))
    return out


def bay_pocket(J, Y, down, w, north):
    """Trial 5's bay (the shipped course)."""
    # Trial 5's pocket: a neck from J along the bend's line backwards (north
    # west), ending in a round bay of floor radius BAY_R.
    up = down + math.pi
    ux, uy = math.cos(up), math.sin(up)
    nx, ny = -uy, ux  # left of the pocket's axis (south-west)
    bay_r, neck_m = BAY_FLOOR_R_M, BAY_NECK_M
    bc = (J[0] + ux * (neck_m + bay_r), J[1] + uy * (neck_m + bay_r))
    # The wedge between the incoming corridor and the pocket: its tip is
    # where the incoming north wall's crest meets the pocket's south-west
    # crest line (both w from their centrelines).
    sw_line = ((J[0] + nx * w, J[1] + ny * w), (ux, uy))
    t_tip = (Y + w - sw_line[0][1]) / uy
    tip = (sw_line[0][0] + ux * t_tip, Y + w)
    # North wall: up to the wedge tip, then the pocket's south-west wall.
    north_in = [p for p in north if p[0] < tip[0]] + [tip]
    # The bay ring: from the south-west wall round to the north-east wall.
    rr = bay_r + BAY_BEAD_R_M  # radius of the ring's crest line

    def on_ring(theta):
        return (bc[0] + rr * math.cos(theta), bc[1] + rr * math.sin(theta))
    half = math.asin(min(1.0, w / rr))
    th_sw = up + math.pi + half  # where the SW wall meets the ring
    th_ne = up + math.pi - half
    ring = [on_ring(th_sw + k * (2 * math.pi - 2 * half) / 36) for k in range(37)]
    sw_end = (bc[0] - ux * rr * math.cos(half) + nx * w,
              bc[1] - uy * rr * math.cos(half) + ny * w)
    ne_start = (bc[0] - ux * rr * math.cos(half) - nx * w,
                bc[1] - uy * rr * math.cos(half) - ny * w)
    LINES.append("# The north wall of the incoming corridor, then the pocket's south-west wall.")
    ridge(north_in + [sw_end])
    LINES.append(f"# Trial 5's bay: floor radius {bay_r} m round ({bc[0]:.1f}, {bc[1]:.1f}).")
    ridge(ring, h=BAY_H_M, r=BAY_BEAD_R_M)
    # North-east wall: from the bay down past J along the bend to the final
    # stretch's north wall.
    ne = [ne_start] + [p for p in north if p[0] > J[0]]
    LINES.append("# The pocket's north-east wall, the bend's and the final stretch's north wall.")
    ridge(ne)


def loop_pocket(J, Y, down, w, north):
    """Trial 5's loop (--loop): a neck from J along the bend's line
    backwards (north west), then two lanes round an island (a ridge along
    the neck's axis) joined by a hairpin round the island's far tip, so the
    floor never rises ahead. Lane B (the way back) is the neck's own axis,
    straight into the bend after J; the island's crest is LOOP_LANE_M to its
    north-east, lane A (trial 5's start, heading away from J) twice that,
    closed towards J."""
    up = down + math.pi
    ux, uy = math.cos(up), math.sin(up)
    nx, ny = -uy, ux  # left of the axis (south-west)

    def at(s, d):
        return (J[0] + ux * s + nx * d, J[1] + uy * s + ny * d)
    s_near, s_far, lane = LOOP_NEAR_M, LOOP_FAR_M, LOOP_LANE_M
    LINES.append(f"# Trial 5's island: a ridge {s_near}-{s_far} m from J, {lane} m north-east of the neck's axis.")
    ridge([at(s_near, -lane), at(s_far, -lane)], h=LOOP_H_M, r=LOOP_BEAD_R_M)
    t_tip = (Y + w - (J[1] + ny * lane)) / uy
    tip = (J[0] + ux * t_tip + nx * lane, Y + w)
    north_in = [p for p in north if p[0] < tip[0]] + [tip]
    rr = 2.0 * lane  # the far end's crest radius round the island's tip
    arc = [at(s_far + rr * math.sin(k * math.pi / 24), -lane + rr * math.cos(k * math.pi / 24))
           for k in range(25)]
    outer = north_in + [at(s_far, lane)] + arc + [
        at(s_near - 4.0, -3.0 * lane), at(s_near - 4.0, -w), at(0.0, -w)]
    LINES.append("# The incoming corridor's north wall, lane B's south-west wall, the loop's far end, "
                 "lane A's north-east wall and closed end, the neck's north-east wall, the bend's and "
                 "the final stretch's north wall.")
    ridge(outer + [p for p in north if p[0] > J[0]], h=LOOP_WALL_H_M)


def main():
    # The route's centreline: entrance (west), a slalom, north of trial 4's
    # hill, a junction J where it turns south-east (trial 5's pocket goes on
    # north-west from J), then east along the final stretch.
    Y = 28.0
    J = (92.0, Y)
    down = math.atan2(-10.0, 12.0)  # the bend after J, about -40 deg
    K = (J[0] + 12.0, J[1] - 10.0)
    route = [(0, Y), (14, Y), (30, Y + 5), (46, Y), J, K, (180, K[1])]
    w = CREST_M
    north = offset(route, w)
    south = offset(route, -w)
    # Entrance funnel: the walls start 5 m further out at x = 0.
    north[0] = (north[0][0], north[0][1] + 5.0)
    south[0] = (south[0][0], south[0][1] - 5.0)
    if "--loop" in sys.argv[1:]:
        loop_pocket(J, Y, down, w, north)
    else:
        bay_pocket(J, Y, down, w, north)
    x0, x1 = T4_HILL_X_M - T4_HILL_A_M - 2.0, T4_HILL_X_M + T4_HILL_A_M
    LINES.append(f"# The corridor's south wall; trial 4's hill takes its place for x {x0:.0f}-{x1:.0f}.")
    ridge(south, skip=lambda x, y: x0 < x < x1 and y < Y)
    # Trial 4's hill: two overlapping ellipses (a flat crest), apex about
    # 3 m at (84, 14), 40 m long so that its east nose falls gently (with
    # 32 m, down a steeper nose, `bands` rolled 3.3-3.9 deg at 2 of 10
    # seeds); its north foot is the floor's edge.
    LINES.append("# Trial 4's hill: two ellipses side by side make a flat crest.")
    north_cy = Y - 3.5 - T4_HILL_B_M  # north foot 3.5 m south of the centreline
    for cy in (north_cy, north_cy - T4_HILL_B_M):
        hill(T4_HILL_X_M, cy, T4_HILL_A_M, T4_HILL_B_M, T4_HILL_H_M)
    print(HEADER)
    for line in LINES:
        print(line)
    print(FOOTER)


HEADER = """# The course of the six trials (after Williams & Howard 2008, Fig. 4a),
# written by tools/course.py (edit the layout there and rerun it).
# Work in progress: see scenarios/corridor/README.md for what passes.
size_m = [190.0, 76.0]
cell_m = 0.25
"""

FOOTER = """# Texture and backdrop: the defaults, spelled out as documentation.
[texture]
stripe_direction_deg = 90.0
stripe_period_min_m = 0.4
stripe_period_max_m = 1.2
stripe_contrast = 0.3
stripe_contrast_variation = 0.5
stripe_sharpness = 3.0
meander_amplitude_m = 0.05
meander_wavelength_m = 30.0
grain_amplitude = 0.05
grain_scale_m = 0.03
base_albedo = 0.75

[backdrop]
sky_horizon_brightness = 0.92
sky_zenith_brightness = 0.7
cloud_amount = 0.0
cloud_brightness = 0.97
cloud_scale = 0.3
ridge_height_deg = 2.5
ridge_brightness = 0.2
sun_azimuth_deg = 225.0
sun_elevation_deg = 30.0
ambient = 0.5"""

if __name__ == "__main__":
    main()
