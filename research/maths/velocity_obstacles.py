"""Velocity Obstacles for a holonomic disc robot among moving discs: the
cones (Eq. 1-2), their union (Eq. 3), RV and RAV (Eq. 4), and the To Goal
(section 2.3.1 TG) and Maximum Velocity (section 2.3.2 MV) decisions,
compiled with numba. The one implementation of each; the tests check it
against closed forms and brute-force sampling.

References
----------
P. Fiorini and Z. Shiller, "Motion planning in dynamic environments using
Velocity Obstacles", The International Journal of Robotics Research 17(7),
760-772, 1998. The paper ("Motion Planning for Mobile Robots, Combining
Artificial Potential Field and Velocity Obstacle Algorithms"), section 2.

Conventions (units: metres, seconds, m/s)
-----------------------------------------
* The robot is a disc at ``p`` (2,) of radius ``r_R``. Obstacle ``i`` is a disc
  at ``c_i`` of radius ``r_i`` moving with constant velocity ``u_i``. Every
  obstacle is inflated to ``R_i = r_i + r_R + margin`` so the robot is a point.
* ``v`` (absolute robot velocity) is in ``VO_i`` iff some ``t`` in
  ``(0, horizon]`` has ``|(p - c_i) + t (v - u_i)| < R_i``. The inequality is
  strict: grazing an inflated disc is safe, so every ``VO_i`` is open and RAV
  is closed, which lets TG and MV attain their maxima exactly.
  ``horizon = inf`` is the paper's untruncated cone.
* A robot already inside (or touching) an inflated disc, ``|p - c_i| <= R_i``,
  would find every velocity in the strict definition above. Instead ``VO_i`` is
  then the open half-plane of velocities whose relative velocity ``v - u_i`` has
  a strictly positive component towards ``c_i`` (moving deeper), whatever the
  horizon; moving away or tangentially is allowed so the robot can get out.
  A robot centred exactly on ``c_i`` has no "deeper": that ``VO_i`` is empty.
* RV (reachable velocities) is the lens ``|v| <= max_speed`` and
  ``|v - v_current| <= max_accel * dt``. If ``|v_current|`` exceeds
  ``max_speed + max_accel * dt`` the lens is empty and the only answer is to
  decelerate as hard as allowed (the "stop" fallback).
* Membership tests on RV allow ``1e-12`` of the velocity scale for rounding.

Fallback chain of TG and MV (``FALLBACKS``)
-------------------------------------------
``"none"``    the strategy's exact optimum.
``"widened"`` (MV only) the wedge held no RAV velocity; it is widened by
              ``widen_step`` until it does, at most to ``pi`` (the whole RV).
              The zero velocity belongs to every wedge, so this happens only
              when stopping is unsafe or unreachable, or when
              ``accept_stop=False`` refuses a stop as the wedge's answer.
``"max_ttc"`` RAV is empty (MV), or the goal ray holds no RAV velocity (TG):
              among RV samples and exact candidates, the velocity with the
              largest time to collision, ties broken by the speed towards the
              goal. The exact candidates include MV's optimum over the whole RV
              when one exists, so this is in RAV whenever RAV is not empty.
``"stop"``    RV is empty or nothing else is defined: the reachable velocity
              closest to zero (brake as hard as allowed).

How MV is found
---------------
RAV is RV minus a union of open cones, so its fastest point in a wedge is a
vertex of the arrangement: a crossing of two boundary curves (cone edges,
truncation circles, RV's two circles, the wedge's edges) or an extreme of an
arc. One MV step is one compiled call: the cones from the raw obstacle
arrays (only those that can meet RV), the candidates, each moved a nudge
into its neighbouring sectors (rounding decides membership on a boundary),
and the fastest candidate outside the union by the exact membership test.
What keeps it fast without changing the answer:

* the membership test stops at the first cone that holds a point and moves
  that cone to the front of the order (a hit anywhere rejects the point);
* each cone edge is first cut to its free pieces: the parts of its range in
  RV that no other convex VO_j holds deeper than a margin (the depth inside
  a cone is the smaller of two affine functions along a line, so each VO_j
  removes one interval). Vertices off those pieces, and their nudged copies,
  are inside some open VO_j, so never chosen and never formed;
* the candidate of largest speed is found in one pass instead of a sort;
* the max-time-to-collision fallback takes candidates in decreasing order of
  an upper bound and stops a candidate's minimum over the cones once it is
  below the tie band of the best one.

TG (``to_goal``) scans the goal ray exactly: each cone removes the open
intervals of speed between its crossings with the ray.

Compilation
-----------
Every kernel is compiled for one signature (float64 scalars, C-contiguous
float64 arrays: the entry points convert their arguments), on first use, and
cached on disk next to this file (``cache=True``); later processes load the
machine code. The few-line helpers are inlined into their callers instead of
compiled on their own (numba's cost is mostly per compiled function).
``warm_up`` compiles or loads everything on its own small scene.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# numba freezes module globals at compile time: these are constants.
# MV's tie rule: speeds closer than this are equal and the smaller angle to
# the goal wins.
SPEED_TIE_TOLERANCE = 1e-9  # [m/s]
# Angles to the goal closer than this are equal too; the velocity more to the
# left of the goal direction (larger ghat x v) then wins. Without it a scene
# symmetric about the goal line (a disc centred on it) is decided by the last
# ulp of atan2, which differs between maths libraries.
ANGLE_TIE_TOLERANCE = 1e-9  # [rad]
# Exact vertices lie on set boundaries where rounding decides membership; MV
# and TG test copies moved this far (times the velocity scale) into each
# neighbouring sector. About 1e6 ulps: beyond rounding, below any speed that
# matters.
_NUDGE = 1e-10  # [-] times the velocity scale
# Points on a wedge edge have to count as in the wedge despite rounding.
_WEDGE_TOLERANCE = 1e-12  # [rad]
# Rounding allowance of RV membership.
_RV_TOLERANCE = 1e-12  # [-] times the velocity scale
# Two unit directions whose cross product is below this are parallel.
_PARALLEL = 1e-12  # [-]
# Free pieces kept per cone edge by _free_intervals (beyond: kept whole).
_MAX_PIECES = 8
FALLBACKS = ("none", "widened", "max_ttc", "stop")
_NONE, _WIDENED, _MAX_TTC, _STOP = 0, 1, 2, 3
_PI = math.pi
_TWO_PI = 2.0 * math.pi

# --------------------------------------------------------------------------
# RV (Eq. 4), as a small float array: vmax, vcx, vcy, reach, tol, scale
# --------------------------------------------------------------------------


@njit(inline="always")
def _make_rv(vcx, vcy, vmax, reach):
    scale = max(vmax, math.hypot(vcx, vcy), reach)
    if not scale > 0.0:
        scale = 1e-12
    return np.array([vmax, vcx, vcy, reach, _RV_TOLERANCE * scale, scale])


@njit(inline="always")
def _in_rv(x, y, rv, slack):
    tol = rv[4] + slack
    dx, dy = x - rv[1], y - rv[2]
    return math.sqrt(x * x + y * y) <= rv[0] + tol and math.sqrt(dx * dx + dy * dy) <= rv[3] + tol


@njit(inline="always")
def _stop_velocity(rv):
    speed = math.hypot(rv[1], rv[2])
    if speed <= rv[3]:
        return 0.0, 0.0
    f = (speed - rv[3]) / speed
    return rv[1] * f, rv[2] * f


@njit(inline="always")
def _angle_to(x, y, gx, gy):
    return math.atan2(abs(gx * y - gy * x), (x * gx + y * gy) + 0.0)


@njit(inline="always")
def _rotate(x, y, angle):
    """(x, y) turned counter-clockwise by ``angle`` [rad]."""
    co, si = math.cos(angle), math.sin(angle)
    return co * x - si * y, si * x + co * y


@njit(inline="always")
def _rv_is_empty(rv):
    """|v_current| beyond max_speed + max_accel dt: no reachable velocity
    (Eq. 4's RV is empty)."""
    sx, sy = _stop_velocity(rv)
    return math.sqrt(sx * sx + sy * sy) > rv[0] + rv[4]


@njit(inline="always")
def _unit(x, y, fx, fy):
    n = math.sqrt(x * x + y * y)
    if n > 0.0:
        return x / n, y / n
    return fx, fy


# Compilation cost is mostly per compiled function: the few-line helpers are
# inlined into their callers (numba's inline="always": compiled as part of
# them, never on their own), and the helpers called with constant arguments
# (a count of 0, a flag) carry their signature (``_typed``), since numba
# would otherwise compile one specialisation per literal value seen at a call
# site. They are compiled for it when a kernel is first needed, not at import
# as ``njit(signature)`` would: a fresh checkout's first run then starts its
# second compiling process at once instead of after them.
_TYPED: list = []  # (dispatcher, signature) of every typed helper
_PENDING: list = []  # those not compiled in this process yet


def _typed(signature: str):
    """``njit(signature, cache=True)``, compiled by ``_compile_typed``."""
    def wrap(fn):
        dispatcher = njit(cache=True)(fn)
        _TYPED.append((dispatcher, signature))
        _PENDING.append((dispatcher, signature))
        return dispatcher
    return wrap


def _compile_typed() -> None:
    """Compile (or load from the cache) each typed helper for its signature
    alone, then no other: a caller compiled later converts its arguments to
    it. Every entry point that reaches one calls this first (through
    ``_obstacles`` or ``_vec``); ``entry_times`` reaches none."""
    while _PENDING:
        dispatcher, signature = _PENDING.pop(0)
        dispatcher.compile(signature)
        dispatcher.disable_compile()

# --------------------------------------------------------------------------
# Sorting. numba compiles np.argsort, np.sort and np.unique afresh in every
# process that compiles a caller (seconds each, and one implementation per
# kind); this one is compiled once and cached. Unstable, it is numba's own
# np.argsort algorithm (median-of-three quicksort, insertion sort below 15
# keys, NaN last), so the order, ties included, is the one np.argsort gave;
# stable, equal keys keep their index order, as with kind="mergesort".
# --------------------------------------------------------------------------

_SMALL_SORT = 15  # [keys] numba's SMALL_QUICKSORT
_SORT_STACK = 100  # [partitions] numba's MAX_STACK


@njit(inline="always")
def _before(keys, a, b, stable):
    """Index a goes before index b: a smaller key (NaN last), or, stable, an
    equal key and a smaller index."""
    ka, kb = keys[a], keys[b]
    if ka < kb or (kb != kb and ka == ka):
        return True
    return stable and not (kb < ka or (ka != ka and kb == kb)) and a < b


@_typed("int64[::1](float64[:], boolean)")
def _argsort(keys, stable):
    """The indices that sort ``keys`` ascending (see above)."""
    n = keys.shape[0]
    r = np.empty(n, dtype=np.int64)
    for i in range(n):
        r[i] = i
    if n < 2:
        return r
    stack = np.empty((_SORT_STACK, 2), dtype=np.int64)
    stack[0, 0], stack[0, 1] = 0, n - 1
    top = 1
    while top > 0:
        top -= 1
        low, high = stack[top, 0], stack[top, 1]
        while high - low >= _SMALL_SORT:
            mid = (low + high) >> 1
            if _before(keys, r[mid], r[low], stable):
                r[low], r[mid] = r[mid], r[low]
            if _before(keys, r[high], r[mid], stable):
                r[high], r[mid] = r[mid], r[high]
            if _before(keys, r[mid], r[low], stable):
                r[low], r[mid] = r[mid], r[low]
            r[high], r[mid] = r[mid], r[high]
            pivot = r[high]
            i, j = low, high - 1
            while True:
                while i < high and _before(keys, r[i], pivot, stable):
                    i += 1
                while j >= low and _before(keys, pivot, r[j], stable):
                    j -= 1
                if i >= j:
                    break
                r[i], r[j] = r[j], r[i]
                i += 1
                j -= 1
            r[i], r[high] = r[high], r[i]
            if high - i > i - low:
                if high > i:
                    stack[top, 0], stack[top, 1] = i + 1, high
                    top += 1
                high = i - 1
            else:
                if i > low:
                    stack[top, 0], stack[top, 1] = low, i - 1
                    top += 1
                low = i + 1
        for a in range(low + 1, high + 1):
            k = r[a]
            b = a
            while b > low and _before(keys, k, r[b - 1], stable):
                r[b] = r[b - 1]
                b -= 1
            r[b] = k
    return r


@njit(inline="always")
def _sort4(bp):
    """Sort the 4 values of ``bp`` in place (ascending, NaN last)."""
    order = _argsort(bp, False)
    s0, s1, s2, s3 = bp[order[0]], bp[order[1]], bp[order[2]], bp[order[3]]
    bp[0], bp[1], bp[2], bp[3] = s0, s1, s2, s3


@njit(inline="always")
def _top_distinct(values, k):
    """The ``k`` largest distinct values, largest first: np.unique(values)[::-1][:k]."""
    order = _argsort(values, False)
    out = np.empty(min(k, values.shape[0]))
    n = 0
    for t in range(values.shape[0] - 1, -1, -1):
        x = values[order[t]]
        if n == 0 or x != out[n - 1]:
            if n == out.shape[0]:
                break
            out[n] = x
            n += 1
    return out[:n]


# --------------------------------------------------------------------------
# Buffers: (capacity, columns) float arrays and a fill count. Hot helpers
# write one row into room the caller has made and return the new count, so
# that no array is returned (or reference-counted) per vertex.
# --------------------------------------------------------------------------


@njit(inline="always")
def _copy_rows(dst, i0, src, j0, n):
    """dst[i0:i0+n] = src[j0:j0+n], row by row: numba compiles an array
    assignment (``a[:n] = b``, ``a[i] = row``) with its broadcasting and its
    error messages, seconds of compile time in every process that compiles,
    where this loop costs a fraction of one."""
    for i in range(n):
        for j in range(src.shape[1]):
            dst[i0 + i, j] = src[j0 + i, j]


@njit(inline="always")
def _copy_row(dst, i, row):
    """dst[i] = row (1-D), element by element: see ``_copy_rows``."""
    for j in range(row.shape[0]):
        dst[i, j] = row[j]


@njit(inline="always")
def _room(buf, n, extra):
    """``buf``, or a copy with room for ``extra`` more rows after row n."""
    if n + extra <= buf.shape[0]:
        return buf
    new = np.empty((max(2 * buf.shape[0], n + extra), buf.shape[1]))
    _copy_rows(new, 0, buf, 0, n)
    return new


@njit(inline="always")
def _put_vertex(vb, nv, x, y, n1x, n1y, n2x, n2y, ax, ay):
    vb[nv, 0], vb[nv, 1], vb[nv, 2], vb[nv, 3] = x, y, n1x, n1y
    vb[nv, 4], vb[nv, 5], vb[nv, 6], vb[nv, 7] = n2x, n2y, ax, ay
    return nv + 1


@_typed("int64(float64[:, ::1], int64, float64[:, ::1], int64, float64, boolean)")
def _put_nudged(cb, nc, vb, nv, delta, along):
    """Vertices and their nudged copies, in this order: the vertices, then
    each of the four sector copies of all of them, then (``along``) the two copies
    along the first curve. ``cb`` has room for nv * (7 if along else 5)."""
    for i in range(nv):
        cb[nc, 0], cb[nc, 1] = vb[i, 0], vb[i, 1]
        nc += 1
    for s1 in (1.0, -1.0):
        for s2 in (1.0, -1.0):
            for i in range(nv):
                ux, uy = _unit(s1 * vb[i, 2] + s2 * vb[i, 4], s1 * vb[i, 3] + s2 * vb[i, 5], 0.0, 0.0)
                cb[nc, 0], cb[nc, 1] = vb[i, 0] + delta * ux, vb[i, 1] + delta * uy
                nc += 1
    if along:
        for i in range(nv):
            cb[nc, 0], cb[nc, 1] = vb[i, 0] + delta * vb[i, 6], vb[i, 1] + delta * vb[i, 7]
            nc += 1
        for i in range(nv):
            cb[nc, 0], cb[nc, 1] = vb[i, 0] - delta * vb[i, 6], vb[i, 1] - delta * vb[i, 7]
            nc += 1
    return nc


@_typed("float64[:, ::1](float64[:, ::1], int64, float64, boolean)")
def _nudged(vb, nv, delta, along):
    cb = np.empty((nv * (7 if along else 5), 2))
    _put_nudged(cb, 0, vb, nv, delta, along)
    return cb


# --------------------------------------------------------------------------
# Eq. 1-3: cones and the exact membership kernel
# --------------------------------------------------------------------------


@njit(cache=True)
def _cone_row(out, px, py, robot_radius, cx, cy, radius, ux, uy, margin):
    """Writes the cone of one obstacle (Eq. 1-2) into ``out`` (12,): 0-1 apex
    u_i, 2-3 axis, 4 half-angle, 5 |c_i - p|, 6 R_i, 7-8 c_i - p,
    9-10 x0 = p - c_i, 11 gap = |x0|^2 - R_i^2."""
    inflated = radius + robot_radius + margin
    rx, ry = cx - px, cy - py
    d = math.hypot(rx, ry)
    if d > 0.0:
        ax, ay, ratio = rx / d, ry / d, inflated / d
    else:
        ax, ay, ratio = 1.0, 0.0, inflated
    ratio = min(max(ratio, 0.0), 1.0)
    out[0], out[1], out[2], out[3] = ux, uy, ax, ay
    out[4] = math.asin(ratio) if d > inflated else _PI / 2
    out[5], out[6], out[7], out[8] = d, inflated, rx, ry
    out[9], out[10] = -rx, -ry
    out[11] = (d - inflated) * (d + inflated)


@njit(inline="always")
def _entry_root(a, b, cross, gap, radius):
    """Earliest t >= 0 with |x0 + t w| < R [s] from a = |w|^2, b = x0 . w,
    cross = x0 x w and gap = |x0|^2 - R^2: the entry root of
    a t^2 + 2 b t + gap = 0. The discriminant is written a R^2 - (x0 x w)^2
    (Lagrange's identity) because b^2 - a gap cancels catastrophically for far
    obstacles, and the root as gap / (sqrt(disc) - b), which does not cancel
    when b < 0. 0 when already inside and moving deeper, inf when never
    (grazing does not count)."""
    if not b < 0.0:
        return math.inf
    if gap <= 0.0:
        return 0.0
    disc = a * (radius * radius) - cross * cross
    if not disc > 0.0:
        return math.inf
    return gap / (math.sqrt(disc) - b)


@njit(inline="always")
def _entry_time(wx, wy, x0x, x0y, radius, gap):
    """Earliest t >= 0 with |x0 + t w| < R [s] (the time to collision of
    relative velocity w from relative position x0 = p - c_i; ``gap`` is
    |x0|^2 - R^2): ``_entry_root`` of a = |w|^2, b = x0 . w, x0 x w."""
    return _entry_root(wx * wx + wy * wy, x0x * wx + x0y * wy, x0x * wy - x0y * wx, gap, radius)


@njit(cache=True)
def _entry_times(a, b, cross, gap, radius):
    """``_entry_root`` of every candidate k and disc i: a, b, cross (K, N),
    gap, radius (N,); returns (K, N) [s]."""
    out = np.empty(a.shape)
    for k in range(a.shape[0]):
        for i in range(a.shape[1]):
            out[k, i] = _entry_root(a[k, i], b[k, i], cross[k, i], gap[i], radius[i])
    return out


@njit(cache=True)
def _hit(wx, wy, x0x, x0y, radius, gap, horizon):
    """Relative velocity w in VO_i (Eq. 1-2): its collision time is below
    the horizon; with an infinite horizon, the same predicate without the
    division (every finite collision time is below it)."""
    if math.isinf(horizon):
        b = x0x * wx + x0y * wy
        if not b < 0.0:
            return False
        cr = x0x * wy - x0y * wx
        disc = (wx * wx + wy * wy) * (radius * radius) - cr * cr
        return gap <= 0.0 or disc > 0.0
    return _entry_time(wx, wy, x0x, x0y, radius, gap) < horizon


@njit(cache=True)
def _is_free(x, y, cd, order, horizon):
    """(x, y) outside every VO_i of ``cd`` (rows as ``_cones``). ``order`` is
    the order the cones are tried in; a cone that holds the point moves to
    the front."""
    for k in range(order.shape[0]):
        i = order[k]
        if _hit(x - cd[i, 0], y - cd[i, 1], cd[i, 9], cd[i, 10], cd[i, 6], cd[i, 11], horizon):
            if k > 0:
                order[k], order[0] = order[0], i
            return False
    return True


@_typed("boolean(float64[::1], float64, float64, float64, float64, boolean)")
def _cone_meets_disc(c, cx, cy, radius, horizon, use_horizon):
    """The cone row ``c`` can meet the disc (cx, cy, radius): the angle
    from the axis to the disc, less the half-angle, leaves it within reach
    (conservative by a relative 1e-9); with ``use_horizon``, a truncated cone
    also must reach as far as the disc."""
    zx, zy = cx - c[0], cy - c[1]
    zn = math.sqrt(zx * zx + zy * zy)
    cos_phi = (zx * c[2] + zy * c[3]) / (zn if zn > 0.0 else 1.0)
    gap = math.acos(min(max(cos_phi, -1.0), 1.0)) - c[4]
    if gap <= 0.0:
        dist = 0.0
    elif gap >= _PI / 2:
        dist = zn
    else:
        dist = zn * math.sin(min(gap, _PI / 2))
    slack = 1e-9 * (radius + zn) + 1e-12
    meets = dist <= radius + slack and c[6] > 0.0 and c[5] > 0.0
    if meets and use_horizon and math.isfinite(horizon):
        near = (c[5] - c[6]) / horizon
        truncated = not (c[5] <= c[6])
        if truncated and zn + radius + slack < near:
            meets = False
    return meets


@njit(cache=True)
def _misses_disc(px, py, robot_radius, cx, cy, radius, ux, uy, margin, bcx, bcy, brad):
    """True only when the cone of this obstacle certainly misses the disc
    (bcx, bcy, brad), without trigonometry: the angle between b - u_i and the
    axis exceeds half-angle + the disc's angular radius, tested on cosines
    (cos(h + beta) from the sines R/d and brad/|b - u|) with a margin of 1e-4,
    far above the slack of ``_cone_meets_disc``, which decides the rest. A
    prefilter for the one pass over N obstacles."""
    rad = radius + robot_radius + margin
    rx, ry = cx - px, cy - py
    d = math.sqrt(rx * rx + ry * ry)  # not hypot: a prefilter with a margin far above its rounding
    zx, zy = bcx - ux, bcy - uy
    zn = math.sqrt(zx * zx + zy * zy)
    if not (d > rad and zn > brad * (1.0 + 1e-4) + 1e-9):
        return False  # inside the disc (a half-plane), or the apex near the disc: decided exactly
    cos_angle = (zx * rx + zy * ry) / (zn * d)
    ch, sh = math.sqrt((d - rad) * (d + rad)) / d, rad / d
    cb, sb = math.sqrt((zn - brad) * (zn + brad)) / zn, brad / zn
    return cos_angle < ch * cb - sh * sb - 1e-4


@njit(cache=True)
def _disc_inside_cone(c, cx, cy, radius, margin, horizon):
    """VO_i of the cone row ``c`` holds the whole disc (cx, cy, radius),
    deeper than ``margin``: then no velocity of RV is free."""
    d, rad = c[5], c[6]
    inside = d <= rad
    truncated = math.isfinite(horizon) and not inside
    wx, wy = cx - c[0], cy - c[1]
    b = c[9] * wx + c[10] * wy
    if not (d * d > 0.0 and rad > 0.0 and not truncated and b < 0.0):
        return False
    if inside:
        depth = -b / (d if d > 0.0 else 1.0)
    else:
        cr = abs(c[9] * wy - c[10] * wx)
        gap = max((d - rad) * (d + rad), 0.0)
        d2 = d * d
        depth = (rad * -b - math.sqrt(gap) * cr) / (d2 if d2 > 0.0 else 1.0)
    return depth >= radius + margin


# --------------------------------------------------------------------------
# Boundary curves and their intersections
# --------------------------------------------------------------------------


@njit(cache=True)
def _curves(cd, horizon):
    """Lines (L, 5): point, unit direction, lo (the ray is lambda >= lo), two
    per cone (+half-angle edge first). Circles (C, 3): centre, radius, the
    truncation circles: the boundary curves of the union (Eq. 3)."""
    m = cd.shape[0]
    lines = np.empty((2 * m, 5))
    finite = math.isfinite(horizon)
    h = horizon if finite else 1.0
    n_circles = 0
    for i in range(m):
        if finite and not (cd[i, 5] <= cd[i, 6]):
            n_circles += 1
    circles = np.empty((n_circles, 3))
    k = 0
    for i in range(m):
        d, rad = cd[i, 5], cd[i, 6]
        truncated, cx, cy, cr = _truncation_circle(cd, i, horizon)
        offset = math.sqrt(max((d - rad) * (d + rad), 0.0)) / h if truncated else 0.0
        for e in range(2):
            row = lines[2 * i + e]
            row[0], row[1] = cd[i, 0], cd[i, 1]
            row[2], row[3] = _edge_direction(cd, i, e)
            row[4] = offset
        if truncated:
            circles[k, 0], circles[k, 1], circles[k, 2] = cx, cy, cr
            k += 1
    return lines, circles


@njit(inline="always")
def _edge_direction(cd, i, e):
    """Unit direction of cone i's edge e of ``cd`` (0: the +half-angle edge)."""
    return _rotate(cd[i, 2], cd[i, 3], cd[i, 4] if e == 0 else -cd[i, 4])


@njit(cache=True)
def _truncation_circle(cd, i, horizon):
    """(truncated, centre x, centre y, radius) of cone i of ``cd``: a cone is
    truncated when the horizon is finite and its apex is outside the disc
    (d > r); the circle holds the velocities reaching the disc's edge at the
    horizon, centre u + c / h, radius r / h."""
    if not (math.isfinite(horizon) and not (cd[i, 5] <= cd[i, 6])):
        return False, 0.0, 0.0, 0.0
    return True, cd[i, 0] + cd[i, 7] / horizon, cd[i, 1] + cd[i, 8] / horizon, cd[i, 6] / horizon


@_typed("int64(float64[:, ::1], int64, float64, float64, float64, float64, float64, float64, float64, "
        "float64, float64, float64, float64[::1], float64, boolean, float64)")
def _line_line(vb, nv, p1x, p1y, d1x, d1y, lo1, p2x, p2y, d2x, d2y, lo2, rv, tol, along, floor):
    """Crossing of the rays p + lambda d, lambda >= lo, written to row nv of
    ``vb`` when in RV (slack ``tol``) and faster than ``floor``. Returns the
    new count; ``vb`` must have room for one row."""
    den = d1x * d2y - d1y * d2x
    if not abs(den) > _PARALLEL:
        return nv
    relx, rely = p2x - p1x, p2y - p1y
    lam = (relx * d2y - rely * d2x) / den
    mu = (relx * d1y - rely * d1x) / den
    if not (lam >= lo1 - tol and mu >= lo2 - tol):
        return nv
    x, y = p1x + lam * d1x, p1y + lam * d1y
    if _in_rv(x, y, rv, tol) and math.sqrt(x * x + y * y) > floor:
        return _put_vertex(vb, nv, x, y, -d1y, d1x, -d2y, d2x, d1x if along else 0.0, d1y if along else 0.0)
    return nv


@_typed("int64(float64[:, ::1], int64, float64, float64, float64, float64, float64, float64, float64, "
        "float64, float64, float64[::1], float64, float64)")
def _line_circle(vb, nv, px, py, dx, dy, lo, cx, cy, radius, sign, rv, tol, floor):
    """One of the two crossings (``sign``) of a ray and a circle; a
    near-tangent pair gives the tangent point. The along column holds the ray
    direction. As ``_line_line``."""
    relx, rely = px - cx, py - cy
    beta = dx * relx + dy * rely
    cr = dx * rely - dy * relx
    if not abs(cr) <= radius + tol:
        return nv
    root = math.sqrt(max(radius * radius - cr * cr, 0.0))
    lam = (root if sign > 0.0 else -root) - beta
    if not lam >= lo - tol:
        return nv
    x, y = px + lam * dx, py + lam * dy
    if _in_rv(x, y, rv, tol) and math.sqrt(x * x + y * y) > floor:
        nx, ny = _unit(x - cx, y - cy, -dy, dx)
        return _put_vertex(vb, nv, x, y, -dy, dx, nx, ny, dx, dy)
    return nv


@_typed("int64(float64[:, ::1], int64, float64, float64, float64, float64, float64, float64, float64, "
        "float64[::1], float64, float64, boolean)")
def _circle_circle(vb, nv, c1x, c1y, r1, c2x, c2y, r2, sign, rv, tol, floor, in_rv_only):
    """One of the two crossings (``sign``: + the left of c1 -> c2) of two
    circles; kept when in RV (slack ``tol``) and faster than ``floor``, or
    always (``in_rv_only`` False). As ``_line_line``."""
    relx, rely = c2x - c1x, c2y - c1y
    d = math.sqrt(relx * relx + rely * rely)
    if not (d > 0.0 and d <= r1 + r2 + tol and d >= abs(r1 - r2) - tol):
        return nv
    ex, ey = relx / d, rely / d
    along = (r1 * r1 - r2 * r2 + d * d) / (2.0 * d)
    across = math.sqrt(max(r1 * r1 - along * along, 0.0))
    fx, fy = c1x + along * ex, c1y + along * ey
    sx, sy = across * -ey, across * ex
    x, y = (fx + sx, fy + sy) if sign > 0.0 else (fx - sx, fy - sy)
    if not in_rv_only or (_in_rv(x, y, rv, tol) and math.sqrt(x * x + y * y) > floor):
        n1x, n1y = _unit(x - c1x, y - c1y, ex, ey)
        n2x, n2y = _unit(x - c2x, y - c2y, -ex, -ey)
        return _put_vertex(vb, nv, x, y, n1x, n1y, n2x, n2y, 0.0, 0.0)
    return nv


@njit(cache=True)
def _arc_extremes(cb, nc, circles, gx, gy, delta):
    """The farthest point from the origin of each circle (centre, radius
    rows), then the copies moved in and out along its normal."""
    m = circles.shape[0]
    cb = _room(cb, nc, 3 * m)
    for part in range(3):
        for i in range(m):
            ox, oy = _unit(circles[i, 0], circles[i, 1], gx, gy)
            x, y = circles[i, 0] + circles[i, 2] * ox, circles[i, 1] + circles[i, 2] * oy
            if part == 1:
                x, y = x - delta * ox, y - delta * oy
            elif part == 2:
                x, y = x + delta * ox, y + delta * oy
            cb[nc, 0], cb[nc, 1] = x, y
            nc += 1
    return cb, nc


@njit(cache=True)
def _line_ranges(lines, rv, slack):
    """Each ray's part within RV: (L, 4) meets, the largest |v| of the ray
    within RV, and the lambda range [lo, hi] of that part."""
    out = np.empty((lines.shape[0], 4))
    for i in range(lines.shape[0]):
        px, py, dx, dy = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
        lo, hi = lines[i, 4], math.inf
        for k in range(2):
            cx, cy, radius = (0.0, 0.0, rv[0]) if k == 0 else (rv[1], rv[2], rv[3])
            relx, rely = px - cx, py - cy
            beta = dx * relx + dy * rely
            cr = dx * rely - dy * relx
            disc = (radius + slack) * (radius + slack) - cr * cr
            root = math.sqrt(max(disc, 0.0))
            if disc >= 0.0:
                lo, hi = max(lo, -beta - root), min(hi, root - beta)
            else:
                lo, hi = math.inf, -math.inf
        meets = lo <= hi
        lf, hf = (lo, hi) if meets else (0.0, 0.0)
        ax, ay, bx, by = px + lf * dx, py + lf * dy, px + hf * dx, py + hf * dy
        ub = max(math.sqrt(ax * ax + ay * ay), math.sqrt(bx * bx + by * by))
        out[i, 0] = 1.0 if meets else 0.0
        out[i, 1] = ub if meets else -math.inf
        out[i, 2], out[i, 3] = lf, hf
    return out


@njit(cache=True)
def _circle_ranges(circles, rv, slack):
    """Each circle against RV: (C, 2) meets, an upper bound of |v| on it."""
    out = np.empty((circles.shape[0], 2))
    for i in range(circles.shape[0]):
        mx, my, rho = circles[i, 0], circles[i, 1], circles[i, 2]
        meets = True
        for k in range(2):
            cx, cy, radius = (0.0, 0.0, rv[0]) if k == 0 else (rv[1], rv[2], rv[3])
            dx, dy = mx - cx, my - cy
            dist = math.sqrt(dx * dx + dy * dy)
            meets = meets and dist <= rho + radius + slack and dist >= rho - radius - slack
        ub = min(math.sqrt(mx * mx + my * my) + rho, rv[0] + rv[4])
        out[i, 0] = 1.0 if meets else 0.0
        out[i, 1] = ub if meets else -math.inf
    return out


# --------------------------------------------------------------------------
# The scene: candidates independent of the wedge
# --------------------------------------------------------------------------


@njit(inline="always")
def _rv_circles(rv):
    base = np.empty((2, 3))
    base[0, 0], base[0, 1], base[0, 2] = 0.0, 0.0, rv[0]
    base[1, 0], base[1, 1], base[1, 2] = rv[1], rv[2], rv[3]
    return base


@njit(cache=True)
def _lens_candidates(rv, gx, gy, delta, tol):
    """RV's two corners (nudged, whatever their RV membership), the extremes of its arcs, 0, v_current and the stop velocity."""
    vb, nv = np.empty((2, 8)), 0
    for sign in (1.0, -1.0):
        nv = _circle_circle(vb, nv, 0.0, 0.0, rv[0], rv[1], rv[2], rv[3], sign, rv, tol, -math.inf, False)
    cb = np.empty((5 * nv + 9, 2))
    nc = _put_nudged(cb, 0, vb, nv, delta, False)
    cb, nc = _arc_extremes(cb, nc, _rv_circles(rv), gx, gy, delta)
    sx, sy = _stop_velocity(rv)
    for x, y in ((0.0, 0.0), (rv[1], rv[2]), (sx, sy)):
        cb[nc, 0], cb[nc, 1] = x, y
        nc += 1
    return cb[:nc].copy()


@njit(cache=True)
def _fixed_candidates(cd, lines, circles, rv, gx, gy, delta, tol, lens, pieces, count):
    """The candidates that do not depend on the wedge: the lens's, each cone edge with each RV circle, the
    apexes of moving cones and a copy behind each, each truncation circle
    with each RV circle, and the truncation circles' extremes. Points of a
    cone edge off its free pieces are left out (they are not free)."""
    nl, ncir, m = lines.shape[0], circles.shape[0], cd.shape[0]
    base = _rv_circles(rv)
    cb = np.empty((lens.shape[0] + 20 * nl + 2 * m + 23 * ncir, 2))
    nc = lens.shape[0]
    _copy_rows(cb, 0, lens, 0, nc)
    vb = np.empty((4 * max(nl, ncir), 8))
    if nl:
        nv = 0
        for sign in (1.0, -1.0):
            for i in range(nl):
                if count[i] == 0:
                    continue
                for b in range(2):
                    got = _line_circle(vb, nv, lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3], lines[i, 4],
                                       base[b, 0], base[b, 1], base[b, 2], sign, rv, tol, -math.inf)
                    if got > nv and _on_piece(pieces, count, i, _along(lines[i], vb[nv, 0], vb[nv, 1])):
                        nv = got
        nc = _put_nudged(cb, nc, vb, nv, delta, False)
        for part in range(2):
            for i in range(m):
                if cd[i, 0] == 0.0 and cd[i, 1] == 0.0:
                    continue
                # The apex is the start of its edges when the cone is not truncated.
                if lines[2 * i, 4] == 0.0 and not _on_piece(pieces, count, 2 * i, 0.0):
                    continue
                if part == 0:
                    cb[nc, 0], cb[nc, 1] = cd[i, 0], cd[i, 1]
                else:
                    cb[nc, 0], cb[nc, 1] = cd[i, 0] - delta * cd[i, 2], cd[i, 1] - delta * cd[i, 3]
                nc += 1
    if ncir:
        nv = 0
        for sign in (1.0, -1.0):
            for i in range(ncir):
                for b in range(2):
                    nv = _circle_circle(vb, nv, circles[i, 0], circles[i, 1], circles[i, 2], base[b, 0], base[b, 1],
                                        base[b, 2], sign, rv, tol, -math.inf, True)
        nc = _put_nudged(cb, nc, vb, nv, delta, False)
        cb, nc = _arc_extremes(cb, nc, circles, gx, gy, delta)
    return cb[:nc].copy()


