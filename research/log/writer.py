"""The only .rrd writer: a logging sink for the simulation loop (rerun-sdk 0.41).

``Recorder`` receives the frames of one episode (``research.episode.simulate.Sink``),
buffers them, and sends each entity's data as one column batch per chunk of
``chunk_steps`` frames (``rec.send_columns``): one ``rec.log`` per entity per
step costs about ten times more. The file is written under
``<path>.partial`` and renamed to ``<path>`` once its footer is written, so an
``episode.rrd`` is always complete; ``abort()`` deletes the partial file.

The log is a deterministic function of the config and the seed: the recording
id is the uuid5 of the config text, no wall-clock timeline (``log_time``) and
no wall-clock start time are written, and ``rerun rrd compare`` reports two
runs of the same config equal.

Timelines: ``step`` (sequence, frame index k) and ``sim_time`` (duration, k dt).

The layout (``run_blueprint``, docs/viewing.md; a tab per robot in a scene
of several) is sent at close, when the episode is known, as the active
blueprint of the log's own application id ``research-<scenario>-<planner>``
(``application_id_for``): a viewer that remembers another layout for that id
(in memory or on disk) applies this one when it opens the file. It shows
only what the episode logged, with one time range (the whole episode) on
every time series.

Entity paths (the constants below; ``research.log.reader`` reads them back)

| path                        | archetype          | logged               | content |
|-----------------------------|--------------------|----------------------|---------|
| `world`                     | Transform3D        | static               | scale (1, -1, 1): y up on the map |
| `world/goal`                | Points2D           | static               | the goal, radius = goal tolerance, blue |
| `world/robot`               | Points2D           | every frame          | robot position, radius = robot radius |
| `world/trail`               | LineStrips2D       | every frame          | the segment p_{k-1} -> p_k (frame 0: p_0 -> p_0); the map shows the segments up to the time cursor (a visible time range on this entity): the path p_0 .. p_k |
| `world/obstacles`           | Points2D           | every frame          | one point per disc, scenario order; red, wall discs dark red |
| `world/robot/heading`       | Arrows2D           | every frame, turning | a unicycle's or differential drive's heading (robot.kinematics), 2 robot radii long |
| `world/robot/sensor`        | LineStrips2D       | every frame, sensing | the sensor's range and field of view around the robot (imperfect sensing with a limit) |
| `world/perceived_obstacles` | Points2D           | decision frames, sensing | imperfect sensing: the discs the planner was told of, noisy centres, radius; AnyValues `velocity` (estimated) and `obstacle` (the true index) |
| `world/path`                | LineStrips2D       | static, at close     | the whole path p_0 .. p_K; hidden on the map (it shows the future), an eye click away |
| `world/optimal_path`        | LineStrips2D       | static               | the physical limit's shortest path (tangent points; its arcs as chords), thin grey; only for kind shortest_path (a straight line through moving obstacles is no path) |
| `world/forces/attractive`   | Arrows2D           | frames with forces   | F_att at the robot [field units] |
| `world/forces/repulsive`    | Arrows2D           | frames with forces   | F_rep at the robot |
| `world/forces/total`        | Arrows2D           | frames with forces   | F = F_att + F_rep (eq. 8) |
| `world/command`             | Arrows2D           | decision frames      | commanded velocity at the robot [m/s] |
| `world/sa/candidate`        | Points2D           | SA, candidate drawn  | the point drawn this SA iteration |
| `world/sa/waypoint`         | Points2D           | SA frames            | where the robot is heading |
| `velocity`                  | Transform3D        | static               | scale (1, -1, 1): y up in a plain 2D view of velocity space |
| `velocity/camera`           | Pinhole, Transform3D | static             | looks down on the velocity window (half side ``velocity_window``) around 0: the origin of the view "velocity space" |
| `velocity/dangerous`        | Mesh3D             | VO frames            | the VO cones filled (their union: the dangerous region), each clipped to the square of FILL_REACH velocity windows; triangles, z = -0.01 |
| `velocity/cone_edges`       | LineStrips2D       | VO frames            | the two edges of each cone, from the apex to the border of that square |
| `velocity/cones`            | LineStrips2D       | VO frames            | per cone: apex, apex + L left, apex + L right, apex; L = 3 v_max (data for readers; hidden in the views) |
| `velocity/rav`              | Points2D           | VO frames            | sampled reachable avoidance velocities (eq. 4) |
| `velocity/wedge`            | LineStrips2D       | VO frames            | MV wedge: 0, arc of radius v_max over goal_angle -+ half_angle, 0 |
| `velocity/chosen`           | Arrows2D           | VO frames            | 0 -> chosen velocity; component `fallback` |
| `velocity/limits/max_speed` | LineStrips2D       | static               | circle of radius v_max around 0 |
| `velocity/limits/too_fast`  | Mesh3D             | static               | the ring outside v_max, filled (z = -0.02): it covers the part of the acceleration disc that is not reachable |
| `velocity/limits/accel`     | LineStrips2D, Transform3D | static + every frame | circle of radius max_accel dt; translated to v_k each frame (its children move with it) |
| `velocity/limits/accel/reachable` | Mesh3D       | static               | the acceleration disc filled (z = -0.03): under the ring and the cones, what shows of it is RV, and of RV outside the cones, RAV |
| `velocity/limits/accel/camera` | Pinhole, Transform3D | static          | looks down on a window of half side ``reach_window`` around v_k: the origin of the view "reachable velocities" |
| `velocity/current`          | Points2D           | every frame          | the robot's velocity v_k |
| `series/distance_to_goal`   | Scalars            | every frame          | distance from p_k to p_G [m] |
| `series/clearance`          | Scalars            | finite frames        | swept surface clearance [m]; none when there are no obstacles |
| `series/speed`              | Scalars            | every frame          | speed of v_k [m/s] |
| `series/v`, `series/omega`  | Scalars            | every frame, turning | the (v [m/s], omega [rad/s]) held over the step that ended at the frame |
| `series/mode`               | Scalars            | every frame          | index of the planner mode in `modes` |
| `series/force/attractive`   | Scalars, Clear     | frames with forces   | magnitude of F_att; a Clear at the first frame of each stretch without forces (a gap in the plot) |
| `series/force/repulsive`    | Scalars, Clear     | frames with forces   | magnitude of F_rep; gaps as above |
| `series/force/total`        | Scalars, Clear     | frames with forces   | magnitude of F; gaps as above |
| `series/sa/temperature`     | Scalars, Clear     | SA frames            | T_i (eq. 19); a Clear where SA stops |
| `series/sa/cost`            | Scalars, Clear     | SA frames            | C of the current SA point (eq. 17); a Clear where SA stops |
| `series/sa/accepted`        | Scalars            | SA, candidate drawn  | 1 if the candidate was accepted, else 0 |
| `events/mode`               | TextLog            | frames with an event | "iapf -> mvvo: local_minimum", level INFO |
| `events/collision`          | TextLog            | the contact frame    | "collision with obstacle i ...: overlap ... m", level WARN |
| `run/config`                | TextDocument       | static               | the resolved config YAML (text/plain) |
| `run/scenario`              | TextDocument       | static               | the scenario as simulated (a family's drawn layout included) |
| `run/result`                | AnyValues          | static, at close     | outcome, steps, planner, scenario, seed, dt |
| `__properties/run`          | recording property | static               | planner, scenario, seed, dt, modes (a,b), robot_radius, goal_tolerance, max_speed, max_accel, optimal_path_length (NaN: none), optimal_path_kind, stopped_speed, discomfort_distance (the metrics' parameters) |

A dynamic world (agents, or several robots: the loop's ``WorldFrame``s) and
a scene of several robots add (none of it in a run of one robot without agents):

| path                        | archetype          | logged               | content |
|-----------------------------|--------------------|----------------------|---------|
| `world/obstacles`           | Points2D, AnyValues | every team frame    | from the WorldFrames (frames 0..K_team, not robot 0's frames, which stop where it ends): the discs and their exact `position` and `step_velocity` (the velocity of the step that ended at the frame), float64 |
| `world/obstacles`           | AnyValues          | static, agents       | per disc: `behaviour` (constant_velocity for the others), `goal` (NaN: none), `sees_robot`, `loop`, `max_speed` (NaN: not an agent) |
| `world/obstacles/goals`     | Points2D           | static, agents       | the goals of the agents that have one, small red points |
| `world/obstacles/routes`    | LineStrips2D       | static, agents       | each such agent's start -> goal, thin translucent red |
| `world/robots`              | Points2D, AnyValues | every team frame, R > 1 | one point per robot, in order, each in its colour (label: its index); exact `position` and `velocity` (an ended robot at rest), float64 |
| `robots/<i>/...`            | as robot 0's       | as robot 0's         | robot i >= 1: the same sub-paths as robot 0's (`robots/1/world/robot`, `robots/1/world/trail`, `robots/1/world/goal`, `robots/1/velocity/cones`, `robots/1/series/speed`, `robots/1/run/result`, ...), its own frames, modes, radius, limits, goal and optimal path; no `world/obstacles` of its own, no `run/config` |
| `run/robot_collisions`      | AnyValues          | static, at close, R > 1 | the robot-robot contacts (Episode.robot_collisions): `step`, `first`, `second` (int64, first < second) |
| `__properties/robot_<i>`    | recording property | static               | robot i's run properties, the keys of `__properties/run` |

Robot 0 keeps the root paths. In a scene of several robots every goal
takes its robot's colour; robot i's colour is ``robot_color(i)``.

"Decision frames" are frames 0..K-1; the last frame K (no diagnostics) logs
the world, `velocity/current`, `velocity/limits/accel` and the series but no
decision. An entity drawn only on some frames (forces, command, SA, VO) gets
a row with 0 instances at the first frame where it is absent, which clears it
in the viewer; later absent frames send nothing (latest-at semantics keep it
cleared). The series of such quantities get an ``rr.Clear`` at that frame
instead (a Clear, not a NaN: readers see the series' values only).

Velocity space in the viewer: rerun 0.41 has no filled 2D polygon, and a 2D
view draws 3D meshes only when its origin is a pinhole camera. The two
velocity views therefore look through the cameras above (straight down on
the plane z = 0, where the 2D entities lie; a plane seen square-on has no
perspective distortion); the fills are opaque meshes just below that plane,
ordered by depth: the acceleration disc, the ring beyond v_max, the cones.

Precision: rerun stores 2D geometry as float32. So that metrics recomputed
from the log equal those of the live episode, the exact float64 values ride
along as extra components: `world/robot` has `time`, `position` and
`velocity`; `world/goal` has `position`; `world/obstacles` (static) has
`radius`, `from_wall`, `initial_position` (the centres at t = 0) and
`velocity` (constant), from which the metrics integrate the obstacles'
exact positions; a dynamic world logs them per frame instead (above).
Series are float64. Obstacle positions, forces, cones and the other drawn
geometry are float32.
"""

from __future__ import annotations

import dataclasses
import math
import os
import re
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from research.config import KinematicsConfig, MetricsConfig, SensingConfig
from research.world.scenario import Scenario

# Timelines
STEP = "step"
SIM_TIME = "sim_time"

