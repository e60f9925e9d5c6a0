"""Plain, readable transcriptions of the five baseline filters, to test the fast ones.

Each function mirrors its source line by line in ordinary Python (scalar ``math``
on each point, lists, no numba), in the same floating-point operations as the
kernels where a discrete choice depends on them (bins, sectors, comparisons).
The CBF reference builds its constraints the same way but solves the QP by exact
enumeration of active sets instead of DAQP.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

UINT16_MAX = 65535
FLT_EPSILON = 1.1920928955078125e-07


def _clip_stick(stick):
    return [min(1.0, max(-1.0, float(s))) for s in stick]


def boundary_vectors(angles_deg):
    a = [math.radians(x) for x in angles_deg]
    return [math.cos(x) for x in a], [math.sin(x) for x in a]


def quadrant_bin(dx, dy, bcos, bsin):
    """The angular bin rule of the kernels: exact quadrant, then count the boundary
    directions inside it that (dx, dy) is counter-clockwise of (cross product >= 0)."""
    if dx > 0.0 and dy >= 0.0:
        q, x, y = 0, dx, dy
    elif dx <= 0.0 and dy > 0.0:
        q, x, y = 1, dy, -dx
    elif dx < 0.0 and dy <= 0.0:
        q, x, y = 2, -dx, -dy
    elif dx >= 0.0 and dy < 0.0:
        q, x, y = 3, -dy, dx
    else:
        return 0, 0
    return q, sum(bc * y - bs * x >= 0.0 for bc, bs in zip(bcos, bsin, strict=True))


def _finite_points(points):
    q = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return [(float(x), float(y)) for x, y in q]


# --------------------------------------------------------------------------- PX4-CP
def px4_max_speed_from_distance(jerk, accel, braking_distance, final_speed):
    b = 4.0 * accel * accel / jerk
    c = -2.0 * accel * braking_distance - final_speed * final_speed
    return max(0.5 * (-b + math.sqrt(b * b - 4.0 * c)), final_speed)


def px4_bins(position, points, p):
    """The internal obstacle map [cm]: nearest return per bin, ``max+1`` if none, no-data."""
    n = p.n_bins
    inc = p.INTERNAL_MAP_INCREMENT_DEG
    fov = p.fov_mask()
    max_cm = int(100.0 * p.sensor_max_distance + 0.5)
    dist = [max_cm + 1 if fov[i] else UINT16_MAX for i in range(n)]
    for qx, qy in _finite_points(points):
        dx, dy = qx - position[0], qy - position[1]
        r = math.sqrt(dx * dx + dy * dy)
        if not (p.sensor_min_distance < r < p.sensor_max_distance):
            continue
        q, c = quadrant_bin(dx, dy, *boundary_vectors([j * inc for j in range(1, n // 4)]))
        b = q * (n // 4) + c  # floor(bearing / inc)
        if fov[b]:
            dist[b] = min(dist[b], int(100.0 * r + 0.5))
    return dist


def _frd(stick, position, velocity, points):
    """The inputs in the vehicle's body frame FRD, the vehicle facing world +x: x forward,
    y to the right (bearings clockwise, as PX4's and ArduPilot's): every y negated."""
    pts = [(x, -y) for x, y in _finite_points(points)]
    return (stick[0], -stick[1]), (position[0], -position[1]), (velocity[0], -velocity[1]), pts


def px4_step(stick, position, velocity, points, p, data_age=0.0):
    """``_calculateConstrainedSetpoint`` + ``_adaptSetpointDirection`` (see vsrc...px4) in
    PX4's body frame (FRD, facing world +x), the command back in the world frame; the
    points are ``data_age`` [s] old (one timestamp for the map and every bin)."""
    cmd = _px4_step_frd(*_frd(stick, position, velocity, points), p, data_age)
    return np.array([cmd[0], -cmd[1]])


def _px4_step_frd(stick, position, velocity, points, p, data_age):
    sx, sy = _clip_stick(stick)
    vh = (p.S_c * sx, p.S_c * sy)
    if not data_age < 0.5:  # RANGE_STREAM_TIMEOUT_US: "allow no movement"
        return np.array([vh[0] * 0.0, vh[1] * 0.0])
    dist = px4_bins(position, points, p)
    max_cm = int(100.0 * p.sensor_max_distance + 0.5)  # _data_maxranges [cm]
    n, inc = p.n_bins, p.INTERNAL_MAP_INCREMENT_DEG
    length = math.sqrt(vh[0] ** 2 + vh[1] ** 2)
    if not length > 0.001:
        return np.array(vh)
    dx, dy = vh[0] / length, vh[1] / length
    vel_max = length
    min_cm = int(100.0 * p.sensor_min_distance + 0.5) if p.sensor_min_distance > 0 else 0
    min_keep = max(min_cm / 100.0, p.CP_DIST)
    deg = math.atan2(dy, dx) * (180.0 / math.pi)
    if deg < 0.0:
        deg += 360.0
    sp = min(int(math.floor(deg / inc)), n - 1)
    # guidance toward free bins
    g = int(math.floor(p.CP_GUIDE_ANG / inc))
    best, new_sp = 9999.0, sp
    for i in range(sp - g, sp + g + 1):
        mean = 0.0
        for j in range(i - 1, i + 2):
            dj = dist[j % n]
            mean += p.CP_DIST * 100.0 if dj == UINT16_MAX else float(dj)
        mean = mean / 3.0
        cost = p.CP_DIST * 50.0 * abs(i - sp) - mean - float(dist[i % n])
        if cost < best and dist[i % n] != UINT16_MAX:
            best, new_sp = cost, i % n
    if new_sp != sp:
        ang = (new_sp * inc) * (math.pi / 180.0)
        dx, dy = math.cos(ang), math.sin(ang)
        sp = new_sp
    for i in range(n):
        ang = (i * inc) * (math.pi / 180.0)
        bx, by = math.cos(ang), math.sin(ang)
        if min_cm < dist[i] < UINT16_MAX:
            if dx * bx + dy * by > 0.0:
                vpar = max(0.0, velocity[0] * bx + velocity[1] * by)
                delay = vpar * p.CP_DELAY
                if dist[i] * 0.01 < max_cm * 0.01:  # distance < max_range
                    delay += vpar * data_age
                stop = max(0.0, dist[i] * 0.01 - min_keep - delay)
                limit = min(
                    p.MPC_XY_P * stop,
                    px4_max_speed_from_distance(p.MPC_JERK_MAX, p.MPC_ACC_HOR, stop, 0.0),
                )
                proj = bx * dx + by * dy
                v_bin = limit / proj if proj > 0.01 else vel_max
                if v_bin >= 0.0:
                    vel_max = min(vel_max, v_bin)
        elif dist[i] == UINT16_MAX and i == sp and not p.CP_GO_NO_DATA:
            vel_max = 0.0
    if not any(d < UINT16_MAX for d in dist):
        vel_max = 0.0
    return np.array([dx * vel_max, dy * vel_max])


# ------------------------------------------------------------------------- AP-AVOID
def _is_zero(x):
    return abs(x) < FLT_EPSILON


def _is_pos(x):
    return x >= FLT_EPSILON


def _is_neg(x):
    return x <= -FLT_EPSILON


def ap_sqrt_controller(error, p, lim, dt):
    if _is_neg(lim) or _is_zero(lim):
        c = error * p
    elif _is_zero(p):
        c = (
            math.sqrt(max(0.0, 2.0 * lim * error))
            if _is_pos(error)
            else (-math.sqrt(max(0.0, 2.0 * lim * -error)) if _is_neg(error) else 0.0)
        )
    else:
        ld = lim / (p * p)
        if error > ld:
            c = math.sqrt(max(0.0, 2.0 * lim * (error - ld / 2.0)))
        elif error < -ld:
            c = -math.sqrt(max(0.0, 2.0 * lim * (-error - ld / 2.0)))
        else:
            c = error * p
    if _is_pos(dt):
        return min(max(c, -abs(error) / dt), abs(error) / dt)
    return c


def ap_max_speed(kP, accel, distance, dt):
    if _is_zero(kP):
        return math.sqrt(max(0.0, 2.0 * distance * accel))
    return ap_sqrt_controller(distance, kP, accel, dt)


def ap_stopping_distance(kP, accel, speed):
    if accel <= 0.0 or _is_zero(speed):
        return 0.0
    if kP <= 0.0:
        return 0.5 * speed * speed / accel
    if speed < accel / kP:
        return speed / kP
    return accel / (2.0 * kP * kP) + speed * speed / (2.0 * accel)


def _closest_on_segment(a, b, pt):
    lx, ly = b[0] - a[0], b[1] - a[1]
    ln = math.sqrt(lx * lx + ly * ly)
    if _is_zero(ln):
        return (0.0, 0.0)
    s = 1.0 / ln
    dot = (lx * s) * (pt[0] - a[0]) * s + (ly * s) * (pt[1] - a[1]) * s
    dot = min(max(dot, 0.0), 1.0)
    return (lx * dot + a[0], ly * dot + a[1])


def ap_boundary(position, points, p, filtered=None):
    """Sectors, boundary points [cm] and obstacles [cm] (None = invalid); the boundary
    from ``filtered`` distances when given (``update_boundary`` reads the filtered ones)."""
    dist, valid = [math.inf] * 8, [False] * 8
    for qx, qy in _finite_points(points):
        dx, dy = qx - position[0], qy - position[1]
        r = math.sqrt(dx * dx + dy * dy)
        if not (p.sensor_min_distance < r < p.sensor_max_distance):
            continue
        q, c = quadrant_bin(dx, dy, *boundary_vectors([22.5, 67.5]))
        s = (2 * q + c) % 8  # floor((bearing + 22.5°) / 45°)
        dist[s] = min(dist[s], r)
        valid[s] = True

    raw = dist
    if filtered is not None:
        dist = filtered

    def edge(s, d):
        a = (s * 45.0 + 22.5) * (math.pi / 180.0)
        return (100.0 * math.cos(a) * d, 100.0 * math.sin(a) * d)

    dmin, ddef = p.PROXIMITY_BOUNDARY_DIST_MIN, p.PROXIMITY_BOUNDARY_DIST_DEFAULT
    bnd = [edge(s, ddef) for s in range(8)]
    for s in range(8):
        if not valid[s]:
            continue
        nxt, prv = (s + 1) % 8, (s + 7) % 8
        cands = [dist[k] for k in (s, nxt) if valid[k]]
        shortest = max(min(cands), dmin)
        bnd[s] = edge(s, shortest)
        if not valid[nxt]:
            bnd[nxt] = edge(nxt, shortest)
        shortest = min(dist[k] for k in (prv, s) if valid[k])
        bnd[prv] = edge(prv, shortest)
        if not valid[(prv + 7) % 8]:
            bnd[(prv + 7) % 8] = edge((prv + 7) % 8, shortest)
    obstacles = []
    for s in range(8):
        if valid[s] or valid[(s + 1) % 8] or valid[(s + 2) % 8]:
            obstacles.append(_closest_on_segment(bnd[(s + 1) % 8], bnd[s], (0.0, 0.0)))
        else:
            obstacles.append(None)
    return raw, valid, bnd, obstacles


def ap_segment_to_segment_closest_point(s1, e1, s2, e2):
    """``Vector3f::segment_to_segment_closest_point``: the point of s2–e2 nearest s1–e1."""
    l1 = (e1[0] - s1[0], e1[1] - s1[1])
    l2 = (e2[0] - s2[0], e2[1] - s2[1])
    df = (s1[0] - s2[0], s1[1] - s2[1])
    a = l1[0] * l1[0] + l1[1] * l1[1]
    b = l1[0] * l2[0] + l1[1] * l2[1]
    c = l2[0] * l2[0] + l2[1] * l2[1]
    d = l1[0] * df[0] + l1[1] * df[1]
    e = l2[0] * df[0] + l2[1] * df[1]
    disc = a * c - b * b
    sD = tD = disc
    if disc < FLT_EPSILON:
        sN, sD, tN, tD = 0.0, 1.0, e, c
    else:
        sN, tN = b * e - c * d, a * e - b * d
        if sN < 0.0:
            sN, tN, tD = 0.0, e, c
        elif sN > sD:
            sN, tN, tD = sD, e + b, c
    if tN < 0.0:
        tN = 0.0
    elif tN > tD:
        tN = tD
    tc = 0.0 if abs(tN) < FLT_EPSILON else tN / tD
    return (s2[0] + l2[0] * tc, s2[1] + l2[1] * tc)


def ap_segment_plane_intersect(start, end, normal, point):
    u = (end[0] - start[0], end[1] - start[1])
    w = (start[0] - point[0], start[1] - point[1])
    D = normal[0] * u[0] + normal[1] * u[1]
    N = -(normal[0] * w[0] + normal[1] * w[1])
    if abs(D) < FLT_EPSILON:
        return _is_zero(N)
    sI = N / D
    return not (sI < 0.0 or sI > 1.0)


AP_STATE_LEN = 33  # ardupilot.STATE_LEN: [0:4] limit_accel, [4:12] filtered distances,
# [12:20] ms since each face's update, [20:28] face seen, [28:33] Loiter (vx, vy, brake,
# ms since the stick was last deflected, deflected once)


def ap_filter_faces(dist, valid, state, p):
    """``AP_Proximity_Boundary_3D::set_filtered_distance`` per face with a distance."""
    dt_ms = p.dt * 1000.0
    for s in range(8):
        if state[20 + s]:
            state[12 + s] += dt_ms
    for s in range(8):
        if not valid[s]:
            continue
        if state[20 + s] and state[12 + s] < 1000.0:  # PROXIMITY_FILT_RESET_TIME
            dt = state[12 + s] * 0.001
            if _is_zero(p.PRX_FILT):  # calc_lowpass_alpha_dt
                alpha = 1.0
            elif _is_zero(dt):
                alpha = 0.0
            else:
                alpha = dt / (dt + 1.0 / (2.0 * math.pi * p.PRX_FILT))
            state[4 + s] += (dist[s] - state[4 + s]) * alpha
        else:
            state[4 + s] = dist[s]
        state[20 + s] = 1.0
        state[12 + s] = 0.0


def ap_loiter_desired(stick, state, p):
    """``AC_Loiter::calc_desired_velocity`` before ``adjust_velocity`` [cm/s]."""
    dt = p.dt
    pa = p.loiter_pilot_accel * 100.0
    acc = (pa * stick[0], pa * stick[1])
    gnd = max(p.LOIT_SPEED * 100.0, 20.0)
    since = state[31] + dt * 1000.0 if state[32] else math.inf
    state[31] = since
    v = [state[28] + acc[0] * dt, state[29] + acc[1] * dt]
    speed = math.sqrt(v[0] * v[0] + v[1] * v[1])
    if not _is_zero(speed):
        n = (v[0] / speed, v[1] / speed)
        drag = pa * speed / gnd
        brake = 0.0
        if _is_zero(acc[0]) and _is_zero(acc[1]):
            if since > p.LOIT_BRK_DELAY * 1000.0:
                brake = ap_sqrt_controller(speed, p.PSC_VELXY_P * 0.5, p.LOIT_BRK_JERK * 100.0, dt)
                brake = min(max(brake, 0.0), p.LOIT_BRK_ACCEL * 100.0)
        else:
            state[32], state[31] = 1.0, 0.0
        step = p.LOIT_BRK_JERK * 100.0 * dt
        state[30] += min(max(brake - state[30], -step), step)
        speed = max(speed - (drag + state[30]) * dt, 0.0)
        v = [n[0] * speed, n[1] * speed]
    m = math.sqrt(v[0] * v[0] + v[1] * v[1])
    if m > gnd:
        v = [v[0] * gnd / m, v[1] * gnd / m]
    return v


def _ap_quadrants(vectors):
    """``find_max_quadrant_velocity`` over vectors, then the sum of the quadrants."""
    quads = [[0.0, 0.0] for _ in range(4)]
    for bx, by in vectors:
        if _is_zero(bx) and _is_zero(by):
            continue
        if _is_pos(bx) and _is_pos(by):
            quads[0] = [max(quads[0][0], bx), max(quads[0][1], by)]
        if _is_neg(bx) and _is_pos(by):
            quads[1] = [min(quads[1][0], bx), max(quads[1][1], by)]
        if _is_neg(bx) and _is_neg(by):
            quads[2] = [min(quads[2][0], bx), min(quads[2][1], by)]
        if _is_pos(bx) and _is_neg(by):
            quads[3] = [max(quads[3][0], bx), min(quads[3][1], by)]
    return [sum(q[0] for q in quads), sum(q[1] for q in quads)]


def ap_step(stick, position, velocity, points, p, state=None):
    """``adjust_velocity`` with the proximity path only (slide or stop), then
    ``limit_accel``, fed by guided (``S_c·stick``) or Loiter, in ArduPilot's body frame
    (FRD, facing world +x), the command back in the world frame. ``state`` is a list of
    :data:`AP_STATE_LEN` floats (body frame), updated in place; None: a fresh filter."""
    if state is None:
        state = [0.0] * AP_STATE_LEN
    cmd = _ap_step_frd(*_frd(stick, position, velocity, points), p, state)
    return np.array([cmd[0], -cmd[1]])


def _ap_step_frd(stick, position, velocity, points, p, state):
    sx, sy = _clip_stick(stick)
    dist, valid, _, _ = ap_boundary(position, points, p)
    ap_filter_faces(dist, valid, state, p)
    filt = [state[4 + s] if valid[s] else dist[s] for s in range(8)]
    _, _, bnd, obstacles = ap_boundary(position, points, p, filtered=filt)
    kP, dt = p.PSC_POSXY_P, p.dt
    if p.input_mode == "guided":
        v = [p.S_c * sx * 100.0, p.S_c * sy * 100.0]
        accel_in = p.accel
    else:
        v = ap_loiter_desired((sx, sy), state, p)
        accel_in = p.LOIT_ACC_MAX
    original = list(v)
    accel = min(accel_in * 100.0, p.AC_AVOID_ACCEL_CMSS_MAX * 100.0)
    margin = max(p.AVOID_MARGIN * 100.0, 0.0)
    desired_zero = _is_zero(v[0]) and _is_zero(v[1])
    stop_pt = (0.0, 0.0)
    if not desired_zero:
        speed = math.sqrt(v[0] ** 2 + v[1] ** 2)
        f = (2.0 + margin + ap_stopping_distance(kP, accel, speed)) / speed
        stop_pt = (v[0] * f, v[1] * f)
    backs = []
    returned = False
    for i, o in enumerate(obstacles):
        if o is None:
            continue
        d = math.sqrt(o[0] ** 2 + o[1] ** 2)
        if _is_zero(d):
            continue
        if _is_neg(d - margin) and margin - d > max(0.0, p.AVOID_BACKUP_DZ) * 100.0:
            back = ap_max_speed(kP, 0.4 * accel, abs(margin - d), dt)
            backs.append((-o[0] / d * back, -o[1] / d * back))
        if desired_zero:
            continue
        if p.AVOID_BEHAVE == 0:
            v = _ap_limit_velocity_3d(v, o, margin, kP, accel, dt)
            continue
        start, end = bnd[(i + 1) % 8], bnd[i]
        cp = ap_segment_to_segment_closest_point((0.0, 0.0), stop_pt, start, end)
        other = end if cp == start else start
        if ap_segment_plane_intersect((0.0, 0.0), stop_pt, cp, other):
            ld = math.sqrt(cp[0] ** 2 + cp[1] ** 2)
            if _is_zero(ld):  # adjust_velocity_proximity returns: nothing changed
                returned = True
                break
            within = ld <= margin  # inside the margin: stop
            v = [0.0, 0.0] if within else _ap_limit_velocity_3d(v, cp, margin, kP, accel, dt)
    if returned:
        v, backs = list(original), []
    bk = _ap_quadrants(backs)  # adjust_velocity_proximity's sum
    bk = _ap_quadrants([bk])  # adjust_velocity's find_max_quadrant_velocity_3D of it
    mb = p.AVOID_BACKUP_SPD * 100.0
    if not (_is_zero(bk[0]) and _is_zero(bk[1])) and _is_pos(mb):
        n = math.sqrt(bk[0] ** 2 + bk[1] ** 2)
        if n > mb:
            bk = [bk[0] * mb / n, bk[1] * mb / n]
        for a in range(2):
            if not _is_zero(bk[a]):
                v[a] = max(v[a], bk[a]) if _is_pos(bk[a]) else min(v[a], bk[a])
    v = ap_limit_accel(original, v, p.AVOID_ACCEL_MAX, dt, state)
    if p.input_mode == "loiter":
        state[28], state[29] = v
    return np.array([v[0] * 0.01, v[1] * 0.01])


def ap_limit_accel(original, modified, accel_max, dt, state):
    """``AC_Avoid::limit_accel`` + ``adjust_velocity``'s ``_last_limit_time`` update;
    the clock advances ``dt`` per call; ``AC_AVOID_ACCEL_TIMEOUT_MS`` = 200."""

    def equal(a, b):  # Vector3::operator== (is_equal per component)
        return all(abs(x - y) < FLT_EPSILON for x, y in zip(a, b, strict=True))

    since = state[1] + dt * 1000.0 if state[0] else math.inf
    modified = list(modified)
    if not equal(original, modified) and not _is_zero(accel_max) and _is_pos(dt):
        if since > 200.0:
            state[2], state[3] = original
        acc = [(modified[a] - state[2 + a]) / dt for a in range(2)]
        n = math.sqrt(acc[0] ** 2 + acc[1] ** 2)
        if n > accel_max * 100.0:
            modified = [(acc[a] / n * (accel_max * 100.0)) * dt + state[2 + a] for a in range(2)]
        state[2], state[3] = modified
    if not equal(original, modified):
        state[0], state[1] = 1.0, 0.0
    elif state[0]:
        state[1] = since
    return modified


def _ap_limit_velocity_3d(v, o, margin, kP, accel, dt):
    """``limit_velocity_3D`` (z = 0) -> ``limit_velocity_2D``."""
    if _is_zero(v[0]) and _is_zero(v[1]):
        return v
    d = math.sqrt(o[0] ** 2 + o[1] ** 2)
    nx, ny = o[0] / d, o[1] / d
    max_speed = ap_max_speed(kP, accel, max(d - margin, 0.0), dt)
    speed = v[0] * nx + v[1] * ny
    if speed > max_speed:
        v = [v[0] + nx * (max_speed - speed), v[1] + ny * (max_speed - speed)]
    return v


# -------------------------------------------------------------------------- NAV2-CM
def nav2_inside_polygon(px, py, poly):
    res = False
    i = len(poly) - 1
    for j in range(len(poly)):
        if (py <= poly[i][1]) == (py > poly[j][1]):
            x_inter = poly[i][0] + (py - poly[i][1]) * (poly[j][0] - poly[i][0]) / (
                poly[j][1] - poly[i][1]
            )
            if x_inter > px:
                res = not res
        i = j
    return res


def nav2_step(stick, position, velocity, points, p):
    sx, sy = _clip_stick(stick)
    vh = (p.S_c * sx, p.S_c * sy)
    speed = math.sqrt(vh[0] ** 2 + vh[1] ** 2)
    aligned = p.polygon_frame == "velocity"  # else the base frame: the world axes
    c, s = (vh[0] / speed, vh[1] / speed) if aligned and speed > 0.0 else (1.0, 0.0)
    base = []
    for qx, qy in _finite_points(points):
        dx, dy = qx - position[0], qy - position[1]
        if math.isfinite(dx) and math.isfinite(dy):
            base.append((dx * c + dy * s, -dx * s + dy * c) if aligned else (dx, dy))
    vel = (speed, 0.0) if aligned else vh
    req = vel
    stopped = False
    for name in p.polygons:
        if stopped:
            break
        if name == "PolygonStop":
            n_in = sum(nav2_inside_polygon(x, y, p.PolygonStop_points) for x, y in base)
            if n_in >= p.PolygonStop_min_points:
                req, stopped = (0.0, 0.0), True
        elif name == "PolygonSlow":
            n_in = sum(nav2_inside_polygon(x, y, p.PolygonSlow_points) for x, y in base)
            if n_in >= p.PolygonSlow_min_points:
                safe = (
                    vel[0] * p.PolygonSlow_slowdown_ratio,
                    vel[1] * p.PolygonSlow_slowdown_ratio,
                )
                if safe[0] ** 2 + safe[1] ** 2 < req[0] ** 2 + req[1] ** 2:
                    req = safe
        else:
            t = nav2_collision_time(base, vel, p)
            if t >= 0.0:
                ratio = t / p.FootprintApproach_time_before_collision
                safe = (vel[0] * ratio, vel[1] * ratio)
                if safe[0] ** 2 + safe[1] ** 2 < req[0] ** 2 + req[1] ** 2:
                    req = safe
    return np.array([req[0] * c - req[1] * s, req[0] * s + req[1] * c])


def nav2_collision_time(base, vel, p):
    """``Polygon::getCollisionTime`` for the circular footprint."""
    r2 = p.FootprintApproach_radius**2
    m = p.FootprintApproach_min_points

    def count(ox, oy):
        return sum((x - ox) ** 2 + (y - oy) ** 2 < r2 for x, y in base)

    if sum(x * x + y * y < r2 for x, y in base) >= m:
        return 0.0
    pose = [0.0, 0.0]
    time = 0.0
    dt = p.FootprintApproach_simulation_time_step
    while time <= p.FootprintApproach_time_before_collision:
        pose = [pose[0] + vel[0] * dt, pose[1] + vel[1] * dt]
        if count(*pose) >= m:
            return time
        time += dt
    return -1.0


# ---------------------------------------------------------------------------- SERVO
SERVO_STATE_LEN = 11  # servo.STATE_LEN: scale, ticks since the check, checked, u_prev,
# v_prev (x, y each), clearance, limiting direction (x, y), limiting distance


class ButterworthFilter:
    """``online_signal_smoothing::ButterworthFilter`` (moveit_core
    ``online_signal_smoothing/src/butterworth_filter.cpp`` at moveit2 ``8fcb5d23``): the
    first-order filter Servo's smoothing plugin runs on each joint *position*."""

    def __init__(self, low_pass_filter_coeff):
        if low_pass_filter_coeff < 1:
            raise ValueError("Filter coefficient < 1. makes the lowpass filter unstable")
        self.previous_measurements = [0.0, 0.0]
        self.previous_filtered_measurement = 0.0
        self.scale_term = 1.0 / (1.0 + low_pass_filter_coeff)
        self.feedback_term = 1.0 - low_pass_filter_coeff

    def filter(self, new_measurement):
        self.previous_measurements[1] = self.previous_measurements[0]
        self.previous_measurements[0] = new_measurement
        self.previous_filtered_measurement = self.scale_term * (
            self.previous_measurements[1] + self.previous_measurements[0]
            - self.feedback_term * self.previous_filtered_measurement
        )  # fmt: skip
        return self.previous_filtered_measurement

    def reset(self, data):
        self.previous_measurements = [data, data]
        self.previous_filtered_measurement = data