@njit(cache=True)
def _wedge_candidates(alpha, gx, gy, lines, circles, rv, delta, tol, pieces, count):
    """Vertices on the wedge edges with every moving cone edge, RV circle and
    truncation circle, nudged."""
    if alpha >= _PI:
        return np.empty((0, 2))
    nw = 1 if alpha <= 0.0 else 2
    rays = np.empty((2, 2))
    if nw == 1:
        rays[0, 0], rays[0, 1] = gx, gy
    else:
        for k in range(2):
            rays[k, 0], rays[k, 1] = _rotate(gx, gy, alpha if k == 0 else -alpha)
    base = _rv_circles(rv)
    nl, ncir = lines.shape[0], circles.shape[0]
    vb = np.empty((max(nw * nl, 2 * nw * (2 + ncir)), 8))
    cb = np.empty((7 * (nw * nl + 2 * nw * (2 + ncir)), 2))
    nv = 0
    for k in range(nw):
        for i in range(nl):
            if (lines[i, 0] != 0.0 or lines[i, 1] != 0.0) and count[i] > 0:
                got = _line_line(vb, nv, 0.0, 0.0, rays[k, 0], rays[k, 1], 0.0, lines[i, 0], lines[i, 1],
                                 lines[i, 2], lines[i, 3], lines[i, 4], rv, tol, True, -math.inf)
                if got > nv and _on_piece(pieces, count, i, _along(lines[i], vb[nv, 0], vb[nv, 1])):
                    nv = got
    nc = _put_nudged(cb, 0, vb, nv, delta, True)
    nv = 0
    for sign in (1.0, -1.0):
        for k in range(nw):
            for j in range(2 + ncir):
                if j < 2:
                    cx, cy, radius = base[j, 0], base[j, 1], base[j, 2]
                else:
                    cx, cy, radius = circles[j - 2, 0], circles[j - 2, 1], circles[j - 2, 2]
                nv = _line_circle(vb, nv, 0.0, 0.0, rays[k, 0], rays[k, 1], 0.0, cx, cy, radius, sign, rv, tol,
                                  -math.inf)
    nc = _put_nudged(cb, nc, vb, nv, delta, True)
    return cb[:nc].copy()


