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

Entity paths (the constants below; ``research.log.reader`` reads them back)

| path                        | archetype          | logged               | content |
|-----------------------------|--------------------|----------------------|---------|
| `world`                     | Transform3D        | static               | scale (1, -1, 1): y up on the map |
| `world/goal`                | Points2D           | static               | the goal, radius = goal tolerance, blue |
| `world/robot`               | Points2D           | every frame          | robot position, radius = robot radius |
| `world/obstacles`           | Points2D           | every frame          | one point per disc, scenario order; red, wall discs dark red |
| `world/path`                | LineStrips2D       | static, at close     | the whole path p_0 .. p_K |
| `world/optimal_path`        | LineStrips2D       | static               | the physical limit's path (tangent points; its arcs as chords), thin grey |
| `world/forces/attractive`   | Arrows2D           | frames with forces   | F_att at the robot [field units] |
| `world/forces/repulsive`    | Arrows2D           | frames with forces   | F_rep at the robot |
| `world/forces/total`        | Arrows2D           | frames with forces   | F = F_att + F_rep (eq. 8) |
| `world/command`             | Arrows2D           | decision frames      | commanded velocity at the robot [m/s] |
| `world/sa/candidate`        | Points2D           | SA, candidate drawn  | the point drawn this SA iteration |
| `world/sa/waypoint`         | Points2D           | SA frames            | where the robot is heading |
| `velocity`                  | Transform3D        | static               | scale (1, -1, 1): y up in velocity space |
| `velocity/cones`            | LineStrips2D       | VO frames            | per cone: apex, apex + L left, apex + L right, apex; L = 3 v_max |
| `velocity/rav`              | Points2D           | VO frames            | sampled reachable avoidance velocities (eq. 4) |
| `velocity/wedge`            | LineStrips2D       | VO frames            | MV wedge: 0, arc of radius v_max over goal_angle -+ half_angle, 0 |
| `velocity/chosen`           | Arrows2D           | VO frames            | 0 -> chosen velocity; component `fallback` |
| `velocity/limits/max_speed` | LineStrips2D       | static               | circle of radius v_max around 0 |
| `velocity/limits/accel`     | LineStrips2D       | static + Transform3D | circle of radius max_accel dt, translated to v_k each frame |
| `velocity/current`          | Points2D           | every frame          | the robot's velocity v_k |
| `series/distance_to_goal`   | Scalars            | every frame          | distance from p_k to p_G [m] |
| `series/clearance`          | Scalars            | finite frames        | swept surface clearance [m]; none when there are no obstacles |
| `series/speed`              | Scalars            | every frame          | speed of v_k [m/s] |
| `series/mode`               | Scalars            | every frame          | index of the planner mode in `modes` |
| `series/force/attractive`   | Scalars            | frames with forces   | magnitude of F_att |
| `series/force/repulsive`    | Scalars            | frames with forces   | magnitude of F_rep |
| `series/force/total`        | Scalars            | frames with forces   | magnitude of F |
| `series/sa/temperature`     | Scalars            | SA frames            | T_i (eq. 19) |
| `series/sa/cost`            | Scalars            | SA frames            | C of the current SA point (eq. 17) |
| `series/sa/accepted`        | Scalars            | SA, candidate drawn  | 1 if the candidate was accepted, else 0 |
| `events/mode`               | TextLog            | frames with an event | "iapf -> mvvo: local_minimum", level INFO |
| `events/collision`          | TextLog            | the contact frame    | "collision with obstacle i ...: overlap ... m", level WARN |
| `run/config`                | TextDocument       | static               | the resolved config YAML (text/plain) |
| `run/scenario`              | TextDocument       | static               | the scenario as simulated (a family's drawn layout included) |
| `run/result`                | AnyValues          | static, at close     | outcome, steps, planner, scenario, seed, dt |
| `__properties/run`          | recording property | static               | planner, scenario, seed, dt, modes (a,b), robot_radius, goal_tolerance, max_speed, max_accel, optimal_path_length (NaN: none), optimal_path_kind, stopped_speed, discomfort_distance (the metrics' parameters) |

"Decision frames" are frames 0..K-1; the last frame K (no diagnostics) logs
the world, `velocity/current`, `velocity/limits/accel` and the series but no
decision. An entity drawn only on some frames (forces, command, SA, VO) gets
a row with 0 instances at the first frame where it is absent, which clears it
in the viewer; later absent frames send nothing (latest-at semantics keep it
cleared). The path is static, written once at close: the viewer shows the
whole path at every time, and the robot's disc shows where it is now.

Precision: rerun stores 2D geometry as float32. So that metrics recomputed
from the log equal those of the live episode, the exact float64 values ride
along as extra components: `world/robot` has `time`, `position` and
`velocity`; `world/goal` has `position`; `world/obstacles` (static) has
`radius`, `from_wall`, `initial_position` (the centres at t = 0) and
`velocity` (constant), from which the metrics integrate the obstacles'
exact positions. Series are float64. Obstacle positions, forces,
cones and the other drawn geometry are float32.
"""

from __future__ import annotations

import math
import os
import uuid
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
import rerun.blueprint as rrb

from research.config import MetricsConfig
from research.world.scenario import Scenario

# Timelines
STEP = "step"
SIM_TIME = "sim_time"

# Entity paths
WORLD = "world"
GOAL = "world/goal"
ROBOT = "world/robot"
OBSTACLES = "world/obstacles"
PATH = "world/path"
OPTIMAL_PATH = "world/optimal_path"
FORCES = {
    "attractive": "world/forces/attractive",
    "repulsive": "world/forces/repulsive",
    "total": "world/forces/total",
}
COMMAND = "world/command"
SA_CANDIDATE = "world/sa/candidate"
SA_WAYPOINT = "world/sa/waypoint"
VELOCITY = "velocity"
VO_CONES = "velocity/cones"
VO_RAV = "velocity/rav"
VO_WEDGE = "velocity/wedge"
VO_CHOSEN = "velocity/chosen"
LIMIT_SPEED = "velocity/limits/max_speed"
LIMIT_ACCEL = "velocity/limits/accel"
CURRENT_VELOCITY = "velocity/current"
SERIES_DISTANCE = "series/distance_to_goal"
SERIES_CLEARANCE = "series/clearance"
SERIES_SPEED = "series/speed"
SERIES_MODE = "series/mode"
SERIES_FORCE = {name: f"series/force/{name}" for name in FORCES}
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

# Extra float64 components (see "Precision" above)
EXACT_TIME = "time"
EXACT_POSITION = "position"
EXACT_VELOCITY = "velocity"
EXACT_RADIUS = "radius"
INITIAL_POSITION = "initial_position"
FROM_WALL = "from_wall"
FALLBACK = "fallback"

# Drawing constants
CONE_LENGTH = 3.0  # cone edges are drawn CONE_LENGTH * max_speed long [m/s]
CIRCLE_SEGMENTS = 64
ARC_SEGMENTS = 24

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
OPTIMAL_COLOR = (200, 200, 200)  # the lower-bound path: a thin light line under the real one


def recording_id_for(config_yaml: str) -> str:
    """The recording id of a run: uuid5 of its resolved config text, so the
    same config (seed included) gives the same id and different ones differ."""
    return str(uuid.uuid5(uuid.NAMESPACE_URL, config_yaml))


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


def default_blueprint(scenario: Scenario) -> rrb.Blueprint:
    """The map next to the velocity space next to a column of time series.

    The 2D views take the root as origin and restrict their contents to
    ``world/**`` / ``velocity/**``: a view does not apply its origin's own
    transform, so the y-flip logged on ``world`` only shows when the view's
    origin is above it (checked with a headless screenshot in 0.41).
    """
    xmin, ymin, xmax, ymax = (float(b) for b in scenario.bounds)
    v = 1.1 * scenario.max_speed
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial2DView(
                name="map",
                origin="/",
                contents=f"/{WORLD}/**",
                # in the root's coordinates, where y is flipped
                visual_bounds=rrb.VisualBounds2D(x_range=[xmin, xmax], y_range=[-ymax, -ymin]),
            ),
            rrb.Spatial2DView(
                name="velocity space",
                origin="/",
                contents=f"/{VELOCITY}/**",
                visual_bounds=rrb.VisualBounds2D(x_range=[-v, v], y_range=[-v, v]),
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(
                    name="distance to goal, clearance [m]", contents=[f"/{SERIES_DISTANCE}", f"/{SERIES_CLEARANCE}"]
                ),
                rrb.TimeSeriesView(name="speed [m/s]", contents=[f"/{SERIES_SPEED}"]),
                rrb.TimeSeriesView(name="mode", contents=[f"/{SERIES_MODE}"]),
                rrb.TimeSeriesView(name="forces", contents=["/series/force/**"]),
                rrb.TimeSeriesView(name="simulated annealing", contents=["/series/sa/**"]),
                rrb.TextLogView(name="events", contents=[f"/{EVENTS}", f"/{COLLISIONS}"]),
            ),
            column_shares=[2, 2, 1],
        ),
        rrb.TimePanel(timeline=SIM_TIME),
        collapse_panels=False,
    )


# --------------------------------------------------------------------------
# the sink
# --------------------------------------------------------------------------


class Recorder:
    """Writes one episode to ``path`` (an .rrd file); a ``research.episode.simulate.Sink``.

    properties must hold ``planner``, ``seed`` and ``dt``; the recorder adds
    ``scenario``, ``modes``, ``robot_radius``, ``goal_tolerance``,
    ``max_speed`` and ``max_accel`` from the scenario, and ``stopped_speed``
    and ``discomfort_distance`` from ``metrics`` (the parameters the run's
    metrics are computed with; None: the defaults). ``chunk_steps`` frames
    are buffered before their columns are sent (memory vs per-call cost).
    """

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
        application_id: str = "research",
        chunk_steps: int = 2000,
        metrics: MetricsConfig | None = None,
    ) -> None:
        if chunk_steps < 1:
            raise ValueError(f"chunk_steps must be >= 1, got {chunk_steps}")
        missing = [k for k in ("planner", "seed", "dt") if k not in properties]
        if missing:
            raise ValueError(f"Recorder properties must include {missing}, got {sorted(properties)}")
        bad = [m for m in modes if "," in m]
        if bad or not modes:
            raise ValueError(f"modes must be a non-empty tuple of names without commas, got {modes!r}")
        self.path = Path(path)
        self.partial = self.path.with_name(self.path.name + ".partial")
        self.scenario = scenario
        self.modes = tuple(modes)
        self.chunk_steps = int(chunk_steps)
        self._frames: list = []
        self._n_frames = 0
        self._prev_mode = self.modes[0]  # the mode before the first decision
        self._visible: dict[str, bool] = {}
        self._open = True
        self.metrics = metrics if metrics is not None else MetricsConfig()

        # send_properties=False: no wall-clock start time in the file.
        # batcher NEVER: logged (batched) data leaves only at our explicit
        # flushes, before each column batch, so the chunks' order in the file
        # does not depend on the batcher's wall-clock tick (under load it did:
        # the same run gave files `rerun rrd compare` called different).
        self.rec = rr.RecordingStream(application_id, recording_id=recording_id, send_properties=False,
                                      batcher_config=rr.ChunkBatcherConfig.NEVER())
        if not rr.is_enabled(self.rec):
            raise RuntimeError(
                "rerun logging is disabled (environment RERUN=off) but a Recorder was asked for: "
                "unset RERUN, or turn logging off in the config (log.enabled=false)"
            )
        self.rec.set_log_time_enabled(False)
        self.partial.parent.mkdir(parents=True, exist_ok=True)
        try:
            self.rec.save(self.partial, default_blueprint=default_blueprint(scenario))
            self._log_start(properties, config_yaml, scenario_yaml)
        except BaseException:
            # a Ctrl-C while the file is being started (measured: 4 runs in
            # 10 interrupted as soon as the file appeared left it behind)
            self.abort()
            raise

    def _log_start(self, properties: dict, config_yaml: str, scenario_yaml: str | None) -> None:
        """The recording's properties, the config and the scenery, static."""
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
            "stopped_speed": float(self.metrics.stopped_speed),
            "discomfort_distance": float(self.metrics.discomfort_distance),
        }
        self.rec.send_recording_name(f"{props['planner']}/{scenario.name}/{props['seed']}")
        self.rec.send_property(PROPERTIES_NAME, _any_values(props))
        self.rec.log(CONFIG, rr.TextDocument(config_yaml, media_type=rr.MediaType.TEXT), static=True)
        if scenario_yaml is not None:
            self.rec.log(SCENARIO, rr.TextDocument(scenario_yaml, media_type=rr.MediaType.TEXT), static=True)
        self.dt = float(props["dt"])
        self._log_scenery()

    # -- static data -------------------------------------------------------

    def _log_scenery(self) -> None:
        rec, sc = self.rec, self.scenario
        flip = rr.Transform3D(scale=[1.0, -1.0, 1.0])
        rec.log(WORLD, flip, static=True)
        rec.log(VELOCITY, flip, static=True)
        rec.log(
            GOAL,
            rr.Points2D([sc.goal], radii=[sc.goal_tolerance], colors=[BLUE], draw_order=10.0),
            rr.AnyValues(**{EXACT_POSITION: _vec2_column(sc.goal[None, :])}),
            static=True,
        )
        rec.log(
            ROBOT, rr.Points2D.from_fields(radii=[sc.robot_radius], colors=[ROBOT_COLOR], draw_order=40.0), static=True
        )
        if sc.n_obstacles:
            colors = np.where(sc.from_wall[:, None], DARK_RED, RED).astype(np.uint8)
            rec.log(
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
        for name, path in FORCES.items():
            rec.log(path, rr.Arrows2D.from_fields(colors=[FORCE_COLORS[name]], draw_order=50.0), static=True)
        rec.log(COMMAND, rr.Arrows2D.from_fields(colors=[COMMAND_COLOR], draw_order=51.0), static=True)
        # radii in UI points: markers keep their size on screen
        candidate = rr.Points2D.from_fields(radii=rr.Radius.ui_points(5.0), colors=[SA_CANDIDATE_COLOR])
        rec.log(SA_CANDIDATE, candidate, static=True)
        waypoint = rr.Points2D.from_fields(radii=rr.Radius.ui_points(6.0), colors=[SA_WAYPOINT_COLOR])
        rec.log(SA_WAYPOINT, waypoint, static=True)

        v = sc.max_speed
        rec.log(VO_CONES, rr.LineStrips2D.from_fields(colors=[RED]), static=True)
        rec.log(VO_RAV, rr.Points2D.from_fields(radii=rr.Radius.ui_points(2.0), colors=[GREY]), static=True)
        rec.log(VO_WEDGE, rr.LineStrips2D.from_fields(colors=[BLUE]), static=True)
        rec.log(VO_CHOSEN, rr.Arrows2D.from_fields(colors=[COMMAND_COLOR], draw_order=50.0), static=True)
        rec.log(LIMIT_SPEED, rr.LineStrips2D(circle_strips(np.zeros((1, 2)), v), colors=[GREY]), static=True)
        accel = self.scenario.max_accel * self.dt
        rec.log(LIMIT_ACCEL, rr.LineStrips2D(circle_strips(np.zeros((1, 2)), accel), colors=[ROBOT_COLOR]), static=True)
        rec.log(
            CURRENT_VELOCITY, rr.Points2D.from_fields(radii=rr.Radius.ui_points(5.0), colors=[ROBOT_COLOR]), static=True
        )

        lines = {
            SERIES_DISTANCE: ("distance to goal [m]", BLUE, "linear"),
            SERIES_CLEARANCE: ("clearance [m]", RED, "linear"),
            SERIES_SPEED: ("speed [m/s]", ROBOT_COLOR, "linear"),
            SERIES_MODE: ("mode (" + ", ".join(f"{i}={m}" for i, m in enumerate(self.modes)) + ")", GREY, "stepafter"),
            SERIES_SA_TEMPERATURE: ("temperature", (255, 120, 0), "linear"),
            SERIES_SA_COST: ("cost", SA_CANDIDATE_COLOR, "linear"),
        }
        for name in FORCES:
            lines[SERIES_FORCE[name]] = (f"|F {name}|", FORCE_COLORS[name], "linear")
        for path, (label, color, interp) in lines.items():
            rec.log(path, rr.SeriesLines(colors=[color], names=[label], interpolation_mode=interp), static=True)
        rec.log(SERIES_SA_ACCEPTED, rr.SeriesPoints(colors=[SA_WAYPOINT_COLOR], names=["accepted"]), static=True)

    @classmethod
    def for_run(
        cls, path: Path, *, scenario: Scenario, planner, seed: int, dt: float, config_yaml: str,
        scenario_yaml: str | None = None, chunk_steps: int = 2000, bound=None,
        metrics: MetricsConfig | None = None,
    ) -> "Recorder":
        """The recorder of one run of ``planner`` (its name and modes), with the
        run properties and a recording id derived from the config text.
        ``bound``: the scenario's ``research.episode.metrics.PathBound``, logged as
        the properties optimal_path_length (NaN: none) and optimal_path_kind,
        and drawn at ``world/optimal_path``. ``metrics``: the parameters the
        run's metrics are computed with (None: the defaults)."""
        props = {"planner": planner.name, "scenario": scenario.name, "seed": seed, "dt": dt}
        if bound is not None:
            props["optimal_path_length"] = math.nan if bound.length is None else float(bound.length)
            props["optimal_path_kind"] = bound.kind
        recorder = cls(
            path,
            scenario=scenario,
            modes=tuple(planner.modes),
            properties=props,
            config_yaml=config_yaml,
            scenario_yaml=scenario_yaml,
            recording_id=recording_id_for(config_yaml),
            chunk_steps=chunk_steps,
            metrics=metrics,
        )
        if bound is not None and len(bound.waypoints) >= 2:
            recorder.rec.log(
                OPTIMAL_PATH,
                rr.LineStrips2D([bound.waypoints], colors=[OPTIMAL_COLOR], radii=rr.Radius.ui_points(1.0),
                                draw_order=25.0),
                static=True,
            )
        return recorder

    # -- the sink ----------------------------------------------------------

    def record(self, frame) -> None:
        """Buffer one frame; its data is sent with its chunk."""
        if not self._open:
            raise RuntimeError(f"Recorder for {self.path} is closed")
        self._frames.append(frame)
        self._n_frames += 1
        if len(self._frames) >= self.chunk_steps:
            self._flush()

    def close(self, episode) -> None:
        """Send the last chunk, the path and the result, write the footer and
        move the file into place."""
        if not self._open:
            raise RuntimeError(f"Recorder for {self.path} is closed")
        try:
            if self._n_frames != episode.steps + 1:
                raise RuntimeError(
                    f"Recorder got {self._n_frames} frames for an episode of {episode.steps} steps "
                    f"(expected {episode.steps + 1})"
                )
            self._flush()
            rec = self.rec
            rec.log(PATH, rr.LineStrips2D([episode.positions], colors=[PATH_COLOR], draw_order=30.0), static=True)
            result = {
                "outcome": episode.outcome,
                "steps": int(episode.steps),
                "planner": episode.planner,
                "scenario": episode.scenario,
                "seed": int(episode.seed),
                "dt": float(episode.dt),
            }
            rec.log(RESULT, _any_values(result), static=True)
            if episode.collision is not None:
                step, _, text = episode.collision
                rec.set_time(STEP, sequence=int(step))
                rec.set_time(SIM_TIME, duration=np.timedelta64(round(step * episode.dt * 1e9), "ns"))
                rec.log(COLLISIONS, rr.TextLog(text, level="WARN"))
            rec.flush()
            rec.disconnect()  # writes the footer
        except BaseException:
            self.abort()
            raise
        self._open = False
        os.replace(self.partial, self.path)
        self._release()

    def abort(self) -> None:
        """Stop recording and delete the partial file (a run that raised).
        After ``close`` or an earlier abort there is nothing to stop: the
        finished log stays (an interrupt can land between the episode's
        close and the run's end)."""
        self._open = False
        self._frames = []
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
        stream that ``save(default_blueprint=...)`` creates inside rerun keeps
        its two threads all the same (not reachable from here), so a process
        that writes many logs still grows: measured over 40 IAPF-MVVO crowd
        episodes in one process, 1.3 MB a logged episode with this against
        1.9 MB without (research's sweep launcher recycles its workers)."""
        self.rec = None
        rr.bindings.flush_and_cleanup_orphaned_recordings()

    # -- one chunk ---------------------------------------------------------

    def _flush(self) -> None:
        frames, self._frames = self._frames, []
        if not frames:
            return
        self.rec.flush()  # batched static data first: a deterministic chunk order
        chunk = _Chunk(self.rec, frames, self._visible)
        self._send_world(chunk, frames)
        decisions, self._prev_mode = _unpack(frames, self.modes, self._prev_mode)
        self._send_decisions(chunk, decisions)

    def _send_world(self, c: _Chunk, frames: list) -> None:
        n, n_obs = len(frames), self.scenario.n_obstacles
        pos, vel = c.position, c.velocity
        obstacles = np.array([f.obstacle_centers for f in frames], dtype=np.float64).reshape(n * n_obs, 2)
        clearance = np.fromiter((f.clearance for f in frames), np.float64, n)
        distance = np.fromiter((f.distance_to_goal for f in frames), np.float64, n)
        mode = np.fromiter((f.mode_index for f in frames), np.float64, n)
        exact = {
            EXACT_TIME: pa.array(c.times, pa.float64()),
            EXACT_POSITION: _vec2_column(pos),
            EXACT_VELOCITY: _vec2_column(vel),
        }
        c.send(ROBOT, [*rr.Points2D.columns(positions=pos), *rr.AnyValues.columns(**exact)])
        c.send(OBSTACLES, rr.Points2D.columns(positions=obstacles).partition(np.full(n, n_obs)))
        c.send(CURRENT_VELOCITY, rr.Points2D.columns(positions=vel))
        # the static accel circle moved to v_k: 3 numbers a frame, not a polygon
        c.send(LIMIT_ACCEL, rr.Transform3D.columns(translation=np.column_stack([vel, np.zeros(n)])))
        c.send(SERIES_DISTANCE, rr.Scalars.columns(scalars=distance))
        c.send(SERIES_SPEED, rr.Scalars.columns(scalars=np.hypot(vel[:, 0], vel[:, 1])))
        c.send(SERIES_MODE, rr.Scalars.columns(scalars=mode))
        # infinite clearance (no obstacles) is not logged; the reader gives inf back
        finite = np.isfinite(clearance)
        c.send(SERIES_CLEARANCE, rr.Scalars.columns(scalars=clearance[finite]), finite)

    def _send_decisions(self, c: _Chunk, d: _Decisions) -> None:
        pos, v_max = c.position, self.scenario.max_speed
        if d.forces.any() or self._visible.get(FORCES["total"], False):
            att, rep = _stacked(d.attractive), _stacked(d.repulsive)
            for name, vectors in (("attractive", att), ("repulsive", rep), ("total", att + rep)):
                c.send_sometimes(FORCES[name], d.forces, rr.Arrows2D.columns(origins=pos[d.forces], vectors=vectors))
                c.send(SERIES_FORCE[name], rr.Scalars.columns(scalars=np.hypot(vectors[:, 0], vectors[:, 1])), d.forces)
        c.send_sometimes(
            COMMAND, d.command_at, rr.Arrows2D.columns(origins=pos[d.command_at], vectors=_stacked(d.command))
        )

        if d.vo.any() or self._visible.get(VO_CHOSEN, False):
            cones = cone_strips(_stacked(d.apex), _stacked(d.left), _stacked(d.right), CONE_LENGTH * v_max)
            c.send_sometimes(VO_CONES, d.n_cones, rr.LineStrips2D.columns(strips=cones))
            c.send_sometimes(VO_RAV, d.n_rav, rr.Points2D.columns(positions=_stacked(d.rav)))
            wedges = np.array([wedge_strip(g, h, v_max) for g, h in d.wedge]).reshape(-1, ARC_SEGMENTS + 3, 2)
            c.send_sometimes(VO_WEDGE, d.vo, rr.LineStrips2D.columns(strips=wedges))
            chosen = _stacked(d.chosen)
            arrows = rr.Arrows2D.columns(origins=np.zeros_like(chosen), vectors=chosen)
            fallback = rr.AnyValues.columns(**{FALLBACK: pa.array(d.fallback, pa.string())})
            c.send_sometimes(VO_CHOSEN, d.vo, rr.ComponentColumnList([*arrows, *fallback]))

        if d.sa.any() or self._visible.get(SA_WAYPOINT, False):
            c.send_sometimes(SA_WAYPOINT, d.sa, rr.Points2D.columns(positions=_stacked(d.waypoint)))
            c.send_sometimes(SA_CANDIDATE, d.candidate_at, rr.Points2D.columns(positions=_stacked(d.candidate)))
            c.send(SERIES_SA_TEMPERATURE, rr.Scalars.columns(scalars=np.array(d.temperature, float)), d.sa)
            c.send(SERIES_SA_COST, rr.Scalars.columns(scalars=np.array(d.cost, float)), d.sa)
            c.send(SERIES_SA_ACCEPTED, rr.Scalars.columns(scalars=np.array(d.accepted, float)), d.candidate_at)

        if d.event_text:
            text = rr.TextLog.columns(text=d.event_text, level=["INFO"] * len(d.event_text))
            c.send(EVENTS, text, d.event_at)


def _stacked(blocks: list, width: int = 2) -> np.ndarray:
    """Blocks of (n_i, width) or (width,) -> (sum n_i, width)."""
    return np.concatenate([np.reshape(b, (-1, width)) for b in blocks]) if blocks else np.zeros((0, width))


class _Chunk:
    """The frames of one chunk: their time columns, and sending helpers."""

    def __init__(self, rec: rr.RecordingStream, frames: list, visible: dict[str, bool]) -> None:
        n = len(frames)
        self.rec = rec
        self.visible = visible
        self.steps = np.fromiter((f.step for f in frames), np.int64, n)
        self.times = np.fromiter((f.time for f in frames), np.float64, n)
        self.position = np.array([f.position for f in frames], dtype=np.float64).reshape(n, 2)
        self.velocity = np.array([f.velocity for f in frames], dtype=np.float64).reshape(n, 2)
        # nearest nanosecond: TimeColumn would truncate float seconds
        self.ns = np.round(self.times * 1e9).astype(np.int64).astype("timedelta64[ns]")
        self.indexes = self._indexes(None)

    def _indexes(self, rows: np.ndarray | None) -> list[rr.TimeColumn]:
        steps, ns = (self.steps, self.ns) if rows is None else (self.steps[rows], self.ns[rows])
        return [rr.TimeColumn(STEP, sequence=steps), rr.TimeColumn(SIM_TIME, duration=ns)]

    def _send_rows(self, path: str, rows: np.ndarray | None, columns) -> None:
        indexes = self.indexes if rows is None else self._indexes(rows)
        self.rec.send_columns(path, indexes=indexes, columns=columns)

    def send(self, path: str, columns, rows: np.ndarray | None = None) -> None:
        """One row per frame, or per frame of the boolean mask ``rows``."""
        if rows is None or rows.any():
            self._send_rows(path, rows, columns)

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
        mode = modes[f.mode_index]
        if diag.event is not None:
            d.event_at[i] = True
            d.event_text.append(f"{prev_mode} -> {mode}: {diag.event}")
        prev_mode = mode
    return d, prev_mode