# Entity paths
WORLD = "world"
GOAL = "world/goal"
ROBOT = "world/robot"
TRAIL = "world/trail"
OBSTACLES = "world/obstacles"
PATH = "world/path"
OPTIMAL_PATH = "world/optimal_path"
HEADING = "world/robot/heading"  # a turning robot (robot.kinematics not holonomic): its heading, an arrow
SENSOR = "world/robot/sensor"  # limited sensing: the range and field of view, an outline
PERCEIVED = "world/perceived_obstacles"  # imperfect sensing: the discs the planner was told of
FORCES = {
    "attractive": "world/forces/attractive",
    "repulsive": "world/forces/repulsive",
    "total": "world/forces/total",
}
COMMAND = "world/command"
SA_CANDIDATE = "world/sa/candidate"
SA_WAYPOINT = "world/sa/waypoint"
VELOCITY = "velocity"
VELOCITY_CAMERA = "velocity/camera"
DANGEROUS = "velocity/dangerous"
CONE_EDGES = "velocity/cone_edges"
VO_CONES = "velocity/cones"
VO_RAV = "velocity/rav"
VO_WEDGE = "velocity/wedge"
VO_CHOSEN = "velocity/chosen"
LIMIT_SPEED = "velocity/limits/max_speed"
TOO_FAST = "velocity/limits/too_fast"
LIMIT_ACCEL = "velocity/limits/accel"
REACHABLE = "velocity/limits/accel/reachable"
REACH_CAMERA = "velocity/limits/accel/camera"
CURRENT_VELOCITY = "velocity/current"
SERIES_DISTANCE = "series/distance_to_goal"
SERIES_CLEARANCE = "series/clearance"
SERIES_SPEED = "series/speed"
SERIES_MODE = "series/mode"
SERIES_V = "series/v"  # a turning robot: its commanded speed v [m/s]
SERIES_OMEGA = "series/omega"  # and yaw rate omega [rad/s]
SERIES_FORCE = {name: f"series/force/{name}" for name in FORCES}
SERIES_RULES = "series/rules"  # a planner's own rules: series/rules/<name> (Diagnostics.rules, VODiagnostics.rules)
# the rules' panels: (title, names), one panel per unit; a name not listed gets a panel of its own
RULE_PANELS = (
    ("rules [m/s]: speed rule's speed, orange; goal ray's fastest safe speed, green", ("speed", "goal_ray_speed")),
    ("rules [s]: time to collision at full speed along the force, orange; MVVO's minimum dwell, blue; "
     "MV fallback's time to collision, red; evasion path's first contact, purple",
     ("speed_ttc", "dwell", "fallback_ttc", "evade_contact")),
    ("rules [m]: travel after which the goal-aware cones are cut", ("goal_travel",)),
    ("rules [-]: MVVO escalation level, orange; moving cones left out, blue; evasion 1, red",
     ("escalation", "cones_left_out", "evade")),
)
ORANGE, GREEN_LINE, BLUE_LINE, RED_LINE = (255, 150, 40), (60, 200, 60), (60, 140, 255), (230, 60, 60)
PURPLE_LINE = (190, 110, 255)
# the colours the titles name: two lines orange and green, three or four orange, blue, red and purple
RULE_COLORS = {name: colour for _, names in RULE_PANELS
               for name, colour in zip(names, (ORANGE, GREEN_LINE) if len(names) == 2 else
                                       (ORANGE, BLUE_LINE, RED_LINE, PURPLE_LINE))}
SERIES_SA_TEMPERATURE = "series/sa/temperature"
SERIES_SA_COST = "series/sa/cost"
SERIES_SA_ACCEPTED = "series/sa/accepted"
EVENTS = "events/mode"
COLLISIONS = "events/collision"
CONFIG = "run/config"
SCENARIO = "run/scenario"
RESULT = "run/result"
PROPERTIES_NAME = "run"  # rec.send_property(PROPERTIES_NAME, ...) stores it at PROPERTIES
PROPERTIES = "__properties/run"
# a dynamic world (agents, or several robots) and a scene of several robots
ROBOTS = "world/robots"  # every robot at every team frame, in order
AGENT_GOALS = "world/obstacles/goals"  # the agents' goals
AGENT_ROUTES = "world/obstacles/routes"  # each agent's start -> goal
TEAM = "robots"  # robot i >= 1 under robots/<i>/ (``robot_prefix``)
ROBOT_COLLISIONS = "run/robot_collisions"  # robot-robot contacts: step, first, second
ROBOT_COLLISION_FIELDS = ("step", "first", "second")

# Extra float64 components (see "Precision" above)
EXACT_TIME = "time"
EXACT_POSITION = "position"
EXACT_VELOCITY = "velocity"
EXACT_RADIUS = "radius"
INITIAL_POSITION = "initial_position"
FROM_WALL = "from_wall"
FALLBACK = "fallback"
STEP_VELOCITY = "step_velocity"  # a dynamic world's obstacles: the velocity of the step that ended at the frame
# the agents' static properties on world/obstacles, one per disc
BEHAVIOUR = "behaviour"
AGENT_GOAL = "goal"
SEES_ROBOT = "sees_robot"
LOOP = "loop"
MAX_SPEED = "max_speed"

# Drawing constants
CONE_LENGTH = 3.0  # cone edges are drawn CONE_LENGTH * max_speed long [m/s]
CIRCLE_SEGMENTS = 64
ARC_SEGMENTS = 24
FILL_SEGMENTS = 96  # of the filled acceleration disc and the ring beyond v_max
MAP_MARGIN = 0.05  # the map shows the scenario's bounds plus this fraction of their larger side
SERIES_HEADROOM = 0.05  # y axes end this fraction above the largest value
# The velocity cameras: CAMERA_HEIGHT above the plane (in m/s, like the
# plane), an image of IMAGE_SIZE pixels a side. The fills lie FILL_DEPTH
# below the plane: seen from CAMERA_HEIGHT they shrink by 0.03 % at most, a
# fraction of a pixel at the window's border.
CAMERA_HEIGHT = 100.0
IMAGE_SIZE = 1000
FILL_DEPTH = {DANGEROUS: -0.01, TOO_FAST: -0.02, REACHABLE: -0.03}
# The fills cover FILL_REACH times the velocity window: a view wider or
# taller than square shows the window and more, filled to its border.
FILL_REACH = 2.0
# Cones clipped and fanned at once [count]: a chunk of a VO planner's frames
# holds tens of thousands, and in one pass their arrays outgrow the cache
# (four times slower per cone than in blocks of this size).
FILL_BLOCK = 4096

BLUE = (40, 110, 255)
ROBOT_COLOR = (255, 170, 0)
RED = (220, 40, 40)
DARK_RED = (130, 20, 20)
FORCE_COLORS = {"attractive": (60, 200, 60), "repulsive": (230, 60, 60), "total": (240, 240, 240)}
COMMAND_COLOR = (0, 200, 255)
SA_CANDIDATE_COLOR = (190, 110, 255)
SA_WAYPOINT_COLOR = (255, 0, 255)
GREY = (140, 140, 140)
PATH_COLOR = (255, 225, 150)
PERCEIVED_COLOR = (80, 200, 255, 140)  # translucent cyan over the red true discs
SENSOR_COLOR = (80, 200, 255)
HEADING_LENGTH = 2.0  # the heading arrow, in robot radii
HEADING_COLOR = (255, 255, 255)  # white: it crosses the orange robot and the yellow trail
OPTIMAL_COLOR = (200, 200, 200)  # the lower-bound path: a thin light line under the real one
DANGEROUS_COLOR = (105, 40, 45)  # the cones' union, dark red under their bright edges
TOO_FAST_COLOR = (48, 48, 52)  # faster than v_max: a grey just above the viewer's background
REACHABLE_COLOR = (45, 135, 70)  # RV; the green left outside the cones is RAV
TEMPERATURE_COLOR = (255, 120, 0)
# robots 1, 2, ... (robot 0 is ROBOT_COLOR): apart from the obstacles' red,
# the forces' green, the command's cyan and SA's violet
TEAM_COLORS = ((120, 200, 255), (200, 140, 255), (120, 230, 160), (255, 130, 190), (240, 240, 110))
AGENT_ROUTE_COLOR = (220, 40, 40, 110)  # translucent red: under the discs that walk it


def partial_path(path: Path) -> Path:
    """Where the log of ``path`` is written until its footer is: ``<path>.partial``."""
    return path.with_name(path.name + ".partial")