# --------------------------------------------------------------------------
# Section 2.3.2 MV: the fastest free candidate within the wedge
# --------------------------------------------------------------------------


@njit(cache=True)
def _select_fastest(pts, gx, gy, alpha, rv, cd, order, horizon):
    """MV's choice among candidates: of those in RV, in the wedge and
    outside the union, the fastest; speeds within
    SPEED_TIE_TOLERANCE of the fastest tie and the smallest angle to the goal
    wins; angles within ANGLE_TIE_TOLERANCE tie and the largest ghat x v
    (leftmost) wins. One pass instead of a sort: a candidate slower than the
    fastest free one so far by more than the tolerance cannot enter the tie
    band, so it is not tested. Returns (found, x, y)."""
    m = pts.shape[0]
    free = np.zeros(m, dtype=np.bool_)
    best = -math.inf
    for i in range(m):
        x, y = pts[i, 0], pts[i, 1]
        s = math.sqrt(x * x + y * y)
        if s < best - SPEED_TIE_TOLERANCE or not _in_rv(x, y, rv, 0.0):
            continue
        if not _angle_to(x, y, gx, gy) <= alpha + _WEDGE_TOLERANCE:
            continue
        if _is_free(x, y, cd, order, horizon):
            free[i] = True
            best = max(best, s)
    # The smallest angle among the band's free candidates, then its angle
    # ties: the most to the left of the goal direction wins.
    low = math.inf
    for i in range(m):
        if free[i]:
            x, y = pts[i, 0], pts[i, 1]
            if math.sqrt(x * x + y * y) >= best - SPEED_TIE_TOLERANCE:
                low = min(low, _angle_to(x, y, gx, gy))
    pick, pick_cross, pick_ang, pick_s = -1, -math.inf, math.inf, -math.inf
    for i in range(m):
        if not free[i]:
            continue
        x, y = pts[i, 0], pts[i, 1]
        s = math.sqrt(x * x + y * y)
        a = _angle_to(x, y, gx, gy)
        if s < best - SPEED_TIE_TOLERANCE or a > low + ANGLE_TIE_TOLERANCE:
            continue
        c = gx * y - gy * x
        if c > pick_cross or (c == pick_cross and (a < pick_ang or (a == pick_ang and s > pick_s))):
            pick, pick_cross, pick_ang, pick_s = i, c, a, s
    if pick < 0:
        return False, 0.0, 0.0
    return True, pts[pick, 0], pts[pick, 1]