def servo_positions(commands, coeff, dt, start=0.0):
    """Servo's loop on one joint: target ``x_k = current_k + u_k·dt`` smoothed by the
    Butterworth filter, ``current_{k+1}`` = the smoothed command (the trajectory output's
    rolling window, ``ServoNode::servoLoop``), from ``resetSmoothing(start)``: the
    smoothed positions."""
    lpf = ButterworthFilter(coeff)
    lpf.reset(start)
    current, out = start, []
    for u in commands:
        current = lpf.filter(current + u * dt)
        out.append(current)
    return out


def servo_scale(position, points, p):
    """``CollisionMonitor::checkCollisions``: the scale from the nearest point."""
    q = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    r = np.hypot(q[:, 0] - position[0], q[:, 1] - position[1])
    r = r[np.isfinite(r)]
    if not p.check_collisions or r.size == 0:
        return 1.0
    d = r.min() - p.robot_radius
    thr = p.scene_collision_proximity_threshold
    if d <= 0.0:
        return 0.0
    if d < thr:
        return math.exp((-math.log(0.001) / thr) * (d - thr))
    return 1.0


def servo_step(stick, position, velocity, points, p, state=None):
    """One Servo loop tick: the scale checked every ``check_period_ticks`` (the first
    tick of a fresh ``state`` checks), ``u = scale·V_H``, then the Butterworth filter in
    velocities ``v = (u + u_prev − v_prev)/(1 + C)``; a scale of 0 halts and resets it.
    ``state`` a list of :data:`SERVO_STATE_LEN` floats (updated; None: fresh)."""
    if state is None:
        state = [0.0] * SERVO_STATE_LEN
    sx, sy = _clip_stick(stick)
    vh = (p.S_c * sx, p.S_c * sy)
    if not state[2] or state[1] + 1 >= p.check_period_ticks:
        state[0], state[1], state[2] = servo_scale(position, points, p), 0.0, 1.0
    else:
        state[1] += 1.0
    scale = state[0]
    if scale == 0.0:
        state[3:7] = [0.0] * 4
        return np.zeros(2)
    u = (scale * vh[0], scale * vh[1])
    if not p.use_smoothing:
        return np.array(u)
    c = p.butterworth_filter_coeff
    v = [(u[a] + state[3 + a] - state[5 + a]) / (1.0 + c) for a in range(2)]
    state[3], state[4], state[5], state[6] = u[0], u[1], v[0], v[1]
    return np.array(v)