def recording_id_for(config_yaml: str) -> str:
    """The recording id of a run: uuid5 of its resolved config text, so the
    same config (seed included) gives the same id and different ones differ."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, config_yaml))


def application_id_for(scenario: str, planner: str) -> str:
    """The application id of a run's log: one per scenario and planner.

    A viewer keeps one blueprint per application id: with a shared id, a log
    opened after another one showed the other one's layout (its map bounds,
    its panels). Runs that differ only by seed share the layout and the id (a
    family's scenario name carries its seed: each drawn layout has its own).
    rerun 0.41 takes letters, digits, ``_`` and ``-`` in an id as they are
    (it renames others, with a hash); other characters become ``_``."""
    return "-".join(["research", *(re.sub(r"[^A-Za-z0-9_]", "_", part) for part in (scenario, planner))])


# --------------------------------------------------------------------------
# geometry of the drawings (pure)
# --------------------------------------------------------------------------


def cone_strips(apex: np.ndarray, left: np.ndarray, right: np.ndarray, length: float) -> np.ndarray:
    """Closed outlines of velocity cones: (M, 2) apex, unit edge directions
    left and right, edge length [m/s] -> (M, 4, 2) apex, apex + length left,
    apex + length right, apex."""
    apex = np.asarray(apex, dtype=float).reshape(-1, 2)
    return np.stack(
        [apex, apex + length * np.asarray(left).reshape(-1, 2), apex + length * np.asarray(right).reshape(-1, 2), apex],
        axis=1,
    )


def wedge_strip(goal_angle: float, half_angle: float, radius: float, segments: int = ARC_SEGMENTS) -> np.ndarray:
    """The MV wedge outline: (segments + 3, 2) from 0 to the arc of ``radius``
    over goal_angle - half_angle .. goal_angle + half_angle, and back to 0."""
    a = np.linspace(goal_angle - half_angle, goal_angle + half_angle, segments + 1)
    arc = radius * np.column_stack([np.cos(a), np.sin(a)])
    zero = np.zeros((1, 2))
    return np.vstack([zero, arc, zero])


def circle_strips(centers: np.ndarray, radius: float, segments: int = CIRCLE_SEGMENTS) -> np.ndarray:
    """Closed circles: centers (C, 2) -> (C, segments + 1, 2)."""
    a = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    ring = radius * np.column_stack([np.cos(a), np.sin(a)])
    ring[-1] = ring[0]  # closed exactly
    return np.asarray(centers, dtype=float).reshape(-1, 1, 2) + ring[None, :, :]


def velocity_window(max_speed: float, reach: float) -> float:
    """Half side [m/s] of the square around 0 that the velocity-space view
    shows: 1.25 v_max, and at least v_max + 1.5 reach (reach = max_accel dt),
    so that every reachable velocity and a margin around it are inside."""
    return max(1.25 * max_speed, max_speed + 1.5 * reach)


def reach_window(max_speed: float, reach: float) -> float:
    """Half side [m/s] of the square around v_k that the reachable-velocities
    view shows: the acceleration disc (radius reach) and a margin."""
    return min(1.6 * reach, velocity_window(max_speed, reach))


def clip_to_square(triangles: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Triangles (N, 3, 2) clipped to the square |x|, |y| <= half.

    Returns the convex polygons (N, 19, 2), their vertices counter-clockwise
    and padded with zeros after the first ``counts`` (N,) (fewer than 3: the
    triangle misses the square). A polygon's vertices are among the
    triangle's corners inside the square, the square's corners inside the
    triangle and the crossings of the two outlines (3 + 4 + 12 candidates),
    sorted by angle around their mean; a vertex found twice (a corner on an
    edge) makes a triangle of zero area, which draws nothing."""
    tri = np.asarray(triangles, dtype=float).reshape(-1, 3, 2)
    n = tri.shape[0]
    eps = 1e-9 * max(half, 1.0)
    corner_in = np.all(np.abs(tri) <= half + eps, axis=2)
    square = half * np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    a = tri
    e = np.roll(tri, -1, axis=1) - tri  # edge i: a_i -> a_i+1
    rel = square[None, None, :, :] - a[:, :, None, :]
    side = e[:, :, None, 0] * rel[..., 1] - e[:, :, None, 1] * rel[..., 0]  # (N, 3, 4)
    area2 = e[:, 0, 0] * e[:, 1, 1] - e[:, 0, 1] * e[:, 1, 0]
    orient = np.sign(area2)[:, None, None]
    square_in = np.all(side * orient >= -eps * np.abs(area2)[:, None, None], axis=1) & (np.abs(area2) > 0)[:, None]
    crossings, crossing_ok = [], []
    for axis in (0, 1):
        for value in (-half, half):
            d = e[..., axis]
            with np.errstate(divide="ignore", invalid="ignore"):  # d = 0: masked by ok
                t = (value - a[..., axis]) / d
                p = a + t[..., None] * e
            ok = (d != 0.0) & (t >= 0.0) & (t <= 1.0) & (np.abs(p[..., 1 - axis]) <= half + eps)
            crossings.append(p)
            crossing_ok.append(ok)
    candidates = np.concatenate([tri, np.broadcast_to(square, (n, 4, 2)), *crossings], axis=1)
    valid = np.concatenate([corner_in, square_in, *crossing_ok], axis=1)
    candidates = np.where(valid[..., None], candidates, 0.0)
    counts = valid.sum(axis=1)
    centre = candidates.sum(axis=1) / np.maximum(counts, 1)[:, None]
    angle = np.arctan2(candidates[..., 1] - centre[:, None, 1], candidates[..., 0] - centre[:, None, 0])
    order = np.argsort(np.where(valid, angle, np.inf), axis=1, kind="stable")
    return np.take_along_axis(candidates, order[..., None], axis=1), counts


def fan_triangles(polygons: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Convex polygons (N, P, 2) with ``counts`` (N,) vertices each -> their
    fan triangles (p_0, p_i, p_i+1) stacked (T, 3, 2), and how many each
    polygon gave (N,): max(count - 2, 0)."""
    n, p = polygons.shape[:2]
    first = np.broadcast_to(polygons[:, :1], (n, p - 2, 2))
    fans = np.stack([first, polygons[:, 1:-1], polygons[:, 2:]], axis=2)
    keep = np.arange(2, p)[None, :] < counts[:, None]
    return fans[keep], keep.sum(axis=1)


def cone_triangles(apex: np.ndarray, left: np.ndarray, right: np.ndarray, half: float) -> np.ndarray:
    """Each velocity cone (apex, unit edge directions left, right; M of each)
    as a triangle (M, 3, 2) long enough to hold the cone's part in the square
    |x|, |y| <= half: every point there is within D = |apex| + sqrt(2) half of
    the apex, and a cone of half-angle theta truncated at edge length
    D / cos(theta) holds all its points up to D along its axis (cos theta at
    least 0.05: a cone as wide as a half-plane is drawn as 87 degrees)."""
    apex = np.asarray(apex, dtype=float).reshape(-1, 2)
    left = np.asarray(left, dtype=float).reshape(-1, 2)
    right = np.asarray(right, dtype=float).reshape(-1, 2)
    cos_half = np.sqrt(np.clip((1.0 + np.sum(left * right, axis=1)) / 2.0, 0.0, 1.0))
    length = (np.hypot(apex[:, 0], apex[:, 1]) + math.sqrt(2.0) * half) / np.maximum(cos_half, 0.05)
    return np.stack([apex, apex + length[:, None] * left, apex + length[:, None] * right], axis=1)


def ray_segments(origins: np.ndarray, directions: np.ndarray, half: float) -> tuple[np.ndarray, np.ndarray]:
    """Rays (R, 2) origins, (R, 2) directions clipped to the square |x|, |y|
    <= half (slab method): segments (R, 2, 2) and whether each ray meets the
    square (R,) (where not, its segment is meaningless)."""
    o = np.asarray(origins, dtype=float).reshape(-1, 2)
    d = np.asarray(directions, dtype=float).reshape(-1, 2)
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-half - o) / d, (half - o) / d
    inside = np.abs(o) <= half
    lo = np.where(d != 0.0, np.minimum(t1, t2), np.where(inside, -np.inf, np.inf))
    hi = np.where(d != 0.0, np.maximum(t1, t2), np.where(inside, np.inf, -np.inf))
    enter = np.maximum(lo.max(axis=1), 0.0)
    leave = hi.min(axis=1)
    hit = enter <= leave
    enter, leave = np.where(hit, enter, 0.0), np.where(hit, leave, 0.0)
    return np.stack([o + enter[:, None] * d, o + leave[:, None] * d], axis=1), hit


def disc_triangles(radius: float, segments: int = FILL_SEGMENTS) -> np.ndarray:
    """A disc of ``radius`` around 0 as a fan of (segments, 3, 2) triangles."""
    a = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    ring = radius * np.column_stack([np.cos(a), np.sin(a)])
    return np.stack([np.zeros((segments, 2)), ring[:-1], ring[1:]], axis=1)


def ring_triangles(inner: float, outer: float, segments: int = FILL_SEGMENTS) -> np.ndarray:
    """The ring inner <= |v| <= outer as (2 segments, 3, 2) triangles."""
    a = np.linspace(0.0, 2.0 * math.pi, segments + 1)
    unit = np.column_stack([np.cos(a), np.sin(a)])
    i0, i1, o0, o1 = inner * unit[:-1], inner * unit[1:], outer * unit[:-1], outer * unit[1:]
    return np.concatenate([np.stack([i0, o0, o1], axis=1), np.stack([i0, o1, i1], axis=1)])


def _mesh_vertices(triangles: np.ndarray, depth: float) -> np.ndarray:
    """(T, 3, 2) triangles -> (3 T, 3) vertex positions at z = depth: a
    Mesh3D without indices reads each three positions as a triangle."""
    flat = np.asarray(triangles, dtype=float).reshape(-1, 2)
    return np.column_stack([flat, np.full(len(flat), depth)])


# --------------------------------------------------------------------------
# helpers for column batches
# --------------------------------------------------------------------------


def _vec2_column(values: np.ndarray) -> pa.Array:
    """(n, 2) float64 -> an arrow array of n fixed-size lists of 2 doubles."""
    flat = pa.array(np.ascontiguousarray(values, dtype=np.float64).reshape(-1))
    return pa.FixedSizeListArray.from_arrays(flat, 2)


def _scalar_value(value: str | int | float) -> pa.Array:
    """One property value as a typed arrow array. Explicit types keep rerun's
    process-wide AnyValues type cache out of the way."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool) or not isinstance(value, (str, int, float)):
        raise TypeError(f"a recording property must be str, int or float, got {value!r}")
    if isinstance(value, str):
        return pa.array([value], pa.string())
    if isinstance(value, int):
        return pa.array([value], pa.int64())
    return pa.array([value], pa.float64())


def _any_values(values: dict[str, str | int | float]) -> rr.AnyValues:
    return rr.AnyValues(**{k: _scalar_value(v) for k, v in values.items()})


def _emit_mask(lengths: np.ndarray, visible: bool) -> tuple[np.ndarray, bool]:
    """Which frames of a sometimes-drawn entity need a row: those with
    instances, and the first frame of each absence (its empty row clears the
    entity in the viewer). ``visible``: the entity had instances at the frame
    before this chunk. Returns the mask and the visibility after the chunk."""
    present = lengths > 0
    before = np.concatenate([[visible], present[:-1]])
    return present | before, bool(present[-1]) if present.size else visible


def velocity_camera(half: float) -> list:
    """A pinhole CAMERA_HEIGHT above the plane z = 0, looking straight down
    (x right, y up: RUB) on the square of half side ``half``, which fills its
    IMAGE_SIZE x IMAGE_SIZE image."""
    focal = IMAGE_SIZE / 2.0 * CAMERA_HEIGHT / half
    return [
        rr.Transform3D(translation=[0.0, 0.0, CAMERA_HEIGHT]),
        rr.Pinhole(focal_length=focal, width=IMAGE_SIZE, height=IMAGE_SIZE, camera_xyz=rr.ViewCoordinates.RUB),
    ]


# --------------------------------------------------------------------------
# the layout
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class Shown:
    """What one episode's log holds, which its layout shows (and no more).

    ranges: series path -> (lowest, highest) value logged
    (a path absent: never logged). forces, vo, sa: the planner returned them
    on some frame; events: a mode switch or a collision was logged;
    optimal_path: the bound's path is drawn; perceived: imperfect sensing's
    discs are drawn; heading: a turning robot's heading is drawn."""

    ranges: dict[str, tuple[float, float]]
    forces: bool = False
    vo: bool = False
    sa: bool = False
    events: bool = False
    optimal_path: bool = False
    perceived: bool = False
    heading: bool = False


def map_bounds(scenario: Scenario) -> tuple[float, float, float, float]:
    """(xmin, ymin, xmax, ymax) [m] the map view shows: the scenario's bounds
    and a margin of MAP_MARGIN of their larger side on every side."""
    xmin, ymin, xmax, ymax = (float(b) for b in scenario.bounds)
    m = MAP_MARGIN * max(xmax - xmin, ymax - ymin)
    return xmin - m, ymin - m, xmax + m, ymax + m


def _y_axis(low: float, high: float, *, floor: float | None = 0.0, ceiling: float | None = None) -> rrb.ScalarAxis:
    """A fixed y range from ``floor`` (None: the lowest value) to the highest
    value plus SERIES_HEADROOM of the span, or ``ceiling``: an auto range
    magnifies float noise (a constant speed drew as 0.49999999999 .. 0.5)."""
    lo = min(low, floor) if floor is not None else low
    hi = ceiling if ceiling is not None else high + SERIES_HEADROOM * max(high - lo, abs(high), 1e-9)
    if not hi > lo:
        hi = lo + 1.0
    return rrb.ScalarAxis(range=(lo, hi), zoom_lock=False)


def _series_view(name: str, contents: list[str], axis: rrb.ScalarAxis) -> rrb.TimeSeriesView:
    """A time series over the whole episode, the same on every panel: an x
    range unbounded at both ends is the timeline's whole range, on either
    timeline (without one the viewer opened on a window of 25-60 s around
    the cursor; an absolute range in seconds read as steps on ``step``). No
    legend: a legend covers a corner of the plot, and every corner holds data
    in some episode; the title names the series and their colours instead."""
    view_range = rr.TimeRange(start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.infinite())
    return rrb.TimeSeriesView(
        name=name,
        contents=contents,
        axis_x=rrb.TimeAxis(view_range=view_range, zoom_lock=False),
        axis_y=axis,
        plot_legend=rrb.PlotLegend(visible=False),
    )


def series_views(scenario: Scenario, modes: tuple[str, ...], shown: Shown, prefix: str = "") -> list[rrb.View]:
    """The time-series panels of an episode, in reading order; a quantity the
    episode never logged has no panel, nor has the mode of a one-mode planner.
    ``prefix``: the robot's (``robot_prefix``)."""
    r = shown.ranges

    def at(*paths: str) -> list[str]:
        return [f"/{prefix}{p}" for p in paths]

    views: list[rrb.View] = []
    if SERIES_DISTANCE in r:
        views.append(_series_view("distance to goal [m]", at(SERIES_DISTANCE), _y_axis(*r[SERIES_DISTANCE])))
    if SERIES_CLEARANCE in r:
        views.append(_series_view("clearance [m]", at(SERIES_CLEARANCE),
                                  _y_axis(*r[SERIES_CLEARANCE], floor=min(0.0, r[SERIES_CLEARANCE][0]))))
    if SERIES_SPEED in r:
        views.append(_series_view("speed [m/s]", at(SERIES_SPEED),
                                  _y_axis(0.0, scenario.max_speed, ceiling=(1 + SERIES_HEADROOM) * scenario.max_speed)))
    if SERIES_V in r:
        views.append(_series_view("commanded v [m/s], orange; omega [rad/s], blue", at(SERIES_V, SERIES_OMEGA),
                                  _y_axis(min(r[SERIES_V][0], r[SERIES_OMEGA][0]), max(r[SERIES_V][1], r[SERIES_OMEGA][1]))))
    if len(modes) > 1 and SERIES_MODE in r:
        names = ", ".join(f"{i} = {m}" for i, m in enumerate(modes))
        views.append(_series_view(f"mode ({names})", at(SERIES_MODE),
                                  rrb.ScalarAxis(range=(-0.25, len(modes) - 0.75), zoom_lock=False)))
    force_paths = [p for p in SERIES_FORCE.values() if p in r]
    if shown.forces and force_paths:
        high = max(r[p][1] for p in force_paths)
        views.append(_series_view("|F| [field units]: attractive green, repulsive red, total white",
                                  at(*force_paths), _y_axis(0.0, high)))
    if shown.sa and SERIES_SA_TEMPERATURE in r:
        views.append(_series_view("SA temperature T (eq. 19); dots: accepted 1/0",
                                  at(SERIES_SA_TEMPERATURE, SERIES_SA_ACCEPTED),
                                  _y_axis(0.0, max(r[SERIES_SA_TEMPERATURE][1], 1.0))))
    if shown.sa and SERIES_SA_COST in r:
        views.append(_series_view("SA cost C (eq. 17)", at(SERIES_SA_COST), _y_axis(*r[SERIES_SA_COST])))
    rules = sorted(p for p in r if p.startswith(SERIES_RULES + "/"))
    panels = [(title, [f"{SERIES_RULES}/{n}" for n in names]) for title, names in RULE_PANELS]
    listed = {p for _, paths in panels for p in paths}
    panels += [(p.rsplit("/", 1)[1], [p]) for p in rules if p not in listed]
    for title, paths in panels:
        paths = [p for p in paths if p in r]
        if paths:
            views.append(_series_view(title, at(*paths), _y_axis(min(r[p][0] for p in paths),
                                                                 max(r[p][1] for p in paths))))
    if shown.events:
        views.append(rrb.TextLogView(
            name="events: mode switches, collisions",
            contents=at(EVENTS, COLLISIONS),
            columns=rrb.TextLogColumns(
                timeline_columns=[SIM_TIME],
                text_log_columns=["LogLevel", "Body"],
            ),
        ))
    return views


def sensor_outline(position: np.ndarray, heading: np.ndarray, max_range: float, fov: float,
                   bounds) -> np.ndarray | None:
    """The sensor's outline at each frame (n, ARC_SEGMENTS + 3, 2) [m]: the
    sector of ``max_range`` [m] and full angle ``fov`` [rad] centred on the
    heading, from the robot centre (a circle when fov is all around; rays
    across the map when the range is unlimited); None when it sees
    everything (nothing to draw)."""
    all_round = fov >= 2.0 * math.pi
    if all_round and math.isinf(max_range):
        return None
    xmin, ymin, xmax, ymax = bounds
    reach = max_range if math.isfinite(max_range) else 2.0 * math.hypot(xmax - xmin, ymax - ymin)
    half = math.pi if all_round else 0.5 * fov
    t = np.linspace(-half, half, ARC_SEGMENTS + 1)
    angles = heading[:, None] + t[None, :]  # (n, ARC_SEGMENTS + 1)
    arc = position[:, None, :] + reach * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    if all_round:  # the circle, closed on itself (the two ends repeat it)
        return np.concatenate([arc, arc[:, :1], arc[:, :1]], axis=1)
    centre = position[:, None, :]
    return np.concatenate([centre, arc, centre], axis=1)


def _map_view(scenario: Scenario, members: list[tuple[Scenario, tuple[str, ...], Shown]], agents: bool) -> rrb.View:
    """The map of every robot of ``members`` (robot 0 first), each with its
    trail up to the time cursor and its whole path hidden."""
    xmin, ymin, xmax, ymax = map_bounds(scenario)
    both_timelines = [rrb.VisibleTimeRange(timeline, start=rrb.TimeRangeBoundary.infinite(),
                                           end=rrb.TimeRangeBoundary.cursor_relative())
                      for timeline in (SIM_TIME, STEP)]
    shown = [s for _, _, s in members]
    team = len(members) > 1
    overrides = {}
    for i in range(len(members)):
        overrides[f"/{robot_prefix(i)}{TRAIL}"] = rrb.VisibleTimeRanges(both_timelines)
        overrides[f"/{robot_prefix(i)}{PATH}"] = rrb.EntityBehavior(visible=False)
    return rrb.Spatial2DView(
        name="map [m]: " + ("robots and their trails up to now, each in its colour, goals too" if team
                            else "trail up to now, yellow")
             + ("; shortest path, grey" if any(s.optimal_path for s in shown) else "")
             + ("; heading, white" if any(s.heading for s in shown) else "")
             + ("; what the planner perceived, cyan over the true discs, red; the sensor's view"
                if any(s.perceived for s in shown) else "")
             + ("; agents' goals and routes, red" if agents else ""),
        origin="/",
        contents=[f"/{WORLD}/**"] + [f"/{robot_prefix(i)}{WORLD}/**" for i in range(1, len(members))],
        # in the root's coordinates, where y is flipped
        visual_bounds=rrb.VisualBounds2D(x_range=[xmin, xmax], y_range=[-ymax, -ymin]),
        overrides=overrides,
    )


def _robot_body(scenario: Scenario, members: list[tuple[Scenario, tuple[str, ...], Shown]], index: int,
                agents: bool, name: str | None = None) -> rrb.Container:
    """Robot ``index``'s layout: the map (of every robot), its velocity
    space and reachable velocities when its planner has a velocity-space
    picture, and its time series."""
    robot_scenario, modes, shown = members[index]
    prefix = robot_prefix(index)
    world = _map_view(scenario, members, agents)
    series = series_views(robot_scenario, modes, shown, prefix)
    named = {} if name is None else {"name": name}
    if not shown.vo:
        columns = 2 if len(series) > 3 else 1
        return rrb.Horizontal(world, rrb.Grid(*series, grid_columns=columns), column_shares=[1, 1], **named)
    image = rrb.VisualBounds2D(x_range=[0, IMAGE_SIZE], y_range=[0, IMAGE_SIZE])
    hidden = {f"/{prefix}{VO_CONES}": rrb.EntityBehavior(visible=False)}
    velocity = rrb.Spatial2DView(
        name="velocity space [m/s]: VO cones red, RV green, |v| > v_max grey",
        origin=f"/{prefix}{VELOCITY_CAMERA}",
        # RAV's samples show in the zoom; here RAV is the green outside the cones
        contents=[f"+ /{prefix}{VELOCITY}/**", f"- /{prefix}{VO_RAV}", f"- /{prefix}{REACH_CAMERA}"],
        visual_bounds=image,
        overrides=hidden,
    )
    reach = rrb.Spatial2DView(
        name="reachable velocities around v_k [m/s]: RAV green, samples white",
        origin=f"/{prefix}{REACH_CAMERA}",
        contents=[f"+ /{prefix}{VELOCITY}/**", f"- /{prefix}{VELOCITY_CAMERA}"],
        visual_bounds=image,
        overrides=hidden,
    )
    if not series:
        return rrb.Horizontal(world, velocity, reach, column_shares=[1, 1, 1], **named)
    top = rrb.Horizontal(world, velocity, reach, column_shares=[1, 1, 1])
    return rrb.Vertical(top, rrb.Grid(*series, grid_columns=3), row_shares=[1, 1], **named)


def run_blueprint(scenario: Scenario, modes: tuple[str, ...], shown: Shown,
                  team: tuple[tuple[Scenario, tuple[str, ...], Shown], ...] = (), *,
                  agents: bool = False) -> rrb.Blueprint:
    """The layout of one episode's log.

    The map (the scenario's bounds and a margin; the trail up to the time
    cursor), then for a planner with a velocity-space picture the velocity
    space (a window of ``velocity_window`` around 0) and the reachable
    velocities (``reach_window`` around v_k), all three in a row above the
    time series; without one, the map beside the time series. The 2D views
    of the map take the root as origin: a view does not apply its origin's own
    transform, so the y-flip logged on ``world`` shows only from above it.

    ``team``: robots 1..R-1 of a scene of several robots, each as (its
    scene, its planner's modes, what it logged): one tab per robot ("robot
    i"), each with the map of every robot and that robot's own velocity
    views and series. ``agents``: the scene has agents (their goals on the map).
    """
    members = [(scenario, modes, shown), *team]
    panels = [rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
              rrb.TimePanel(state="collapsed", timeline=SIM_TIME)]
    if not team:
        return rrb.Blueprint(_robot_body(scenario, members, 0, agents), *panels, auto_layout=False, auto_views=False)
    tabs = rrb.Tabs(*(_robot_body(scenario, members, i, agents, name=f"robot {i}") for i in range(len(members))),
                    active_tab=0)
    return rrb.Blueprint(tabs, *panels, auto_layout=False, auto_views=False)


# --------------------------------------------------------------------------
# the sink
# --------------------------------------------------------------------------


def robot_prefix(index: int) -> str:
    """Where robot ``index``'s entities live: robot 0 at the root (today's
    paths), robot i >= 1 under ``robots/<i>/`` with the same sub-paths."""
    return "" if index == 0 else f"{TEAM}/{index}/"


def properties_name(index: int) -> str:
    """The recording property of robot ``index``'s run properties: ``run``
    for robot 0, ``robot_<i>`` for robot i (at ``__properties/robot_<i>``)."""
    return PROPERTIES_NAME if index == 0 else f"robot_{index}"


def robot_color(index: int) -> tuple[int, int, int]:
    """Robot ``index``'s colour on the map and in its velocity space."""
    return ROBOT_COLOR if index == 0 else TEAM_COLORS[(index - 1) % len(TEAM_COLORS)]


def trail_color(index: int) -> tuple[int, int, int]:
    """Its trail and path: its colour halfway to white (robot 0: PATH_COLOR)."""
    if index == 0:
        return PATH_COLOR
    return tuple(int(round((c + 255) / 2)) for c in robot_color(index))


def run_properties(planner, scenario: Scenario, seed: int, dt: float, bound=None) -> dict:
    """The run properties ``Recorder`` needs of one robot's planner (its
    name), seed and dt, and its bound (``PathBound``) as optimal_path_length
    (NaN: none) and optimal_path_kind."""
    props = {"planner": planner.name, "scenario": scenario.name, "seed": seed, "dt": dt}
    if bound is not None:
        props["optimal_path_length"] = math.nan if bound.length is None else float(bound.length)
        props["optimal_path_kind"] = bound.kind
    return props


class Recorder:
    """Writes one episode to ``path`` (an .rrd file); a ``research.episode.simulate.Sink``.

    ``properties`` must hold planner, seed and dt (``for_run`` builds them).
    The recording's application id is ``application_id_for(scenario,
    planner)`` unless ``application_id`` is given.

    A scene of several robots (``scenario.robots``) needs ``team_modes`` and
    ``team_properties``: the modes of robot i's planner and its run
    properties (planner at least; seed and dt default to robot 0's), for
    i = 1..R-1 in order. Each robot is written by a ``_RobotLog`` under its
    prefix (``robot_prefix``), the world the robots share by a ``_WorldLog``."""

    def __init__(
        self,
        path: Path,
        *,
        scenario: Scenario,
        modes: tuple[str, ...],
        properties: dict[str, str | int | float],
        config_yaml: str,
        scenario_yaml: str | None = None,
        recording_id: str,
        application_id: str | None = None,
        chunk_steps: int = 2000,
        metrics: MetricsConfig | None = None,
        kinematics: KinematicsConfig | None = None,
        sensing: SensingConfig | None = None,
        team_modes: tuple[tuple[str, ...], ...] = (),
        team_properties: tuple[dict[str, str | int | float], ...] = (),
    ) -> None:
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps must be >= 1, got {chunk_steps}")
        missing = [k for k in ("planner", "seed", "dt") if k not in properties]
        if missing:
            raise ValueError(f"Recorder properties must include {missing}, got {sorted(properties)}")
        n_team = scenario.n_robots - 1
        if len(team_modes) != n_team or len(team_properties) != n_team:
            raise ValueError(f"the scene has {scenario.n_robots} robots: the Recorder needs the modes and properties "
                             f"of {n_team} more, got {len(team_modes)} and {len(team_properties)}")
        for m in (modes, *team_modes):
            if not m or any("," in name for name in m):
                raise ValueError(f"modes must be a non-empty tuple of names without commas, got {m!r}")
        for i, props in enumerate(team_properties, start=1):
            if "planner" not in props:
                raise ValueError(f"the properties of robot {i} must include planner, got {sorted(props)}")
        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.scenario = scenario
        self.modes = tuple(modes)
        self.chunk_steps = int(chunk_steps)
        self.application_id = application_id or application_id_for(scenario.name, str(properties["planner"]))
        self._open = True
        self.dt = float(properties["dt"])
        self.metrics = metrics if metrics is not None else MetricsConfig()
        # what the paper's robot does not have is logged only when it is there:
        # a default run's log is what it always was
        self.kinematics = kinematics.kinematics if kinematics is not None else "holonomic"
        self.sensing = sensing if sensing is not None and not sensing.is_perfect else None
        shared = {k: properties[k] for k in ("seed", "dt")}
        self._properties = (dict(properties), *({**shared, **p} for p in team_properties))

        # send_properties=False: no wall-clock start time in the file.
        # batcher NEVER: logged (batched) data leaves only at our explicit
        # flushes, before each column batch, so the chunks' order in the file
        # does not depend on the batcher's wall-clock tick (under load it did:
        # the same run gave files `rerun rrd compare` called different).
        self.rec = rr.RecordingStream(self.application_id, recording_id=recording_id, send_properties=False,
                                      batcher_config=rr.ChunkBatcherConfig.NEVER())
        if not rr.is_enabled(self.rec):
            raise RuntimeError(
                "rerun logging is disabled (environment RERUN=off) but a Recorder was asked for: "
                "unset RERUN, or turn logging off in the config (log.enabled=false)"
            )
        self.rec.set_log_time_enabled(False)
        # the loop's dynamic world (research.episode.simulate): its WorldFrames
        # carry the obstacles, which a robot's frames carry otherwise
        self.world_log = _WorldLog(self.rec, scenario, self.chunk_steps)
        self.robots = tuple(
            _RobotLog(self.rec, i, scenario.for_robot(i), tuple(m), self.dt, self.chunk_steps, self.kinematics,
                      self.sensing, team=n_team > 0, obstacles=i == 0 and not self.world_log.dynamic)
            for i, m in enumerate((modes, *team_modes))
        )
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        try:
            # no default blueprint here: the layout is sent at close, active
            self.rec.save(self.partial)
            self._log_start(properties, config_yaml, scenario_yaml)
        except BaseException:
            # a Ctrl-C while the file is being started (measured: 4 runs in
            # 10 interrupted as soon as the file appeared left it behind)
            self.abort()
            raise

    def _log_start(self, properties: dict, config_yaml: str, scenario_yaml: str | None) -> None:
        """The recording's properties, the config and the scenery, static."""
        self.rec.send_recording_name(f"{properties['planner']}/{self.scenario.name}/{properties['seed']}")
        for robot, props in zip(self.robots, self._properties):
            robot.log_properties(props, self.metrics)
        self.rec.log(CONFIG, rr.TextDocument(config_yaml, media_type=rr.MediaType.TEXT), static=True)
        if scenario_yaml is not None:
            self.rec.log(SCENARIO, rr.TextDocument(scenario_yaml, media_type=rr.MediaType.TEXT), static=True)
        # robot 0's scenery with the obstacles in its midst, as it always was
        first, *team = self.robots
        first.log_scenery(between=self.world_log.log_obstacles)
        for robot in team:
            robot.log_scenery()
        self.world_log.log_scenery([robot.scenario.robot_radius for robot in self.robots])

    @classmethod
    def for_run(
        cls, path: Path, *, scenario: Scenario, planner, seed: int, dt: float, config_yaml: str,
        scenario_yaml: str | None = None, chunk_steps: int = 2000, bound=None,
        metrics: MetricsConfig | None = None, kinematics: KinematicsConfig | None = None,
        sensing: SensingConfig | None = None, team: tuple = (), team_bounds: tuple = (),
    ) -> "Recorder":
        """The recorder of one run of ``planner`` (its name and modes), with the
        run properties and a recording id derived from the config text.
        ``bound``: the scenario's ``research.episode.metrics.PathBound``, logged as
        the properties optimal_path_length (NaN: none) and optimal_path_kind,
        and drawn at ``world/optimal_path`` when it is a path (kind
        shortest_path). ``metrics``: the parameters the run's metrics are
        computed with (None: the defaults). ``team``: the planners of robots
        1..R-1 of a scene with ``robots``, ``team_bounds`` their bounds
        (``path_bound(scenario.for_robot(i))``; empty: none), logged and
        drawn as robot 0's under ``robots/<i>/``."""
        if team_bounds and len(team_bounds) != len(team):
            raise ValueError(f"team_bounds must be empty or one per team planner ({len(team)}), got {len(team_bounds)}")
        bounds = (bound, *(team_bounds or (None,) * len(team)))
        planners = (planner, *team)
        props = [run_properties(p, scenario, seed, dt, b) for p, b in zip(planners, bounds)]
        recorder = cls(
            path,
            scenario=scenario,
            modes=tuple(planner.modes),
            properties=props[0],
            config_yaml=config_yaml,
            scenario_yaml=scenario_yaml,
            recording_id=recording_id_for(config_yaml),
            chunk_steps=chunk_steps,
            metrics=metrics,
            kinematics=kinematics,
            sensing=sensing,
            team_modes=tuple(tuple(p.modes) for p in team),
            team_properties=tuple(props[1:]),
        )
        try:
            for robot, b in zip(recorder.robots, bounds):
                robot.log_optimal_path(b)
        except BaseException:
            recorder.abort()
            raise
        return recorder

    # -- the sink ----------------------------------------------------------

    def record(self, frame) -> None:
        """Buffer one frame of robot ``frame.robot``; its data is sent with its chunk."""
        if not self._open:
            raise RuntimeError(f"Recorder for {self.path} is closed")
        index = frame.robot
        if not 0 <= index < len(self.robots):
            raise RuntimeError(f"Recorder got a frame of robot {index} in a scene of {len(self.robots)} robots")
        self.robots[index].record(frame)

    def world(self, frame) -> None:
        """Buffer one ``WorldFrame`` (a dynamic world's step: every obstacle
        and every robot); its data is sent with its chunk."""
        if not self._open:
            raise RuntimeError(f"Recorder for {self.path} is closed")
        self.world_log.record(frame)

    def close(self, episode) -> None:
        """Send the last chunks, the paths, the results and the layout, write
        the footer and move the file into place. ``episode``: robot 0's, with
        the others' in ``team``."""
        if not self._open:
            raise RuntimeError(f"Recorder for {self.path} is closed")
        try:
            episodes = (episode, *episode.team)
            if len(episodes) != len(self.robots):
                raise RuntimeError(f"Recorder for a scene of {len(self.robots)} robots got an episode of "
                                   f"{len(episodes)}")
            for robot, ep in zip(self.robots, episodes):
                robot.check(ep)
            self.world_log.check(episode)
            self.world_log.flush()
            for robot, ep in zip(self.robots, episodes):
                robot.close(ep)
            rec = self.rec
            if len(self.robots) > 1:
                contacts = np.array(episode.robot_collisions, dtype=np.int64).reshape(-1, 3)
                rec.log(ROBOT_COLLISIONS, rr.AnyValues(**{
                    name: pa.array(contacts[:, j], pa.int64()) for j, name in enumerate(ROBOT_COLLISION_FIELDS)
                }), static=True)
            rec.flush()  # the batched data before the blueprint, which goes straight to the file
            first, *team = self.robots
            layout = run_blueprint(self.scenario, self.modes, first.shown(),
                                   tuple((r.scenario, r.modes, r.shown()) for r in team),
                                   agents=bool(self.scenario.agents))
            rec.send_blueprint(layout, make_active=True, make_default=True)
            rec.disconnect()  # flushes, writes the footer
        except BaseException:
            self.abort()
            raise
        self._open = False
        os.replace(self.partial, self.path)
        self._release()

    def shown(self) -> Shown:
        """What the log holds so far of robot 0."""
        return self.robots[0].shown()

    def abort(self) -> None:
        """Stop recording and delete the partial file (a run that raised).
        After ``close`` or an earlier abort there is nothing to stop: the
        finished log stays (an interrupt can land between the episode's
        close and the run's end)."""
        self._open = False
        for robot in self.robots:
            robot.drop()
        if self.rec is None:
            return
        try:
            self.rec.disconnect()
        finally:
            self.partial.unlink(missing_ok=True)
            self._release()

    def _release(self) -> None:
        """Drop the recording stream and have rerun join its threads. rerun
        0.41 keeps the batcher and sink threads of a dropped stream (two per
        recording) until its orphaned recordings are cleaned up. The blueprint
        stream that ``send_blueprint`` creates inside rerun keeps its two
        threads all the same (not reachable from here), so a process that
        writes many logs still grows: measured over 40 IAPF-MVVO crowd
        episodes in one process, 1.3 MB a logged episode with this against
        1.9 MB without (research's sweep launcher recycles its workers)."""
        self.rec = None
        rr.bindings.flush_and_cleanup_orphaned_recordings()


class _WorldLog:
    """What the robots of a scene share: the obstacles' scenery, and in a
    dynamic world (agents, or several robots: the loop sends ``WorldFrame``s)
    the obstacles at every team frame with their exact positions and
    velocities, ``world/robots``, and the agents' behaviours and goals."""

    def __init__(self, rec: rr.RecordingStream, scenario: Scenario, chunk_steps: int) -> None:
        self.rec = rec
        self.scenario = scenario
        self.chunk_steps = chunk_steps
        # as research.episode.simulate decides it
        self.dynamic = bool(scenario.agents) or scenario.n_robots > 1
        self._frames: list = []
        self._n_frames = 0

    def log_obstacles(self) -> None:
        """The discs' static drawing style and exact scenery."""
        sc = self.scenario
        if not sc.n_obstacles:
            return
        colors = np.where(sc.from_wall[:, None], DARK_RED, RED).astype(np.uint8)
        self.rec.log(
            OBSTACLES,
            rr.Points2D.from_fields(radii=sc.obstacle_radii, colors=colors, draw_order=20.0),
            rr.AnyValues(
                **{
                    EXACT_RADIUS: pa.array(sc.obstacle_radii, pa.float64()),
                    FROM_WALL: pa.array(sc.from_wall, pa.bool_()),
                    INITIAL_POSITION: _vec2_column(sc.obstacle_centers),
                    EXACT_VELOCITY: _vec2_column(sc.obstacle_velocities),
                }
            ),
            static=True,
        )

    def log_scenery(self, robot_radii: list[float]) -> None:
        """The agents' behaviours (static, per disc) and their goals and
        routes on the map; every robot's drawing style at ``world/robots``."""
        sc = self.scenario
        if sc.agents:
            n = sc.n_obstacles
            behaviour = ["constant_velocity"] * n
            goal, speed = np.full((n, 2), math.nan), np.full(n, math.nan)
            sees, loop = np.zeros(n, bool), np.zeros(n, bool)
            for a in sc.agents:
                behaviour[a.index], sees[a.index], loop[a.index], speed[a.index] = (
                    a.behaviour, a.sees_robot, a.loop, a.max_speed)
                if a.goal is not None:
                    goal[a.index] = a.goal
            self.rec.log(OBSTACLES, rr.AnyValues(**{
                BEHAVIOUR: pa.array(behaviour, pa.string()), AGENT_GOAL: _vec2_column(goal),
                SEES_ROBOT: pa.array(sees, pa.bool_()), LOOP: pa.array(loop, pa.bool_()),
                MAX_SPEED: pa.array(speed, pa.float64()),
            }), static=True)
            walking = [a for a in sc.agents if a.goal is not None]
            if walking:
                goals = np.array([a.goal for a in walking])
                self.rec.log(AGENT_GOALS, rr.Points2D(goals, radii=rr.Radius.ui_points(4.0), colors=[RED],
                                                      draw_order=21.0), static=True)
                routes = np.stack([sc.obstacle_centers[[a.index for a in walking]], goals], axis=1)
                self.rec.log(AGENT_ROUTES, rr.LineStrips2D(routes, colors=[AGENT_ROUTE_COLOR],
                                                           radii=rr.Radius.ui_points(0.75), draw_order=19.0),
                             static=True)
        if sc.n_robots > 1:
            n = sc.n_robots
            self.rec.log(ROBOTS, rr.Points2D.from_fields(
                radii=np.asarray(robot_radii, dtype=np.float64), colors=[robot_color(i) for i in range(n)],
                labels=[str(i) for i in range(n)], draw_order=39.0), static=True)

    def record(self, frame) -> None:
        if not self.dynamic:
            raise RuntimeError("a WorldFrame in a scene of one robot without agents: the loop sends none there "
                               "(its robot's frames carry the obstacles)")
        self._frames.append(frame)
        self._n_frames += 1
        if len(self._frames) >= self.chunk_steps:
            self.flush()

    def check(self, episode) -> None:
        """Refuse to close with another count of WorldFrames than the episode's team frames."""
        expected = 0 if episode.obstacle_positions is None else episode.obstacle_positions.shape[0]
        if self._n_frames != expected:
            raise RuntimeError(f"Recorder got {self._n_frames} world frames for an episode of {expected} team frames")

    def flush(self) -> None:
        frames, self._frames = self._frames, []
        if not frames:
            return
        self.rec.flush()
        n, n_obs, n_robots = len(frames), self.scenario.n_obstacles, self.scenario.n_robots
        c = _Chunk(self.rec, np.fromiter((f.step for f in frames), np.int64, n),
                   np.fromiter((f.time for f in frames), np.float64, n), {}, {})
        centers = np.array([f.obstacle_centers for f in frames], dtype=np.float64).reshape(n * n_obs, 2)
        velocities = np.array([f.obstacle_velocities for f in frames], dtype=np.float64).reshape(n * n_obs, 2)
        exact = rr.AnyValues.columns(**{EXACT_POSITION: _vec2_column(centers), STEP_VELOCITY: _vec2_column(velocities)})
        c.send(OBSTACLES, rr.ComponentColumnList([*rr.Points2D.columns(positions=centers), *exact])
               .partition(np.full(n, n_obs)))
        if n_robots > 1:
            p = np.array([f.robot_positions for f in frames], dtype=np.float64).reshape(n * n_robots, 2)
            v = np.array([f.robot_velocities for f in frames], dtype=np.float64).reshape(n * n_robots, 2)
            exact = rr.AnyValues.columns(**{EXACT_POSITION: _vec2_column(p), EXACT_VELOCITY: _vec2_column(v)})
            c.send(ROBOTS, rr.ComponentColumnList([*rr.Points2D.columns(positions=p), *exact])
                   .partition(np.full(n, n_robots)))


class _RobotLog:
    """One robot's part of a log, under ``prefix`` (``robot_prefix``: the
    root for robot 0, ``robots/<i>/`` for robot i): its run properties, its
    scenery (goal, limits, drawing styles), its frames (chunked), its path
    and result. ``scenario``: the scene as this robot sees it
    (``Scenario.for_robot``); ``obstacles``: its frames draw
    ``world/obstacles`` (robot 0 in a world without WorldFrames)."""

    def __init__(self, rec: rr.RecordingStream, index: int, scenario: Scenario, modes: tuple[str, ...], dt: float,
                 chunk_steps: int, kinematics: str, sensing: SensingConfig | None, *, team: bool,
                 obstacles: bool) -> None:
        self.rec = rec
        self.index = index
        self.prefix = robot_prefix(index)
        self.scenario = scenario
        self.modes = modes
        self.dt = dt
        self.chunk_steps = chunk_steps
        self.kinematics = kinematics
        self.sensing = sensing
        self.obstacles = obstacles
        self.color = robot_color(index)
        self.trail_color = trail_color(index)
        # a scene of one robot: the goal blue, as it always was; of several: each in its robot's colour
        self.goal_color = self.color if team else BLUE
        self._frames: list = []
        self._n_frames = 0
        self._prev_mode = self.modes[0]  # the mode before the first decision
        self._styled: set[str] = set()  # the rules whose line style is logged
        self._prev_position: np.ndarray | None = None  # p_{k-1} for the trail's first segment of a chunk
        self._visible: dict[str, bool] = {}
        self._ranges: dict[str, tuple[float, float]] = {}
        self._logged: set[str] = set()

    def at(self, path: str) -> str:
        """The entity path ``path`` of this robot."""
        return self.prefix + path

    def log_properties(self, properties: dict, metrics: MetricsConfig) -> None:
        scenario = self.scenario
        props = {
            **properties,
            # from the scenario, so that they cannot disagree with it
            "scenario": scenario.name,
            "modes": ",".join(self.modes),
            "robot_radius": float(scenario.robot_radius),
            "goal_tolerance": float(scenario.goal_tolerance),
            "max_speed": float(scenario.max_speed),
            "max_accel": float(scenario.max_accel),
            "stopped_speed": float(metrics.stopped_speed),
            "discomfort_distance": float(metrics.discomfort_distance),
        }
        if self.kinematics != "holonomic":
            props["kinematics"] = self.kinematics
        if self.sensing is not None:
            props.update({f"sensing_{f.name}": getattr(self.sensing, f.name) for f in dataclasses.fields(self.sensing)})
        self.rec.send_property(properties_name(self.index), _any_values(props))

    def log_optimal_path(self, bound) -> None:
        # straight_line (moving obstacles) is a length, not a path: drawn, it
        # crossed the obstacles
        if bound is not None and bound.kind == "shortest_path" and len(bound.waypoints) >= 2:
            self.rec.log(
                self.at(OPTIMAL_PATH),
                rr.LineStrips2D([bound.waypoints], colors=[OPTIMAL_COLOR], radii=rr.Radius.ui_points(1.0),
                                draw_order=25.0),
                static=True,
            )
            self._logged.add("optimal_path")

    # -- static data -------------------------------------------------------

    def log_scenery(self, between=None) -> None:
        """Its static drawing styles and limits; ``between()`` is called
        after the robot and its trail (robot 0: the obstacles)."""
        rec, sc, at = self.rec, self.scenario, self.at
        flip = rr.Transform3D(scale=[1.0, -1.0, 1.0])
        rec.log(at(WORLD), flip, static=True)
        rec.log(at(VELOCITY), flip, static=True)
        rec.log(
            at(GOAL),
            rr.Points2D([sc.goal], radii=[sc.goal_tolerance], colors=[self.goal_color], draw_order=10.0),
            rr.AnyValues(**{EXACT_POSITION: _vec2_column(sc.goal[None, :])}),
            static=True,
        )
        rec.log(
            at(ROBOT), rr.Points2D.from_fields(radii=[sc.robot_radius], colors=[self.color], draw_order=40.0),
            static=True
        )
        rec.log(at(TRAIL), rr.LineStrips2D.from_fields(colors=[self.trail_color], radii=rr.Radius.ui_points(1.5),
                                                       draw_order=30.0), static=True)
        if between is not None:
            between()
        for name, path in FORCES.items():
            rec.log(at(path), rr.Arrows2D.from_fields(colors=[FORCE_COLORS[name]], draw_order=50.0), static=True)
        rec.log(at(COMMAND), rr.Arrows2D.from_fields(colors=[COMMAND_COLOR], draw_order=51.0), static=True)
        # radii in UI points: markers keep their size on screen
        candidate = rr.Points2D.from_fields(radii=rr.Radius.ui_points(5.0), colors=[SA_CANDIDATE_COLOR])
        rec.log(at(SA_CANDIDATE), candidate, static=True)
        waypoint = rr.Points2D.from_fields(radii=rr.Radius.ui_points(6.0), colors=[SA_WAYPOINT_COLOR])
        rec.log(at(SA_WAYPOINT), waypoint, static=True)

        v, reach = sc.max_speed, sc.max_accel * self.dt
        half = velocity_window(v, reach)
        rec.log(at(VELOCITY_CAMERA), *velocity_camera(half), static=True)
        rec.log(at(REACH_CAMERA), *velocity_camera(reach_window(v, reach)), static=True)
        rec.log(at(DANGEROUS), rr.Mesh3D.from_fields(albedo_factor=DANGEROUS_COLOR), static=True)
        rec.log(at(CONE_EDGES), rr.LineStrips2D.from_fields(colors=[RED], radii=rr.Radius.ui_points(1.0)),
                static=True)
        # the ring reaches past the corners of the filled square
        outer = 1.01 * math.sqrt(2.0) * FILL_REACH * half
        rec.log(at(TOO_FAST), rr.Mesh3D(vertex_positions=_mesh_vertices(ring_triangles(v, outer), FILL_DEPTH[TOO_FAST]),
                                        albedo_factor=TOO_FAST_COLOR), static=True)
        rec.log(at(REACHABLE), rr.Mesh3D(vertex_positions=_mesh_vertices(disc_triangles(reach), FILL_DEPTH[REACHABLE]),
                                         albedo_factor=REACHABLE_COLOR), static=True)
        rec.log(at(VO_CONES), rr.LineStrips2D.from_fields(colors=[RED]), static=True)
        rec.log(at(VO_RAV), rr.Points2D.from_fields(radii=rr.Radius.ui_points(2.0), colors=[(235, 235, 235)]),
                static=True)
        rec.log(at(VO_WEDGE), rr.LineStrips2D.from_fields(colors=[BLUE], radii=rr.Radius.ui_points(1.5)), static=True)
        rec.log(at(VO_CHOSEN), rr.Arrows2D.from_fields(colors=[COMMAND_COLOR], radii=rr.Radius.ui_points(2.0),
                                                       draw_order=50.0), static=True)
        rec.log(at(LIMIT_SPEED), rr.LineStrips2D(circle_strips(np.zeros((1, 2)), v), colors=[GREY]), static=True)
        rec.log(at(LIMIT_ACCEL), rr.LineStrips2D(circle_strips(np.zeros((1, 2)), reach), colors=[self.color]),
                static=True)
        rec.log(
            at(CURRENT_VELOCITY), rr.Points2D.from_fields(radii=rr.Radius.ui_points(5.0), colors=[self.color]),
            static=True
        )

        lines = {
            SERIES_DISTANCE: ("distance to goal [m]", BLUE, "linear"),
            SERIES_CLEARANCE: ("clearance [m]", RED, "linear"),
            SERIES_SPEED: ("speed [m/s]", self.color, "linear"),
            SERIES_MODE: ("mode (" + ", ".join(f"{i}={m}" for i, m in enumerate(self.modes)) + ")", GREY, "stepafter"),
            SERIES_SA_TEMPERATURE: ("temperature", TEMPERATURE_COLOR, "linear"),
            SERIES_SA_COST: ("cost", SA_CANDIDATE_COLOR, "linear"),
        }
        for name in FORCES:
            lines[SERIES_FORCE[name]] = (f"|F {name}|", FORCE_COLORS[name], "linear")
        for path, (label, color, interp) in lines.items():
            rec.log(at(path), rr.SeriesLines(colors=[color], names=[label], interpolation_mode=interp), static=True)
        rec.log(at(SERIES_SA_ACCEPTED), rr.SeriesPoints(colors=[SA_WAYPOINT_COLOR], names=["accepted"]), static=True)

        if self.kinematics != "holonomic":
            rec.log(at(HEADING), rr.Arrows2D.from_fields(colors=[HEADING_COLOR], radii=rr.Radius.ui_points(2.0),
                                                         draw_order=45.0), static=True)
            rec.log(at(SERIES_V), rr.SeriesLines(colors=[self.color], names=["v [m/s]"]), static=True)
            rec.log(at(SERIES_OMEGA), rr.SeriesLines(colors=[BLUE], names=["omega [rad/s]"]), static=True)
        if self.sensing is not None:
            rec.log(at(PERCEIVED), rr.Points2D.from_fields(colors=[PERCEIVED_COLOR], draw_order=22.0), static=True)
            rec.log(at(SENSOR), rr.LineStrips2D.from_fields(colors=[SENSOR_COLOR], radii=rr.Radius.ui_points(1.0),
                                                            draw_order=21.0), static=True)

    # -- frames ------------------------------------------------------------

    def record(self, frame) -> None:
        self._frames.append(frame)
        self._n_frames += 1
        if len(self._frames) >= self.chunk_steps:
            self._flush()

    def check(self, episode) -> None:
        """Refuse to close with another count of frames than the episode's."""
        if self._n_frames != episode.steps + 1:
            who = "" if self.index == 0 else f" of robot {self.index}"
            raise RuntimeError(
                f"Recorder got {self._n_frames} frames{who} for an episode of {episode.steps} steps "
                f"(expected {episode.steps + 1})"
            )

    def close(self, episode) -> None:
        """The last chunk, the whole path, the result and the collision."""
        self._flush()
        rec, at = self.rec, self.at
        rec.log(at(PATH), rr.LineStrips2D([episode.positions], colors=[self.trail_color], draw_order=30.0),
                static=True)
        result = {
            "outcome": episode.outcome,
            "steps": int(episode.steps),
            "planner": episode.planner,
            "scenario": episode.scenario,
            "seed": int(episode.seed),
            "dt": float(episode.dt),
        }
        rec.log(at(RESULT), _any_values(result), static=True)
        if episode.collision is not None:
            step, _, text = episode.collision
            rec.set_time(STEP, sequence=int(step))
            rec.set_time(SIM_TIME, duration=np.timedelta64(round(step * episode.dt * 1e9), "ns"))
            rec.log(at(COLLISIONS), rr.TextLog(text, level="WARN"))
            self._logged.add("events")

    def drop(self) -> None:
        self._frames = []

    def shown(self) -> Shown:
        """What the log holds so far."""
        return Shown(ranges=dict(self._ranges), forces="forces" in self._logged,
                     vo="vo" in self._logged, sa="sa" in self._logged, events="events" in self._logged,
                     optimal_path="optimal_path" in self._logged, perceived="perceived" in self._logged,
                     heading="heading" in self._logged)

    # -- one chunk ---------------------------------------------------------

    def _flush(self) -> None:
        frames, self._frames = self._frames, []
        if not frames:
            return
        self.rec.flush()  # batched static data first: a deterministic chunk order
        chunk = _Chunk.of_frames(self.rec, frames, self._visible, self._ranges, self.prefix)
        self._send_world(chunk, frames)
        decisions, self._prev_mode = _unpack(frames, self.modes, self._prev_mode)
        self._send_decisions(chunk, decisions)

    def _send_world(self, c: _Chunk, frames: list) -> None:
        n, n_obs = len(frames), self.scenario.n_obstacles
        pos, vel = c.position, c.velocity
        clearance = np.fromiter((f.clearance for f in frames), np.float64, n)
        distance = np.fromiter((f.distance_to_goal for f in frames), np.float64, n)
        mode = np.fromiter((f.mode_index for f in frames), np.float64, n)
        exact = {
            EXACT_TIME: pa.array(c.times, pa.float64()),
            EXACT_POSITION: _vec2_column(pos),
            EXACT_VELOCITY: _vec2_column(vel),
        }
        c.send(ROBOT, [*rr.Points2D.columns(positions=pos), *rr.AnyValues.columns(**exact)])
        previous = pos[:1] if self._prev_position is None else self._prev_position[None, :]
        self._prev_position = pos[-1].copy()
        c.send(TRAIL, rr.LineStrips2D.columns(strips=np.stack([np.vstack([previous, pos[:-1]]), pos], axis=1)))
        if self.obstacles:
            obstacles = np.array([f.obstacle_centers for f in frames], dtype=np.float64).reshape(n * n_obs, 2)
            c.send(OBSTACLES, rr.Points2D.columns(positions=obstacles).partition(np.full(n, n_obs)))
        c.send(CURRENT_VELOCITY, rr.Points2D.columns(positions=vel))
        # the static accel circle moved to v_k: 3 numbers a frame, not a polygon
        c.send(LIMIT_ACCEL, rr.Transform3D.columns(translation=np.column_stack([vel, np.zeros(n)])))
        c.send_scalars(SERIES_DISTANCE, distance)
        c.send_scalars(SERIES_SPEED, np.hypot(vel[:, 0], vel[:, 1]))
        c.send_scalars(SERIES_MODE, mode)
        # infinite clearance (no obstacles) is not logged; the reader gives inf back
        finite = np.isfinite(clearance)
        c.send_scalars(SERIES_CLEARANCE, clearance[finite], finite)
        if self.kinematics != "holonomic":
            heading = np.fromiter((f.heading for f in frames), np.float64, n)
            arrow = HEADING_LENGTH * self.scenario.robot_radius * np.column_stack([np.cos(heading), np.sin(heading)])
            c.send(HEADING, rr.Arrows2D.columns(origins=pos, vectors=arrow))
            self._logged.add("heading")
            held = np.array([f.twist for f in frames], dtype=np.float64).reshape(n, 2)
            c.send_scalars(SERIES_V, held[:, 0])
            c.send_scalars(SERIES_OMEGA, held[:, 1])
        if self.sensing is not None:
            self._send_perceived(c, frames)

    def _send_perceived(self, c: _Chunk, frames: list) -> None:
        """What the planner was told at each frame (none at the last), and
        the sensor's range and field of view around the robot."""
        seen = [f.perceived for f in frames]
        counts = np.array([0 if p is None else p.indices.shape[0] for p in seen], dtype=np.int64)
        told = [p for p in seen if p is not None]
        centers = np.concatenate([p.centers for p in told]) if told else np.zeros((0, 2))
        radii = np.concatenate([p.radii for p in told]) if told else np.zeros(0)
        velocities = np.concatenate([p.velocities for p in told]) if told else np.zeros((0, 2))
        indices = np.concatenate([p.indices for p in told]) if told else np.zeros(0, dtype=np.int64)
        columns = rr.ComponentColumnList([
            *rr.Points2D.columns(positions=centers, radii=radii),
            *rr.AnyValues.columns(**{EXACT_VELOCITY: _vec2_column(velocities),
                                     "obstacle": pa.array(indices.astype(np.int64), pa.int64())}),
        ])
        c.send_sometimes(PERCEIVED, counts, columns)
        self._logged.add("perceived")
        outline = sensor_outline(c.position, np.fromiter((f.heading for f in frames), np.float64, len(frames)),
                                 self.sensing.range, self.sensing.fov, map_bounds(self.scenario))
        if outline is not None:
            c.send(SENSOR, rr.LineStrips2D.columns(strips=outline))

    def _send_decisions(self, c: _Chunk, d: _Decisions) -> None:
        pos, v_max = c.position, self.scenario.max_speed
        if d.forces.any() or self._visible.get(FORCES["total"], False):
            self._logged.update(["forces"] if d.forces.any() else [])
            att, rep = _stacked(d.attractive), _stacked(d.repulsive)
            for name, vectors in (("attractive", att), ("repulsive", rep), ("total", att + rep)):
                c.send_sometimes(FORCES[name], d.forces, rr.Arrows2D.columns(origins=pos[d.forces], vectors=vectors))
                c.send_scalars(SERIES_FORCE[name], np.hypot(vectors[:, 0], vectors[:, 1]), d.forces, gaps=True)
        c.send_sometimes(
            COMMAND, d.command_at, rr.Arrows2D.columns(origins=pos[d.command_at], vectors=_stacked(d.command))
        )

        if d.vo.any() or self._visible.get(VO_CHOSEN, False):
            self._logged.update(["vo"] if d.vo.any() else [])
            apex, left, right = _stacked(d.apex), _stacked(d.left), _stacked(d.right)
            cones = cone_strips(apex, left, right, CONE_LENGTH * v_max)
            c.send_sometimes(VO_CONES, d.n_cones, rr.LineStrips2D.columns(strips=cones))
            self._send_cone_fills(c, d.n_cones, apex, left, right)
            c.send_sometimes(VO_RAV, d.n_rav, rr.Points2D.columns(positions=_stacked(d.rav)))
            wedges = np.array([wedge_strip(g, h, v_max) for g, h in d.wedge]).reshape(-1, ARC_SEGMENTS + 3, 2)
            c.send_sometimes(VO_WEDGE, d.vo, rr.LineStrips2D.columns(strips=wedges))
            chosen = _stacked(d.chosen)
            arrows = rr.Arrows2D.columns(origins=np.zeros_like(chosen), vectors=chosen)
            fallback = rr.AnyValues.columns(**{FALLBACK: pa.array(d.fallback, pa.string())})
            c.send_sometimes(VO_CHOSEN, d.vo, rr.ComponentColumnList([*arrows, *fallback]))

        if d.sa.any() or self._visible.get(SA_WAYPOINT, False):
            self._logged.update(["sa"] if d.sa.any() else [])
            c.send_sometimes(SA_WAYPOINT, d.sa, rr.Points2D.columns(positions=_stacked(d.waypoint)))
            c.send_sometimes(SA_CANDIDATE, d.candidate_at, rr.Points2D.columns(positions=_stacked(d.candidate)))
            c.send_scalars(SERIES_SA_TEMPERATURE, np.array(d.temperature, float), d.sa, gaps=True)
            c.send_scalars(SERIES_SA_COST, np.array(d.cost, float), d.sa, gaps=True)
            c.send_scalars(SERIES_SA_ACCEPTED, np.array(d.accepted, float), d.candidate_at)

        for name, (rows, values) in d.rules.items():  # absent where infinite or undefined
            if name not in self._styled:  # its line's colour, once, when the rule first logs
                self._styled.add(name)
                style = rr.SeriesLines(colors=[RULE_COLORS.get(name, GREY)], names=[name])
                self.rec.log(self.at(f"{SERIES_RULES}/{name}"), style, static=True)
            mask, values = np.zeros(len(d.command_at), bool), np.asarray(values, float)
            finite = np.isfinite(values)
            mask[np.asarray(rows, np.int64)[finite]] = True
            c.send_scalars(f"{SERIES_RULES}/{name}", values[finite], mask, gaps=True)

        if d.event_text:
            self._logged.add("events")
            text = rr.TextLog.columns(text=d.event_text, level=["INFO"] * len(d.event_text))
            c.send(EVENTS, text, d.event_at)

    def _send_cone_fills(self, c: _Chunk, n_cones: np.ndarray, apex, left, right) -> None:
        """The cones of a chunk's frames filled within FILL_REACH velocity
        windows, and their edges up to that square's border (see ``clip_to_square``, ``ray_segments``)."""
        half = FILL_REACH * velocity_window(self.scenario.max_speed, self.scenario.max_accel * self.dt)
        cones = cone_triangles(apex, left, right, half)
        # each cone is clipped alone: in blocks (FILL_BLOCK) the result is the same
        fans = [fan_triangles(*clip_to_square(cones[i:i + FILL_BLOCK], half))
                for i in range(0, max(len(cones), 1), FILL_BLOCK)]
        triangles = np.concatenate([t for t, _ in fans])
        per_cone = np.concatenate([n for _, n in fans])
        first = np.concatenate([[0], np.cumsum(n_cones)])  # the frames' first cones
        per_frame = np.concatenate([[0], np.cumsum(per_cone)])[first]
        c.send_sometimes(DANGEROUS, 3 * np.diff(per_frame),
                         rr.Mesh3D.columns(vertex_positions=_mesh_vertices(triangles, FILL_DEPTH[DANGEROUS])))
        segments, hit = ray_segments(np.repeat(apex, 2, axis=0), np.stack([left, right], axis=1).reshape(-1, 2), half)
        per_frame = np.concatenate([[0], np.cumsum(hit)])[2 * first]
        c.send_sometimes(CONE_EDGES, np.diff(per_frame), rr.LineStrips2D.columns(strips=segments[hit]))


def _stacked(blocks: list, width: int = 2) -> np.ndarray:
    """Blocks of (n_i, width) or (width,) -> (sum n_i, width)."""
    return np.concatenate([np.reshape(b, (-1, width)) for b in blocks]) if blocks else np.zeros((0, width))


class _Chunk:
    """The frames of one chunk: their time columns, and sending helpers.
    Paths are given without ``prefix`` (the robot's, ``robot_prefix``),
    which is put before them as they are sent; ``visible`` and ``ranges``
    (the robot's own) are keyed by the paths as given."""

    def __init__(self, rec: rr.RecordingStream, steps: np.ndarray, times: np.ndarray, visible: dict[str, bool],
                 ranges: dict[str, tuple[float, float]], prefix: str = "") -> None:
        self.rec = rec
        self.visible = visible
        self.ranges = ranges
        self.prefix = prefix
        self.steps = steps
        self.times = times
        # nearest nanosecond: TimeColumn would truncate float seconds
        self.ns = np.round(self.times * 1e9).astype(np.int64).astype("timedelta64[ns]")
        self.indexes = self._indexes(None)

    @classmethod
    def of_frames(cls, rec: rr.RecordingStream, frames: list, visible: dict[str, bool],
                  ranges: dict[str, tuple[float, float]], prefix: str = "") -> "_Chunk":
        """The chunk of one robot's ``Frame``s, with their positions and velocities (n, 2)."""
        n = len(frames)
        chunk = cls(rec, np.fromiter((f.step for f in frames), np.int64, n),
                    np.fromiter((f.time for f in frames), np.float64, n), visible, ranges, prefix)
        chunk.position = np.array([f.position for f in frames], dtype=np.float64).reshape(n, 2)
        chunk.velocity = np.array([f.velocity for f in frames], dtype=np.float64).reshape(n, 2)
        return chunk

    def _indexes(self, rows: np.ndarray | None) -> list[rr.TimeColumn]:
        steps, ns = (self.steps, self.ns) if rows is None else (self.steps[rows], self.ns[rows])
        return [rr.TimeColumn(STEP, sequence=steps), rr.TimeColumn(SIM_TIME, duration=ns)]

    def _send_rows(self, path: str, rows: np.ndarray | None, columns) -> None:
        indexes = self.indexes if rows is None else self._indexes(rows)
        self.rec.send_columns(self.prefix + path, indexes=indexes, columns=columns)

    def send(self, path: str, columns, rows: np.ndarray | None = None) -> None:
        """One row per frame, or per frame of the boolean mask ``rows``."""
        if rows is None or rows.any():
            self._send_rows(path, rows, columns)

    def send_scalars(self, path: str, values: np.ndarray, rows: np.ndarray | None = None, *,
                     gaps: bool = False) -> None:
        """A scalar series at every frame, or at the frames of ``rows``; its
        range is kept for the layout. ``gaps``: an ``rr.Clear`` at the first
        frame of each stretch without a value, so that the plot shows a gap
        there instead of a straight line across it."""
        if len(values):
            low, high = float(np.min(values)), float(np.max(values))
            old = self.ranges.get(path, (low, high))
            self.ranges[path] = (min(old[0], low), max(old[1], high))
        self.send(path, rr.Scalars.columns(scalars=values), rows)
        if gaps and rows is not None:
            key = f"{path}:gaps"
            present = np.asarray(rows, dtype=bool)
            before = np.concatenate([[self.visible.get(key, False)], present[:-1]])
            starts = before & ~present
            self.visible[key] = bool(present[-1]) if present.size else self.visible.get(key, False)
            if starts.any():
                self._send_rows(path, starts, rr.Clear.columns(is_recursive=np.zeros(int(starts.sum()), bool)))

    def send_sometimes(self, path: str, lengths: np.ndarray, columns: rr.ComponentColumnList) -> None:
        """An entity drawn on some frames only: ``lengths`` instances per frame
        (bool: 0 or 1), ``columns`` over all their instances. Rows are sent
        where there are instances and at the first frame of each absence,
        whose empty row clears the entity in the viewer (``_emit_mask``)."""
        lengths = np.asarray(lengths, dtype=np.int64)
        rows, self.visible[path] = _emit_mask(lengths, self.visible.get(path, False))
        if rows.any():
            self._send_rows(path, rows, columns.partition(lengths[rows]))


class _Decisions:
    """The diagnostics of a chunk's frames, unpacked into flat lists; the
    boolean arrays (one entry per frame) say which frames have what."""

    def __init__(self, n: int) -> None:
        self.command_at, self.forces, self.vo, self.sa, self.candidate_at = (np.zeros(n, bool) for _ in range(5))
        self.n_cones, self.n_rav = np.zeros(n, np.int64), np.zeros(n, np.int64)
        self.command, self.attractive, self.repulsive = [], [], []
        self.apex, self.left, self.right, self.rav, self.chosen, self.wedge, self.fallback = [], [], [], [], [], [], []
        self.temperature, self.cost, self.accepted, self.candidate, self.waypoint = [], [], [], [], []
        self.event_at = np.zeros(n, bool)
        self.event_text: list[str] = []
        self.rules: dict[str, tuple[list[int], list[float]]] = {}  # name -> (frames, values)


def _unpack(frames: list, modes: tuple[str, ...], prev_mode: str) -> tuple[_Decisions, str]:
    """The diagnostics of ``frames``, and the mode after them. ``prev_mode``:
    the mode of the decision before the first frame (for the event texts)."""
    d = _Decisions(len(frames))
    for i, f in enumerate(frames):
        diag = f.diagnostics
        if diag is None:
            continue
        d.command_at[i] = True
        d.command.append(diag.command)
        if diag.forces is not None:
            d.forces[i] = True
            d.attractive.append(diag.forces.attractive)
            d.repulsive.append(diag.forces.repulsive)
        if diag.vo is not None:
            vo = diag.vo
            d.vo[i] = True
            d.n_cones[i], d.n_rav[i] = len(vo.apex), len(vo.rav)
            d.apex.append(vo.apex)
            d.left.append(vo.left)
            d.right.append(vo.right)
            d.rav.append(vo.rav)
            d.chosen.append(vo.chosen)
            d.wedge.append((vo.goal_angle, vo.half_angle))
            d.fallback.append(vo.fallback)
        if diag.sa is not None:
            sa = diag.sa
            d.sa[i] = True
            d.temperature.append(sa.temperature)
            d.cost.append(sa.cost)
            d.waypoint.append(sa.waypoint)
            if np.all(np.isfinite(sa.candidate)):
                d.candidate_at[i] = True
                d.candidate.append(sa.candidate)
                d.accepted.append(1.0 if sa.accepted else 0.0)
        for rules in (diag.rules, diag.vo.rules if diag.vo is not None else None):
            for name, value in (rules or {}).items():
                rows, values = d.rules.setdefault(name, ([], []))
                rows.append(i)
                values.append(value)
        mode = modes[f.mode_index]
        if diag.event is not None:
            d.event_at[i] = True
            d.event_text.append(f"{prev_mode} -> {mode}: {diag.event}")
        prev_mode = mode
    return d, prev_mode