@njit(cache=True)
def _free_intervals(lines, ranges, cd, horizon, margin, order):
    """(L, _MAX_PIECES, 2) pieces of each cone edge's lambda range inside RV
    that no other cone holds deeper than ``margin``, and (L,) their count.

    Where VO_j is convex (untruncated, or the half-plane of a robot inside)
    its depth along a line is the minimum of two affine functions (the
    signed distances to its edge lines), so the part deeper than the margin
    is one interval, cut from the range. A vertex outside every piece, and
    its nudged copies, is inside some VO_j: not free. Conservative where a
    line would need more than _MAX_PIECES pieces (it keeps the rest whole).
    ``order``: the cones in the order tried; one that cuts a line moves to
    the front."""
    nl, m = lines.shape[0], cd.shape[0]
    pieces = np.empty((nl, _MAX_PIECES, 2))
    count = np.zeros(nl, dtype=np.int64)
    tmp = np.empty((_MAX_PIECES + 1, 2))
    ext = margin
    for i in range(nl):
        if not ranges[i, 0] > 0.0:
            continue
        pieces[i, 0, 0], pieces[i, 0, 1] = ranges[i, 2] - ext, ranges[i, 3] + ext
        count[i] = 1
        px, py, dx, dy = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
        own = i // 2
        for k in range(m):
            j = order[k]
            if j == own:
                continue
            c = cd[j]
            if not (c[5] > 0.0 and c[6] > 0.0):
                continue
            inside = c[5] <= c[6]
            if not inside and math.isfinite(horizon):
                continue  # a truncated cone is not convex
            wx, wy = px - c[0], py - c[1]
            lo, hi = -math.inf, math.inf
            if inside:
                a_, b_ = wx * c[2] + wy * c[3], dx * c[2] + dy * c[3]
                lo, hi = _half_line(a_, b_, margin, lo, hi)
            else:
                # Edge directions of cone j are its two rows of ``lines``.
                ex, ey = lines[2 * j, 2], lines[2 * j, 3]
                fx, fy = lines[2 * j + 1, 2], lines[2 * j + 1, 3]
                lo, hi = _half_line(wx * ey - wy * ex, dx * ey - dy * ex, margin, lo, hi)
                lo, hi = _half_line(fx * wy - fy * wx, fx * dy - fy * dx, margin, lo, hi)
            n = count[i]
            if not (lo < hi and lo < pieces[i, n - 1, 1] and hi > pieces[i, 0, 0]):
                continue
            # Cut (lo, hi) out of the pieces of line i.
            out = 0
            for p in range(n):
                a0, a1 = pieces[i, p, 0], pieces[i, p, 1]
                if hi <= a0 or lo >= a1:
                    if out < _MAX_PIECES + 1:
                        tmp[out, 0], tmp[out, 1] = a0, a1
                    out += 1
                    continue
                if a0 < lo:
                    if out < _MAX_PIECES + 1:
                        tmp[out, 0], tmp[out, 1] = a0, lo
                    out += 1
                if hi < a1:
                    if out < _MAX_PIECES + 1:
                        tmp[out, 0], tmp[out, 1] = hi, a1
                    out += 1
            if out > _MAX_PIECES:
                continue
            for p in range(out):
                pieces[i, p, 0], pieces[i, p, 1] = tmp[p, 0], tmp[p, 1]
            count[i] = out
            if k > 0:  # a cone that cut this edge is likely to cut the next ones
                order[k], order[0] = order[0], j
            if out == 0:
                break
    return pieces, count


@njit(inline="always")
def _half_line(a, b, margin, lo, hi):
    """(lo, hi) intersected with {lambda : a + b lambda >= margin}."""
    if b > 0.0:
        return max(lo, (margin - a) / b), hi
    if b < 0.0:
        return lo, min(hi, (margin - a) / b)
    if a >= margin:
        return lo, hi
    return math.inf, -math.inf


@njit(inline="always")
def _along(line, x, y):
    """The parameter lambda of the point (x, y) of a line row."""
    return (x - line[0]) * line[2] + (y - line[1]) * line[3]


@njit(inline="always")
def _on_piece(pieces, count, i, lam):
    for p in range(count[i]):
        if pieces[i, p, 0] <= lam <= pieces[i, p, 1]:
            return True
    return False


@njit(cache=True)
def _pairwise_vertices(floor, lines, ranges, circles, cranges, rv, delta, cd, horizon, pieces, count):
    """Cone-cone vertices faster than ``floor`` inside RV, in this order
    (static rays with moving rays, moving ray pairs with distinct
    apexes, rays with circles, circle pairs), except crossings of cone edges
    off their free pieces (``_free_intervals``), which are not free. Returns
    (V, 8) vertex rows."""
    tol = 10.0 * delta
    nl = 0
    li = np.empty(lines.shape[0], dtype=np.int64)
    for i in range(lines.shape[0]):
        if ranges[i, 0] > 0.0 and ranges[i, 1] > floor + tol and count[i] > 0:
            li[nl] = i
            nl += 1
    ci = np.empty(circles.shape[0], dtype=np.int64)
    ncir = 0
    for i in range(circles.shape[0]):
        if cranges[i, 0] > 0.0 and cranges[i, 1] > floor + tol:
            ci[ncir] = i
            ncir += 1
    vb, nv = np.empty((64, 8)), 0
    zero = np.empty(nl, dtype=np.int64)
    other = np.empty(nl, dtype=np.int64)
    nz = no = 0
    for r in range(nl):
        i = li[r]
        if lines[i, 0] == 0.0 and lines[i, 1] == 0.0:
            zero[nz] = i
            nz += 1
        else:
            other[no] = i
            no += 1
    for a in range(nz + no):
        ia = zero[a] if a < nz else other[a - nz]
        for b in range(0 if a < nz else a - nz + 1, no):
            ib = other[b]
            if a >= nz and lines[ia, 0] == lines[ib, 0] and lines[ia, 1] == lines[ib, 1]:
                continue
            la, lb = lines[ia], lines[ib]
            den = la[2] * lb[3] - la[3] * lb[2]
            if not abs(den) > _PARALLEL:
                continue
            relx, rely = lb[0] - la[0], lb[1] - la[1]
            if not _on_piece(pieces, count, ia, (relx * lb[3] - rely * lb[2]) / den):
                continue
            if not _on_piece(pieces, count, ib, (relx * la[3] - rely * la[2]) / den):
                continue
            vb = _room(vb, nv, 1)
            nv = _line_line(vb, nv, la[0], la[1], la[2], la[3], la[4], lb[0], lb[1], lb[2], lb[3], lb[4], rv, tol,
                            False, floor)
    if ncir:
        for sign in (1.0, -1.0):
            for r in range(nl):
                la = lines[li[r]]
                for s in range(ncir):
                    c = circles[ci[s]]
                    vb = _room(vb, nv, 1)
                    nv = _line_circle(vb, nv, la[0], la[1], la[2], la[3], la[4], c[0], c[1], c[2], sign, rv, tol,
                                      floor)
        for sign in (1.0, -1.0):
            for a in range(ncir):
                for b in range(a + 1, ncir):
                    c1, c2 = circles[ci[a]], circles[ci[b]]
                    vb = _room(vb, nv, 1)
                    nv = _circle_circle(vb, nv, c1[0], c1[1], c1[2], c2[0], c2[1], c2[2], sign, rv, tol, floor, True)
    return vb[:nv].copy()