# ------------------------------------------------------------------------------ CBF
def cbf_point_bounds(position, velocity, points, p):
    """Each point's own barrier constraint ``n̂·u ≤ b(q)``: arrays (N, 2) and (N,)."""
    a_b = p.alpha_brake * p.a_max
    normals, bounds = [], []
    for qx, qy in _finite_points(points):
        dx, dy = qx - position[0], qy - position[1]
        r = math.sqrt(dx * dx + dy * dy)
        if not (0.0 < r < math.inf):
            continue
        n = (dx / r, dy / r)
        vn = max(0.0, velocity[0] * n[0] + velocity[1] * n[1])
        normals.append(n)
        bounds.append(math.sqrt(2.0 * a_b * max(0.0, r - p.robot_radius - p.tau * vn - p.delta)))
    return np.array(normals).reshape(-1, 2), np.array(bounds)


def cbf_constraints(position, velocity, points, p):
    """The reduced sector constraints (before pruning): G (M, 2), h (M,)."""
    S = p.n_sectors
    width = 2.0 * math.pi / S
    dmin = [math.inf] * S
    for qx, qy in _finite_points(points):
        dx, dy = qx - position[0], qy - position[1]
        r = math.sqrt(dx * dx + dy * dy)
        if not r < math.inf:
            continue
        q, c = quadrant_bin(dx, dy, *boundary_vectors([j * 360.0 / S for j in range(1, S // 4)]))
        k = q * (S // 4) + c  # floor(bearing / width)
        dmin[k] = min(dmin[k], r - p.robot_radius)
    vx, vy = velocity
    speed = math.sqrt(vx * vx + vy * vy)
    vang = math.atan2(vy, vx)
    if vang < 0.0:
        vang += 2.0 * math.pi
    b = []
    for k in range(S):
        if dmin[k] == math.inf:
            b.append(math.inf)
            continue
        a0, a1 = k * width, (k + 1) * width
        if speed > 0.0 and a0 <= vang < a1:
            vn = speed
        else:
            vn = max(vx * math.cos(a0) + vy * math.sin(a0), vx * math.cos(a1) + vy * math.sin(a1))
        vn = max(vn, 0.0)
        b.append(
            math.sqrt(2.0 * p.alpha_brake * p.a_max * max(0.0, dmin[k] - p.tau * vn - p.delta))
        )
    G, h = [], []
    for k in range(S):
        bk = min(b[k], b[(k - 1) % S])
        if bk < math.inf:
            G.append((math.cos(k * width), math.sin(k * width)))
            h.append(bk)
    for k in range(S):
        if b[k] < math.inf:
            G.append((math.cos((k + 0.5) * width), math.sin((k + 0.5) * width)))
            h.append(b[k] * math.cos(width / 2.0))
    return np.array(G).reshape(-1, 2), np.array(h)


def qp_exact(target, G, h, tol=1e-12):
    """``argmin |u − target|`` s.t. ``G u ≤ h`` by enumerating active sets of size ≤ 2."""
    target = np.asarray(target, dtype=np.float64)
    if G.shape[0] == 0 or np.all(G @ target <= h + tol):
        return target
    best, best_cost = None, math.inf
    candidates = []
    for i in range(G.shape[0]):  # one active constraint: project onto its line
        g = G[i]
        candidates.append(target - (g @ target - h[i]) / (g @ g) * g)
    for i, j in itertools.combinations(range(G.shape[0]), 2):  # two: their corner
        A = G[[i, j]]
        if abs(np.linalg.det(A)) > 1e-12:
            candidates.append(np.linalg.solve(A, h[[i, j]]))
    for u in candidates:
        if np.all(G @ u <= h + 1e-9):
            cost = float(np.sum((u - target) ** 2))
            if cost < best_cost:
                best, best_cost = u, cost
    return best


def cbf_step(stick, position, velocity, points, p):
    sx, sy = _clip_stick(stick)
    vh = np.array([p.S_c * sx, p.S_c * sy])
    if not np.any(vh):
        return np.zeros(2)
    G, h = cbf_constraints(position, velocity, points, p)
    return qp_exact(vh, G, h)


# ------------------------------------------------------------------------- CBF-ECBF
def ecbf_step(stick, position, velocity, points, p):
    """Xu & Sreenath's braking barrier per sector's nearest point, ``ḣ + γh ≥ 0`` on the
    acceleration, the QP solved by exact enumeration (``qp_exact``); ``V_H`` when no
    condition binds, else ``v + a*·dt`` (see vsrc.baselines.ecbf)."""
    sx, sy = _clip_stick(stick)
    vh = np.array([p.S_c * sx, p.S_c * sy])
    v = np.asarray(velocity, dtype=float)
    pp = np.asarray(position, dtype=float) + p.tau * v
    S = p.n_sectors
    bc, bs = boundary_vectors([j * 360.0 / S for j in range(1, S // 4)])
    best = [(math.inf, 0.0, 0.0)] * S
    for qx, qy in _finite_points(points):
        dx, dy = qx - pp[0], qy - pp[1]
        r = math.sqrt(dx * dx + dy * dy)
        if not (r < p.sensor_max_distance) or r == 0.0:
            continue
        q, c = quadrant_bin(dx, dy, bc, bs)
        k = q * (S // 4) + c
        if (r, qx, qy) < best[k]:
            best[k] = (r, qx, qy)
    a_des = (vh - v) / p.dt
    n = math.hypot(*a_des)
    if n > p.a_max:
        a_des = a_des * (p.a_max / n)
    a_b = p.alpha_brake * p.a_max
    G, h = [], []
    for d, qx, qy in best:
        if d == math.inf:
            continue
        nrm = ((pp[0] - qx) / d, (pp[1] - qy) / d)
        dd = nrm[0] * v[0] + nrm[1] * v[1]
        s = math.sqrt(2.0 * a_b * max(d - p.robot_radius - p.delta, 1e-6))
        G.append((-nrm[0], -nrm[1]))
        h.append(p.gamma * (s + dd) + a_b * dd / s)  # the plane through q
    G, h = np.array(G).reshape(-1, 2), np.array(h)
    if G.shape[0] == 0 or np.all(G @ a_des <= h + 1e-12 * (np.abs(G).max(axis=1) + np.abs(h))):
        return vh
    a = qp_exact(a_des, G, h)
    if a is None:  # infeasible: brake along -v
        sp = math.hypot(*v)
        a = -v / sp * min(p.a_max, sp / p.dt) if sp > 0 else np.zeros(2)
    n = math.hypot(*a)
    if n > p.a_max:
        a = a * (p.a_max / n)
    return v + a * p.dt