@njit(cache=True)
def _fresh(pts, gx, gy, known_empty):
    if known_empty < 0.0:
        return pts
    keep = np.empty(pts.shape[0], dtype=np.bool_)
    for i in range(pts.shape[0]):
        keep[i] = _angle_to(pts[i, 0], pts[i, 1], gx, gy) > known_empty - 1e-9
    return pts[keep]


@njit(cache=True)
def _rv_samples(rv, n_headings, n_speeds):
    """The polar grid of ``reachable_velocity_samples`` (Eq. 4); with RV
    empty, the single velocity closest to zero."""
    sx, sy = _stop_velocity(rv)
    if _rv_is_empty(rv):
        out = np.empty((1, 2))
        out[0, 0], out[0, 1] = sx, sy
        return out
    vcx, vcy, vmax, reach, tol = rv[1], rv[2], rv[0], rv[3], rv[4]
    if math.sqrt(vcx * vcx + vcy * vcy) <= vmax:
        qx, qy = vcx, vcy
    else:
        qx, qy = sx, sy
    out = np.empty((n_headings * n_speeds + 3, 2))
    out[0, 0], out[0, 1] = qx, qy
    n = 1
    for h in range(n_headings):
        theta = _TWO_PI * h / n_headings
        dx, dy = math.cos(theta), math.sin(theta)
        best = math.inf
        for k in range(2):
            cx, cy, radius = (0.0, 0.0, vmax) if k == 0 else (vcx, vcy, reach)
            relx, rely = qx - cx, qy - cy
            beta = dx * relx + dy * rely
            cr = dx * rely - dy * relx
            disc = radius * radius - cr * cr
            best = min(best, max(math.sqrt(max(disc, 0.0)) - beta, 0.0))
        best = max(best - tol, 0.0)
        for s in range(n_speeds):
            f = (s + 1) / n_speeds
            x, y = qx + (best * f) * dx, qy + (best * f) * dy
            if _in_rv(x, y, rv, 0.0):
                out[n, 0], out[n, 1] = x, y
                n += 1
    for x, y in ((vcx, vcy), (0.0, 0.0)):
        if _in_rv(x, y, rv, 0.0):
            out[n, 0], out[n, 1] = x, y
            n += 1
    return out[:n].copy()


@njit(cache=True)
def _fallback(rv, lens, cd_ttc, gx, gy, n_headings, n_speeds):
    """Max time to collision over RV samples and the lens candidates, ties
    (relative 1e-9) won by the speed towards the goal, then the earlier
    candidate; else stop. Returns (vx, vy, fallback code).

    A candidate's minimum over the cones is needed only while it can still
    reach the tie band of the best one: candidates go in decreasing order of
    an upper bound (their minimum over the biggest cones) and each stops
    once below the band; once the bound itself is below it, the rest are
    skipped."""
    samples = _rv_samples(rv, n_headings, n_speeds)
    cand = np.empty((samples.shape[0] + lens.shape[0], 2))
    n = 0
    for src in (samples, lens):
        for i in range(src.shape[0]):
            if _in_rv(src[i, 0], src[i, 1], rv, 0.0):
                cand[n, 0], cand[n, 1] = src[i, 0], src[i, 1]
                n += 1
    if n == 0:
        sx, sy = _stop_velocity(rv)
        return sx, sy, _STOP
    m = cd_ttc.shape[0]
    order = _argsort(-cd_ttc[:, 4], False)  # biggest cones (nearest obstacles) first
    head = min(m, 16)
    bound = np.empty(n)
    for i in range(n):
        t = math.inf
        for k in range(head):
            j = order[k]
            t = min(t, _entry_time(cand[i, 0] - cd_ttc[j, 0], cand[i, 1] - cd_ttc[j, 1], cd_ttc[j, 9],
                                   cd_ttc[j, 10], cd_ttc[j, 6], cd_ttc[j, 11]))
        if t != t:
            sx, sy = _stop_velocity(rv)
            return sx, sy, _STOP
        bound[i] = t
    ttc = np.full(n, -math.inf)  # -inf: below the tie band, not computed to the end
    best = -math.inf
    for i in _argsort(-bound, True):
        band = best if math.isinf(best) else best * (1.0 - 1e-9)
        if bound[i] < band:
            break
        x, y = cand[i, 0], cand[i, 1]
        t = math.inf
        for k in range(m):
            j = order[k]
            tj = _entry_time(x - cd_ttc[j, 0], y - cd_ttc[j, 1], cd_ttc[j, 9], cd_ttc[j, 10], cd_ttc[j, 6],
                             cd_ttc[j, 11])
            if tj != tj:
                sx, sy = _stop_velocity(rv)
                return sx, sy, _STOP
            if tj < t:
                t = tj
                if t < band:
                    break
        if t >= band:
            ttc[i] = t
            best = max(best, t)
    band = best if math.isinf(best) else best * (1.0 - 1e-9)
    pick, score = -1, -math.inf
    for i in range(n):
        tied = ttc[i] == best if math.isinf(best) else ttc[i] >= band
        if tied:
            s = cand[i, 0] * gx + cand[i, 1] * gy
            if pick < 0 or s > score:
                pick, score = i, s
    return cand[pick, 0], cand[pick, 1], _MAX_TTC


@njit(cache=True)
def _fastest_in_wedge(alpha, known_empty, gx, gy, rv, delta, tol, fixed, lines, ranges, circles, cranges,
                      cd, order, horizon, pieces, count, memo_floor, memo):
    """MV in the wedge of half-angle ``alpha`` around the goal direction:
    the fastest free candidate, cheap ones first, then the cone-cone
    vertices faster than it. ``known_empty``: a half-angle whose wedge held
    nothing free (its candidates are skipped), or -1. ``memo_floor``/``memo``: the
    pairwise vertices of this decision and the floor they were formed for.
    Returns (found, x, y, memo_floor, memo)."""
    wedge = _wedge_candidates(alpha, gx, gy, lines, circles, rv, delta, tol, pieces, count)
    cheap = np.empty((fixed.shape[0] + wedge.shape[0], 2))
    _copy_rows(cheap, 0, fixed, 0, fixed.shape[0])
    _copy_rows(cheap, fixed.shape[0], wedge, 0, wedge.shape[0])
    cheap = _fresh(cheap, gx, gy, known_empty)
    found, bx, by = _select_fastest(cheap, gx, gy, alpha, rv, cd, order, horizon)
    floor = math.sqrt(bx * bx + by * by) if found else -math.inf
    if memo_floor != memo_floor or memo_floor > floor:
        memo = _pairwise_vertices(floor, lines, ranges, circles, cranges, rv, delta, cd, horizon, pieces, count)
        memo_floor = floor
    vb = np.empty((memo.shape[0], 8))
    nv = 0
    for i in range(memo.shape[0]):
        x, y = memo[i, 0], memo[i, 1]
        if math.sqrt(x * x + y * y) > floor and _angle_to(x, y, gx, gy) <= alpha + 1e-6:
            _copy_rows(vb, nv, memo, i, 1)
            nv += 1
    if nv == 0:
        return found, bx, by, memo_floor, memo
    pairs = _fresh(_nudged(vb, nv, delta, False), gx, gy, known_empty)
    if pairs.shape[0] == 0:
        return found, bx, by, memo_floor, memo
    if found:
        both = np.empty((pairs.shape[0] + 1, 2))
        both[0, 0], both[0, 1] = bx, by
        _copy_rows(both, 1, pairs, 0, pairs.shape[0])
        pairs = both
    found, bx, by = _select_fastest(pairs, gx, gy, alpha, rv, cd, order, horizon)
    return found, bx, by, memo_floor, memo


@njit(inline="always")
def _accepted(ok, x, y, accept_stop):
    """A wedge's answer counts: found, and not a stop unless stops are accepted."""
    return ok and (accept_stop or math.sqrt(x * x + y * y) > SPEED_TIE_TOLERANCE)


@njit(cache=True)
def _setup(p, g, vc, max_speed, max_accel, dt, robot_radius, centers, radii, velocities, horizon, margin):
    """What MV and TG start from: RV, the goal direction (v_current's at the
    goal, or +x), the cones that can meet RV's bounding disc (for membership,
    with the horizon; and for collision times, without it), and whether one
    cone holds the whole disc. Returns (rv, gx, gy, cd, cd_ttc, blocked)."""
    px, py, gx_, gy_, vcx, vcy = p[0], p[1], g[0], g[1], vc[0], vc[1]
    rv = _make_rv(vcx, vcy, max_speed, max_accel * dt)
    gx, gy = 1.0, 0.0
    for k in range(2):
        dx, dy = (gx_ - px, gy_ - py) if k == 0 else (vcx, vcy)
        n = math.hypot(dx, dy)
        if n > 0.0 and math.isfinite(n):
            gx, gy = dx / n, dy / n
            break
    if rv[3] <= rv[0]:
        bcx, bcy, brad = rv[1], rv[2], rv[3]
    else:
        bcx, bcy, brad = 0.0, 0.0, rv[0]
    # One pass over the obstacles: only the cones that can meet RV are kept
    # (for membership; without the horizon, for collision times), so nothing
    # of size N is allocated.
    finite = math.isfinite(horizon)
    row = np.empty(12)
    cd, cd_ttc = np.empty((16, 12)), np.empty((16, 12))
    m = mt = 0
    blocked = False
    # (an empty RV keeps nothing; the loop's bound says so rather than an if
    # around the loop, which numba compiles into a slower loop)
    for i in range(centers.shape[0] if not _rv_is_empty(rv) else 0):
        if _misses_disc(px, py, robot_radius, centers[i, 0], centers[i, 1], radii[i], velocities[i, 0],
                        velocities[i, 1], margin, bcx, bcy, brad):
            continue  # neither kept nor able to hold the whole disc
        _cone_row(row, px, py, robot_radius, centers[i, 0], centers[i, 1], radii[i], velocities[i, 0],
                  velocities[i, 1], margin)
        blocked = blocked or _disc_inside_cone(row, bcx, bcy, brad, 1e-9 * rv[5], horizon)
        if not _cone_meets_disc(row, bcx, bcy, brad, horizon, False):
            continue
        cd_ttc = _room(cd_ttc, mt, 1)
        _copy_row(cd_ttc, mt, row)
        mt += 1
        # The horizon can only drop cones (and does nothing when infinite).
        if not finite or _cone_meets_disc(row, bcx, bcy, brad, horizon, True):
            cd = _room(cd, m, 1)
            _copy_row(cd, m, row)
            m += 1
    return rv, gx, gy, cd[:m], cd_ttc[:mt], blocked


@njit(cache=True)
def _wedge_geometry(rv, gx, gy, cd, horizon, lens, delta, tol):
    """What every wedge search of one decision shares: the cones' boundary
    curves and their ranges in RV, the order the cones are tried in, the
    free pieces of the cone edges, and the wedge-independent candidates.
    Returns (lines, ranges, circles, cranges, order, pieces, count, fixed)."""
    lines, circles = _curves(cd, horizon)
    ranges = _line_ranges(lines, rv, tol)
    cranges = _circle_ranges(circles, rv, tol)
    order = _argsort(-cd[:, 4], False)  # biggest cones first: they hold the most
    # Deeper than the nudge, the slack of the RV test and rounding.
    pieces, count = _free_intervals(lines, ranges, cd, horizon, 1e-9 * rv[5] + 2.0 * delta + tol, order.copy())
    fixed = _fixed_candidates(cd, lines, circles, rv, gx, gy, delta, tol, lens, pieces, count)
    return lines, ranges, circles, cranges, order, pieces, count, fixed


@njit(cache=True)
def _max_velocity(p, g, vc, max_speed, max_accel, dt, robot_radius, centers, radii, velocities, horizon, margin,
                  half_angle, widen_step, accept_stop, n_headings, n_speeds):
    """The whole MV decision; returns (vx, vy, fallback code, half-angle used)."""
    rv, gx, gy, cd, cd_ttc, blocked = _setup(p, g, vc, max_speed, max_accel, dt, robot_radius, centers, radii,
                                             velocities, horizon, margin)
    alpha = min(half_angle, _PI)
    if _rv_is_empty(rv):
        sx, sy = _stop_velocity(rv)
        return sx, sy, _STOP, _PI
    delta = _NUDGE * rv[5]
    tol = 10.0 * delta
    lens = _lens_candidates(rv, gx, gy, delta, tol)
    if blocked:
        vx, vy, code = _fallback(rv, lens, cd_ttc, gx, gy, n_headings, n_speeds)
        return vx, vy, code, _PI
    lines, ranges, circles, cranges, order, pieces, count, fixed = _wedge_geometry(rv, gx, gy, cd, horizon, lens,
                                                                                  delta, tol)
    memo_floor, memo = math.nan, np.empty((0, 8))
    ok, bx, by, memo_floor, memo = _fastest_in_wedge(
        alpha, -1.0, gx, gy, rv, delta, tol, fixed, lines, ranges, circles, cranges, cd, order, horizon,
        pieces, count, memo_floor, memo)
    if _accepted(ok, bx, by, accept_stop):
        return bx, by, _NONE, alpha
    empty = alpha if not ok else -1.0
    if alpha < _PI:
        wok, wx, wy, memo_floor, memo = _fastest_in_wedge(
            _PI, empty, gx, gy, rv, delta, tol, fixed, lines, ranges, circles, cranges, cd, order, horizon,
            pieces, count, memo_floor, memo)
    else:
        wok, wx, wy = ok, bx, by
    if not wok:
        vx, vy, code = _fallback(rv, lens, cd_ttc, gx, gy, n_headings, n_speeds)
        return vx, vy, code, _PI
    if not _accepted(wok, wx, wy, accept_stop):
        return wx, wy, _WIDENED, _PI
    widened = alpha + widen_step
    while widened < _PI:
        ok, bx, by, memo_floor, memo = _fastest_in_wedge(
            widened, empty, gx, gy, rv, delta, tol, fixed, lines, ranges, circles, cranges, cd, order, horizon,
            pieces, count, memo_floor, memo)
        if _accepted(ok, bx, by, accept_stop):
            return bx, by, _WIDENED, widened
        if not ok:
            empty = widened
        widened += widen_step
    return wx, wy, _WIDENED, _PI


# --------------------------------------------------------------------------
# Section 2.3.1 TG
# --------------------------------------------------------------------------


@njit(cache=True)
def _fastest_on_ray(gx, gy, rv, cd, horizon):
    """TG's ray scan (section 2.3.1): the largest admissible speed s
    with s * (gx, gy) in RV and outside every VO_i of ``cd``. Returns
    (found, s).

    Each cone removes the open s-intervals between consecutive crossings of
    the line with its two edges and its truncation circle in which a
    midpoint is inside it (``_excluded_speeds``); the admissible maximum is
    the top of RV's interval or the lower end of the merged interval covering
    it. The top four analytic answers are checked with nudged copies by the
    membership test, so the answer is never in the union."""
    vmax, vcx, vcy, reach, tol, scale = rv[0], rv[1], rv[2], rv[3], rv[4], rv[5]
    along = gx * vcx + gy * vcy
    cr = gx * vcy - gy * vcx
    disc = reach * reach - cr * cr
    if disc < -(tol * tol):
        return False, 0.0
    root = math.sqrt(max(disc, 0.0))
    s_lo, s_hi = max(0.0, along - root), min(vmax, along + root)
    if s_lo > s_hi + tol:
        return False, 0.0
    s_hi = max(s_hi, s_lo)
    m = cd.shape[0]
    lo, hi = np.empty(5 * m), np.empty(5 * m)
    n = 0
    bp = np.empty(4)
    for i in range(m):
        ux, uy, rad = cd[i, 0], cd[i, 1], cd[i, 6]
        for e in range(2):  # the edge lines: apex + t * direction
            dx, dy = _edge_direction(cd, i, e)
            den = gx * dy - gy * dx
            bp[e] = (ux * dy - uy * dx) / den if abs(den) > _PARALLEL else math.inf
        bp[2] = bp[3] = math.inf
        truncated, ccx, ccy, cr_ = _truncation_circle(cd, i, horizon)
        if truncated:  # the circle of velocities arriving at the horizon
            beta = ccx * gx + ccy * gy
            cross = gx * ccy - gy * ccx
            cdisc = cr_ * cr_ - cross * cross
            if cdisc >= 0.0:
                croot = math.sqrt(max(cdisc, 0.0))
                bp[2], bp[3] = beta - croot, beta + croot
        _sort4(bp)
        for j in range(5):
            a = -math.inf if j == 0 else bp[j - 1]
            b = math.inf if j == 4 else bp[j]
            if not (a < b and a < math.inf):
                continue
            if math.isfinite(a) and math.isfinite(b):
                mid = 0.5 * (a + b)
            elif math.isfinite(b):
                mid = b - (1.0 + abs(b))
            elif math.isfinite(a):
                mid = a + (1.0 + abs(a))
            else:
                mid = 0.0
            if _hit(mid * gx - ux, mid * gy - uy, cd[i, 9], cd[i, 10], rad, cd[i, 11], horizon):
                lo[n], hi[n] = a, b
                n += 1
    # The merged intervals that meet RV's interval of s.
    keep = np.empty(n, dtype=np.int64)
    k = 0
    for i in range(n):
        if hi[i] > s_lo and lo[i] < s_hi:
            keep[k] = i
            k += 1
    keep = keep[:k]
    keep = keep[_argsort(lo[keep], True)]
    comp_lo, comp_hi = np.empty(k), np.empty(k)
    nc = 0
    top = -math.inf
    for i in keep:
        if nc == 0 or lo[i] > top:  # touching intervals merge: the point between them is dropped
            comp_lo[nc], comp_hi[nc] = lo[i], hi[i]
            nc += 1
        else:
            comp_hi[nc - 1] = max(comp_hi[nc - 1], hi[i])
        top = max(top, hi[i])
    analytic = np.empty(2 + 2 * nc)
    na = 0
    for j in range(2 + 2 * nc):
        a = s_hi if j == 0 else s_lo if j == 1 else comp_lo[j - 2] if j < 2 + nc else comp_hi[j - 2 - nc]
        if not (s_lo <= a <= s_hi):
            continue
        covered = False
        for c in range(nc):
            if comp_lo[c] < a < comp_hi[c]:
                covered = True
                break
        if not covered:
            analytic[na] = a
            na += 1
    if na == 0:
        return False, 0.0
    analytic = _top_distinct(analytic[:na], 4)
    delta = _NUDGE * scale
    order = _argsort(-cd[:, 4], False)
    found, best = False, -math.inf
    for a in analytic:
        for f in (0.0, -1.0, 1.0, -8.0, 8.0):
            sv = min(max(a + f * delta, s_lo), s_hi)
            if sv > best and _in_rv(sv * gx, sv * gy, rv, 0.0) and _is_free(sv * gx, sv * gy, cd, order, horizon):
                found, best = True, sv
    return found, best


@njit(cache=True)
def _to_goal(p, g, vc, max_speed, max_accel, dt, robot_radius, centers, radii, velocities, horizon, margin,
             n_headings, n_speeds):
    """The whole TG decision; returns (vx, vy, fallback code, half-angle
    used): the fastest admissible velocity on the ray to the goal, else the
    max-time-to-collision velocity among RV samples, the lens candidates and
    the fastest RAV velocity of the whole RV, else stop."""
    rv, gx, gy, cd, cd_ttc, blocked = _setup(p, g, vc, max_speed, max_accel, dt, robot_radius, centers, radii,
                                             velocities, horizon, margin)
    if _rv_is_empty(rv):
        sx, sy = _stop_velocity(rv)
        return sx, sy, _STOP, _PI
    found, sv = _fastest_on_ray(gx, gy, rv, cd, horizon)
    if found:
        return sv * gx, sv * gy, _NONE, 0.0
    delta = _NUDGE * rv[5]
    tol = 10.0 * delta
    lens = _lens_candidates(rv, gx, gy, delta, tol)
    if not blocked:
        lines, ranges, circles, cranges, order, pieces, count, fixed = _wedge_geometry(rv, gx, gy, cd, horizon,
                                                                                      lens, delta, tol)
        ok, bx, by, _, _ = _fastest_in_wedge(
            _PI, -1.0, gx, gy, rv, delta, tol, fixed, lines, ranges, circles, cranges, cd, order, horizon,
            pieces, count, math.nan, np.empty((0, 8)))
        if ok:  # one more candidate of the fallback, after the samples and the lens ones
            more = np.empty((lens.shape[0] + 1, 2))
            _copy_rows(more, 0, lens, 0, lens.shape[0])
            more[lens.shape[0], 0], more[lens.shape[0], 1] = bx, by
            lens = more
    vx, vy, code = _fallback(rv, lens, cd_ttc, gx, gy, n_headings, n_speeds)
    return vx, vy, code, _PI


# --------------------------------------------------------------------------
# Whole-union tests used by IAPF-MVVO's switching rules
# --------------------------------------------------------------------------


@njit(cache=True)
def _approach(vx, vy, px, py, robot_radius, cx, cy, radius, ux, uy, margin):
    """(hit, rx, ry, R): whether the relative motion of (vx, vy) against one
    obstacle ever enters its inflated disc, b = x0 . w < 0 and the
    discriminant a R^2 - (x0 x w)^2 > 0 of ``_entry_time`` (which also holds
    when already inside and moving deeper), without the distance |c - p|,
    which only a hit needs."""
    rx, ry = cx - px, cy - py
    wx, wy = vx - ux, vy - uy
    inflated = radius + robot_radius + margin
    if not -rx * wx - ry * wy < 0.0:
        return False, rx, ry, inflated
    cr = -rx * wy + ry * wx
    if (wx * wx + wy * wy) * (inflated * inflated) - cr * cr > 0.0:
        return True, rx, ry, inflated
    # Touching and moving deeper with the discriminant rounded to 0: still a
    # hit (gap <= 0), decided on its exact gap.
    if rx * rx + ry * ry <= inflated * inflated * (1.0 + 1e-9):
        d = math.hypot(rx, ry)
        return (d - inflated) * (d + inflated) <= 0.0, rx, ry, inflated
    return False, rx, ry, inflated


@njit(cache=True)
def _min_collision_time(vx, vy, px, py, robot_radius, centers, radii, velocities, margin):
    """Earliest entry of the constant velocity (vx, vy) into any inflated disc,
    the horizon ignored; only the
    obstacles it hits (``_approach``) get a distance and an entry time."""
    best = math.inf
    for i in range(centers.shape[0]):
        hit, rx, ry, inflated = _approach(vx, vy, px, py, robot_radius, centers[i, 0], centers[i, 1], radii[i],
                                          velocities[i, 0], velocities[i, 1], margin)
        if hit:
            d = math.hypot(rx, ry)
            t = _entry_time(vx - velocities[i, 0], vy - velocities[i, 1], -rx, -ry, inflated,
                            (d - inflated) * (d + inflated))
            best = min(best, t)
    return best


@njit(cache=True)
def _in_union(vx, vy, px, py, robot_radius, centers, radii, velocities, margin, horizon):
    """(vx, vy) in some VO_i (Eq. 3): a hit
    (``_approach``), entered before the horizon."""
    for i in range(centers.shape[0]):
        hit, rx, ry, inflated = _approach(vx, vy, px, py, robot_radius, centers[i, 0], centers[i, 1], radii[i],
                                          velocities[i, 0], velocities[i, 1], margin)
        if not hit:
            continue
        if math.isinf(horizon):
            return True
        d = math.hypot(rx, ry)
        if _entry_time(vx - velocities[i, 0], vy - velocities[i, 1], -rx, -ry, inflated,
                       (d - inflated) * (d + inflated)) < horizon:
            return True
    return False


# --------------------------------------------------------------------------
# Goal-aware truncation: the robot stops at the goal (IAPF-MVVO+)
# --------------------------------------------------------------------------


@njit(inline="always")
def _put_roots(out, n, a, b, c):
    """The real roots of a x^2 + 2 b x + c = 0 appended to ``out`` from
    index n (a linear equation when a = 0); returns the new count."""
    if a == 0.0:
        if b != 0.0:
            out[n] = -c / (2.0 * b)
            n += 1
        return n
    disc = b * b - a * c
    if disc < 0.0:
        return n
    root = math.sqrt(disc)
    q = -(b + math.copysign(root, b))  # the root pair without cancellation
    if q != 0.0:
        out[n], out[n + 1] = q / a, c / q
        return n + 2
    out[n] = 0.0
    return n + 1


@njit(cache=True)
def _fastest_to_goal(p, g, vc, max_speed, max_accel, dt, robot_radius, centers, radii, velocities, margin,
                     tolerance, horizon):
    """The largest speed s with s * ghat in RV (Eq. 4) such that holding it
    enters no inflated disc before the robot is within ``tolerance`` of the
    goal (at t = D / s, D = |g - p| - tolerance), nor before ``horizon``.
    Returns (found, s).

    Obstacle i blocks the open set of s in which the relative motion enters
    its disc before min(horizon, D / s). The largest admissible s is the top
    of RV's interval of s or a boundary of one of those sets, where the
    closest approach over [0, min(horizon, D / s)] is exactly R_i: a tangency
    (the ray crosses an edge of VO_i), an arrival on the circle at the
    arrival point, p + D ghat - c_i - (D / s) u_i of length R_i (a quadratic
    in 1 / s), or an arrival on the truncation circle. Every candidate, and
    copies nudged towards smaller s, is checked by the exact test
    (``_in_union`` with the horizon min(H, D / s)), fastest first."""
    gx, gy = g[0] - p[0], g[1] - p[1]
    dist = math.hypot(gx, gy)
    rv = _make_rv(vc[0], vc[1], max_speed, max_accel * dt)
    if _rv_is_empty(rv) or not dist > 0.0:
        return False, 0.0
    gx, gy = gx / dist, gy / dist
    along = gx * vc[0] + gy * vc[1]
    cr = gx * vc[1] - gy * vc[0]
    reach = rv[3]
    disc = reach * reach - cr * cr
    if disc < -(rv[4] * rv[4]):
        return False, 0.0
    root = math.sqrt(max(disc, 0.0))
    s_lo, s_hi = max(0.0, along - root), min(max_speed, along + root)
    if s_lo > s_hi + rv[4]:
        return False, 0.0
    s_hi = max(s_hi, s_lo)
    travel = max(dist - tolerance, 0.0)
    n_obs = centers.shape[0]
    cand = np.empty(2 + 6 * n_obs)
    cand[0], cand[1] = s_hi, s_lo
    n = 2
    for i in range(n_obs):
        inflated = radii[i] + robot_radius + margin
        x0x, x0y = p[0] - centers[i, 0], p[1] - centers[i, 1]
        ux, uy = velocities[i, 0], velocities[i, 1]
        r2, uw, ww = inflated * inflated, gx * ux + gy * uy, ux * ux + uy * uy
        alpha, beta = x0x * gy - x0y * gx, x0x * uy - x0y * ux
        # tangency: (x0 x (s ghat - u))^2 = R^2 |s ghat - u|^2
        n = _put_roots(cand, n, alpha * alpha - r2, r2 * uw - alpha * beta, beta * beta - r2 * ww)
        # arrival on the circle: |A - q D u|^2 = R^2, A = x0 + D ghat, q = 1 / s
        ax, ay = x0x + travel * gx, x0y + travel * gy
        m = _put_roots(cand, n, travel * travel * ww, -travel * (ax * ux + ay * uy), ax * ax + ay * ay - r2)
        for k in range(n, m):
            cand[k] = 1.0 / cand[k] if cand[k] > 0.0 else -1.0
        n = m
        if math.isfinite(horizon):  # on the truncation circle: |x0 + H (s ghat - u)|^2 = R^2
            hx, hy = x0x - horizon * ux, x0y - horizon * uy
            n = _put_roots(cand, n, horizon * horizon, horizon * (gx * hx + gy * hy), hx * hx + hy * hy - r2)
    cand = cand[:n]
    order = _argsort(-cand, False)
    delta = _NUDGE * rv[5]
    for k in order:
        a = cand[k]
        if not (s_lo - delta <= a <= s_hi + delta):
            continue
        for f in (0.0, -1.0, -8.0):
            s = min(max(a + f * delta, s_lo), s_hi)
            until = horizon if not s > 0.0 else min(horizon, travel / s)
            if not _in_union(s * gx, s * gy, p[0], p[1], robot_radius, centers, radii, velocities, margin, until):
                return True, s
    return False, 0.0


# --------------------------------------------------------------------------
# Python entry points
# --------------------------------------------------------------------------


def _obstacles(centers, radii, velocities) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """float arrays (N, 2), (N,), (N, 2); the observation's own when they are
    (no copy), checked to agree in N."""
    if _PENDING:
        _compile_typed()
    c, r, u = np.asarray(centers, dtype=float), np.asarray(radii, dtype=float), np.asarray(velocities, dtype=float)
    if c.ndim != 2 or u.ndim != 2 or r.ndim != 1:
        c, r, u = c.reshape(-1, 2), r.reshape(-1), u.reshape(-1, 2)
    if not (c.shape[0] == r.shape[0] == u.shape[0]) or c.shape[1] != 2 or u.shape[1] != 2:
        raise ValueError(f"centers {c.shape}, radii {r.shape}, velocities {u.shape} disagree")
    # One compiled specialisation: C-contiguous float64 (a copy only if not).
    if not (c.flags.c_contiguous and r.flags.c_contiguous and u.flags.c_contiguous):
        c, r, u = np.ascontiguousarray(c), np.ascontiguousarray(r), np.ascontiguousarray(u)
    return c, r, u


def _vec(x) -> np.ndarray:
    if _PENDING:
        _compile_typed()
    a = np.asarray(x, dtype=float)
    if a.shape != (2,):
        raise ValueError(f"expected a 2-vector, got shape {a.shape}")
    return a if a.flags.c_contiguous else np.ascontiguousarray(a)


def max_velocity(
    position, goal, v_current, max_speed: float, max_accel: float, dt: float, robot_radius: float,
    centers, radii, velocities, *, horizon: float, margin: float, half_angle: float, widen_step: float,
    accept_stop: bool, n_headings: int, n_speeds: int,
) -> tuple[np.ndarray, str, float]:
    """MV (section 2.3.2): the fastest velocity of RAV (Eq. 4) within
    ``half_angle`` [rad] of the goal direction, ties to the smaller angle to
    the goal, then to the left; the fallbacks of the module docstring.

    position, goal, v_current (2,) [m], [m], [m/s]; max_speed [m/s];
    max_accel [m/s^2]; dt [s]; robot_radius [m]; centers (N, 2) [m], radii
    (N,) [m], velocities (N, 2) [m/s] of the obstacles; horizon [s] > 0 of
    the cones (inf: untruncated); margin [m] added to every inflated radius;
    widen_step [rad] per widening of an empty wedge; accept_stop: whether
    the zero velocity answers a wedge; n_headings, n_speeds: the RV samples
    of the max-time-to-collision fallback. Returns (velocity (2,) [m/s],
    fallback, half-angle used [rad]). Inputs are trusted to be finite (the
    simulator's observation); their shapes are checked."""
    if not (half_angle >= 0.0 and widen_step > 0.0 and horizon > 0.0 and n_headings >= 1 and n_speeds >= 1):
        raise ValueError(
            f"need half_angle >= 0, widen_step > 0, horizon > 0, n_headings and n_speeds >= 1; got {half_angle!r}, "
            f"{widen_step!r}, {horizon!r}, {n_headings!r}, {n_speeds!r}"
        )
    c, r, u = _obstacles(centers, radii, velocities)
    vx, vy, code, used = _max_velocity(
        _vec(position), _vec(goal), _vec(v_current), float(max_speed), float(max_accel), float(dt),
        float(robot_radius), c, r, u, float(horizon), float(margin), float(half_angle), float(widen_step),
        bool(accept_stop), int(n_headings), int(n_speeds),
    )
    return np.array([vx, vy]), FALLBACKS[code], used


def to_goal(
    position, goal, v_current, max_speed: float, max_accel: float, dt: float, robot_radius: float,
    centers, radii, velocities, *, horizon: float, margin: float, n_headings: int, n_speeds: int,
) -> tuple[np.ndarray, str, float]:
    """TG (section 2.3.1): the fastest velocity of RAV (Eq. 4) on the ray
    from 0 towards the goal; else the max-time-to-collision fallback, whose
    candidates include MV's optimum over the whole RV. Arguments and result
    as ``max_velocity``."""
    if not (horizon > 0.0 and n_headings >= 1 and n_speeds >= 1):
        raise ValueError(f"need horizon > 0, n_headings and n_speeds >= 1; got {horizon!r}, {n_headings!r}, "
                         f"{n_speeds!r}")
    c, r, u = _obstacles(centers, radii, velocities)
    vx, vy, code, used = _to_goal(
        _vec(position), _vec(goal), _vec(v_current), float(max_speed), float(max_accel), float(dt),
        float(robot_radius), c, r, u, float(horizon), float(margin), int(n_headings), int(n_speeds),
    )
    return np.array([vx, vy]), FALLBACKS[code], used


def time_to_collision(v, position, robot_radius: float, centers, radii, velocities, margin: float) -> float:
    """Earliest time [s] holding velocity ``v`` (2,) enters an inflated disc;
    inf if never (grazing does not count), 0 if already inside a disc and
    moving deeper. The horizon does not cut it."""
    c, r, u = _obstacles(centers, radii, velocities)
    v, p = _vec(v), _vec(position)
    return _min_collision_time(v[0], v[1], p[0], p[1], float(robot_radius), c, r, u, float(margin))


def in_union(v, position, robot_radius: float, centers, radii, velocities, margin: float, horizon: float) -> bool:
    """Velocity ``v`` (2,) lies in the dangerous region (Eq. 3)."""
    c, r, u = _obstacles(centers, radii, velocities)
    v, p = _vec(v), _vec(position)
    return _in_union(v[0], v[1], p[0], p[1], float(robot_radius), c, r, u, float(margin), float(horizon))


def fastest_to_goal(position, goal, v_current, max_speed: float, max_accel: float, dt: float,
                    robot_radius: float, centers, radii, velocities, *, margin: float, tolerance: float,
                    horizon: float = math.inf) -> float | None:
    """The goal-aware ray of IAPF-MVVO+: the largest speed [m/s] s on the
    ray to the goal, s * ghat in RV (Eq. 4), whose constant motion enters no
    inflated disc before the robot is within ``tolerance`` [m] of the goal,
    where the episode ends and the robot stops, nor before ``horizon`` [s].
    Each VO_i is thus cut where a collision could only come after the robot
    has reached the goal: obstacles beyond the goal no longer block the
    straight way to it. None if no such speed (or RV is empty). Arguments
    as ``to_goal``."""
    if not (tolerance >= 0.0 and horizon > 0.0):
        raise ValueError(f"need tolerance >= 0 and horizon > 0; got {tolerance!r}, {horizon!r}")
    c, r, u = _obstacles(centers, radii, velocities)
    found, s = _fastest_to_goal(_vec(position), _vec(goal), _vec(v_current), float(max_speed), float(max_accel),
                                float(dt), float(robot_radius), c, r, u, float(margin), float(tolerance),
                                float(horizon))
    return s if found else None


def reach_times(position, max_speed: float, robot_radius: float, centers, radii, velocities,
                margin: float) -> np.ndarray:
    """The earliest time [s] at which any constant velocity |v| <= max_speed
    [m/s] can enter each inflated disc: the first t >= 0 with
    |c_i + u_i t - p| <= R_i + max_speed t (0 when already touching, inf
    when never). VO_i truncated at a horizon H misses the disc |v| <=
    max_speed exactly when this is >= H. Returns (N,)."""
    c, r, u = _obstacles(centers, radii, velocities)
    p = _vec(position)
    ax, ay = c[:, 0] - p[0], c[:, 1] - p[1]
    big = r + float(robot_radius) + float(margin)
    v = float(max_speed)
    # (|u|^2 - v^2) t^2 + 2 (a.u - R v) t + |a|^2 - R^2 <= 0: its first root,
    # written C / (-B + sqrt(B^2 - A C)), which needs no case for A's sign
    a_ = u[:, 0] ** 2 + u[:, 1] ** 2 - v * v
    b_ = ax * u[:, 0] + ay * u[:, 1] - big * v
    c_ = ax * ax + ay * ay - big * big
    disc = b_ * b_ - a_ * c_
    with np.errstate(invalid="ignore", divide="ignore"):
        den = -b_ + np.sqrt(np.maximum(disc, 0.0))
        t = np.where((disc >= 0.0) & (den > 0.0), c_ / den, np.inf)
    return np.where(c_ <= 0.0, 0.0, t)


def entry_times(a, b, cross, gap, radius) -> np.ndarray:
    """Earliest time [s] of entry into each disc of each candidate: a = |w|^2,
    b = x0 . w and cross = x0 x w (K, N) of the relative motion x0 + t w,
    gap = |x0|^2 - R^2 and radius R (N,) [m]. Returns (K, N): 0 when already
    inside and moving deeper, inf when never (grazing does not count). The
    collision time of every other entry point, for callers that have the
    products already (research.planners.baselines.dwa's rollouts)."""
    a, b, cross = (np.ascontiguousarray(x, dtype=float) for x in (a, b, cross))
    gap, radius = np.ascontiguousarray(gap, dtype=float), np.ascontiguousarray(radius, dtype=float)
    if a.ndim != 2 or b.shape != a.shape or cross.shape != a.shape or gap.shape != (a.shape[1],) or \
            radius.shape != gap.shape:
        raise ValueError(f"a, b, cross {a.shape}, {b.shape}, {cross.shape}; gap {gap.shape}, radius "
                         f"{radius.shape} disagree")
    return _entry_times(a, b, cross, gap, radius)


def reachable_velocity_samples(v_current, max_speed: float, max_accel: float, dt: float, *, n_headings: int,
                               n_speeds: int) -> np.ndarray:
    """A polar grid of velocities covering RV (Eq. 4), for drawing, for the
    max-time-to-collision fallback and for DWA's window.

    RV is convex, so it is star-shaped from any of its points. The grid is
    centred on q0 = v_current (or, if v_current is faster than max_speed, on
    the RV point closest to zero): ``n_headings`` equally spaced headings, and
    on each ``n_speeds`` equally spaced points from q0 out to the RV boundary
    in that heading, pulled in by the rounding allowance. q0 first, then the
    grid, then v_current and the zero velocity, each when in RV. If RV is
    empty the single sample is the velocity reachable in one step closest to
    zero. v_current (2,) [m/s]; max_speed [m/s]; max_accel [m/s^2]; dt [s].
    Returns (K, 2) [m/s], K <= n_headings * n_speeds + 3."""
    if not (n_headings >= 1 and n_speeds >= 1):
        raise ValueError(f"n_headings and n_speeds must be >= 1, got {n_headings!r}, {n_speeds!r}")
    v = _vec(v_current)
    return _reachable_samples(v[0], v[1], float(max_speed), float(max_accel) * float(dt), int(n_headings),
                              int(n_speeds))


@njit(cache=True)
def _reachable_samples(vcx, vcy, vmax, reach, n_headings, n_speeds):
    # compiled once into the cache: ``_make_rv`` is inlined, never compiled alone
    return _rv_samples(_make_rv(vcx, vcy, vmax, reach), n_headings, n_speeds)


# --------------------------------------------------------------------------
# The velocity-space picture of the log
# --------------------------------------------------------------------------


@njit(cache=True)
def _cone_edges(px, py, robot_radius, centers, radii, velocities, margin):
    """(apex, left edge, right edge) (N, 2) each of every VO_i (Eq. 1-2) and
    the (N, 12) cone rows."""
    n = centers.shape[0]
    apex, left, right = np.empty((n, 2)), np.empty((n, 2)), np.empty((n, 2))
    cones = np.empty((n, 12))
    for i in range(n):
        c = cones[i]
        _cone_row(c, px, py, robot_radius, centers[i, 0], centers[i, 1], radii[i], velocities[i, 0],
                  velocities[i, 1], margin)
        apex[i, 0], apex[i, 1] = c[0], c[1]
        left[i, 0], left[i, 1] = _rotate(c[2], c[3], c[4])
        right[i, 0], right[i, 1] = _rotate(c[2], c[3], -c[4])
    return apex, left, right, cones


@njit(cache=True)
def _picture(px, py, vcx, vcy, max_speed, max_accel, dt, robot_radius, centers, radii, velocities, horizon,
             margin, n_headings, n_speeds):
    apex, left, right, cones = _cone_edges(px, py, robot_radius, centers, radii, velocities, margin)
    samples = _rv_samples(_make_rv(vcx, vcy, max_speed, max_accel * dt), n_headings, n_speeds)
    keep = np.ones(samples.shape[0], dtype=np.bool_)
    order = _argsort(-cones[:, 4], False) if centers.shape[0] else np.empty(0, dtype=np.int64)
    for k in range(samples.shape[0]):
        keep[k] = _is_free(samples[k, 0], samples[k, 1], cones, order, horizon)
    return apex, left, right, samples[keep]


def cone_edges(position, robot_radius: float, centers, radii, velocities, margin: float):
    """The velocity obstacle of every obstacle (Eq. 1-2) as drawn: its apex
    u_i and the unit directions of its two edges, the axis from p to c_i
    turned by +asin(R_i / |c_i - p|) (left) and by minus it (right), with
    R_i = r_i + r_R + margin; half-angle pi/2 (the boundary of a half-plane)
    when the robot is inside. Each (N, 2); apex [m/s], edges [-]."""
    c, r, u = _obstacles(centers, radii, velocities)
    p = _vec(position)
    apex, left, right, _ = _cone_edges(p[0], p[1], float(robot_radius), c, r, u, float(margin))
    return apex, left, right


def picture(position, v_current, max_speed: float, max_accel: float, dt: float, robot_radius: float, centers,
            radii, velocities, *, horizon: float, margin: float, n_headings: int, n_speeds: int):
    """The velocity-space picture of one step: ``cone_edges`` (N, 2) each, and
    the RV samples (Eq. 4) outside the union (Eq. 3), RAV (K, 2) [m/s], in the
    order of ``reachable_velocity_samples``."""
    c, r, u = _obstacles(centers, radii, velocities)
    p, v = _vec(position), _vec(v_current)
    return _picture(p[0], p[1], v[0], v[1], float(max_speed), float(max_accel), float(dt), float(robot_radius), c, r,
                    u, float(horizon), float(margin), int(n_headings), int(n_speeds))


# The warm-up scene: four discs ahead of a robot moving towards its goal, two
# static and two moving, one across the goal line, so that MV's first wedge
# is blocked and every stage of the decision runs.
_WARM_CENTERS = np.array([[1.0, 0.0], [1.2, 0.6], [0.6, -0.5], [2.0, 0.3]])
_WARM_RADII = np.array([0.3, 0.2, 0.2, 0.25])
_WARM_VELOCITIES = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.4], [-0.3, 0.0]])


def _warm_mv_geometry(step, c) -> None:
    """What ``_max_velocity`` calls to build its wedges (``_setup``,
    ``_lens_candidates``, ``_wedge_geometry``), on the warm-up scene."""
    p, g, vc, max_speed, max_accel, dt, radius, centers, radii, velocities = step
    rv, gx, gy, cd, _, _ = _setup(p, g, vc, max_speed, max_accel, dt, radius, centers, radii, velocities,
                                  c.horizon, c.margin)
    delta = _NUDGE * rv[5]
    tol = 10.0 * delta
    _wedge_geometry(rv, gx, gy, cd, c.horizon, _lens_candidates(rv, gx, gy, delta, tol), delta, tol)


def _warm_mv_wedge(c) -> None:
    """``_fastest_in_wedge`` with arguments of the types ``_max_velocity``
    passes (an RV row, one wedge of one line piece, no circle, one cone),
    without building them: another process can compile it meanwhile."""
    rv = np.array([0.5, 0.0, 1.0, 0.2, 0.0, 1.0])
    lines, ranges = np.zeros((1, 5)), np.zeros((1, 4))
    circles, cranges = np.zeros((0, 3)), np.zeros((0, 2))
    pieces, count = np.zeros((1, 1, 2)), np.zeros(1, dtype=np.int64)
    cones, order = np.zeros((1, 12)), np.zeros(1, dtype=np.int64)
    delta = _NUDGE * rv[5]
    _fastest_in_wedge(c.half_angle, -1.0, 1.0, 0.0, rv, delta, 10.0 * delta, np.zeros((1, 2)), lines, ranges,
                      circles, cranges, cones, order, c.horizon, pieces, count, math.nan, np.empty((0, 8)))


# What ``warm_up`` can call, by name: each compiles (or loads) what one
# entry point needs. "mv_geometry", "mv_wedge" and "mv_fallback" are what "mv"
# calls, which two processes can compile at once on a fresh checkout.
WARM_UP_PARTS = ("mv_geometry", "mv_wedge", "mv_fallback", "mv", "tg", "union", "ttc", "picture", "cone_edges",
                 "samples", "entry_times", "goal_ray")


def warm_up(parts=WARM_UP_PARTS) -> None:
    """Call the entry points named by ``parts`` (all by default) once with
    the default VO settings, on the module's own small scene: numba then
    loads their machine code from its on-disk cache, or compiles it on a
    fresh checkout, here instead of in the first step that needs it.
    ``research.run`` picks the parts a planner needs."""
    from research.config import VOConfig

    _compile_typed()
    c = VOConfig()
    position, goal, velocity = np.zeros(2), np.array([4.0, 0.0]), np.array([0.5, 0.0])
    max_speed, max_accel, dt, radius = 1.0, 2.0, 0.1, 0.2
    scene = (_WARM_CENTERS, _WARM_RADII, _WARM_VELOCITIES)
    step = (position, goal, velocity, max_speed, max_accel, dt, radius, *scene)
    calls = {
        "mv_geometry": lambda: _warm_mv_geometry(step, c),
        "mv_wedge": lambda: _warm_mv_wedge(c),
        # the argument types of the call in ``_max_velocity``
        # with arguments of the types ``_max_velocity`` passes: an RV row, candidates, no cones
        "mv_fallback": lambda: _fallback(np.array([max_speed, 0.5, 0.0, max_accel * dt, _RV_TOLERANCE, max_speed]),
                                         np.zeros((1, 2)), np.empty((0, 12)), 1.0, 0.0, int(c.n_headings),
                                         int(c.n_speeds)),
        "mv": lambda: max_velocity(*step, horizon=c.horizon, margin=c.margin, half_angle=c.half_angle,
                                   widen_step=c.widen_step, accept_stop=c.accept_stop, n_headings=c.n_headings,
                                   n_speeds=c.n_speeds),
        "tg": lambda: to_goal(*step, horizon=c.horizon, margin=c.margin, n_headings=c.n_headings,
                              n_speeds=c.n_speeds),
        "union": lambda: in_union(velocity, position, radius, *scene, c.margin, c.horizon),
        "ttc": lambda: time_to_collision(velocity, position, radius, *scene, c.margin),
        "picture": lambda: picture(position, velocity, max_speed, max_accel, dt, radius, *scene, horizon=c.horizon,
                                   margin=c.margin, n_headings=c.n_headings, n_speeds=c.n_speeds),
        "cone_edges": lambda: cone_edges(position, radius, *scene, c.margin),
        "samples": lambda: reachable_velocity_samples(velocity, max_speed, max_accel, dt, n_headings=c.n_headings,
                                                      n_speeds=c.n_speeds),
        "goal_ray": lambda: fastest_to_goal(*step, margin=c.margin, tolerance=0.1),
        "entry_times": lambda: entry_times(np.ones((2, 3)), -np.ones((2, 3)), np.zeros((2, 3)), np.ones(3),
                                           np.ones(3)),
    }
    for part in parts:
        calls[part]()
