"""Reeds-Shepp curves: shortest paths of a car that drives forward and backward at a bounded radius.

Reeds & Shepp (1990) showed that the shortest such path between two poses is one of 48 words of
arcs (L, R) and straight pieces (S) with at most two cusps. The words come in five families (CSC,
CCC, CCCC, CCSC, CCSCC); each family is solved in closed form for a pose relative to the start in
units of the radius, and its mirror images (``timeflip``: drive it backwards; ``reflect``: swap
left and right; and for CCC and CCSC the ``backwards`` word read from the goal) cover the rest.

Everything here is compiled with numba, so that the manoeuvre search can call it in its loop:

- :func:`rs_normalized` solves one problem in radius units: word index into :data:`WORDS`,
  signed segment lengths (negative = reverse), total length.
- :func:`rs_distance` / :func:`rs_path` are the same for world poses and a radius [m].
- :func:`rs_sample` samples a path into poses and gears.

Python helpers (:func:`distance`, :func:`shortest_path`, :func:`sample_path`) wrap them for
callers outside compiled code.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

#: Segment kinds of a word.
NOP, LEFT, STRAIGHT, RIGHT = 0, 1, 2, 3
#: The 18 base words (segment kinds, NOP-padded); a word with signs per segment is a "path".
WORDS = np.array(
    [
        [LEFT, RIGHT, LEFT, NOP, NOP],  # 0  CCC
        [RIGHT, LEFT, RIGHT, NOP, NOP],  # 1  CCC
        [LEFT, RIGHT, LEFT, RIGHT, NOP],  # 2  CCCC
        [RIGHT, LEFT, RIGHT, LEFT, NOP],  # 3  CCCC
        [LEFT, RIGHT, STRAIGHT, LEFT, NOP],  # 4  CCSC
        [RIGHT, LEFT, STRAIGHT, RIGHT, NOP],  # 5  CCSC
        [LEFT, STRAIGHT, RIGHT, LEFT, NOP],  # 6  CSCC
        [RIGHT, STRAIGHT, LEFT, RIGHT, NOP],  # 7  CSCC
        [LEFT, RIGHT, STRAIGHT, RIGHT, NOP],  # 8  CCSC
        [RIGHT, LEFT, STRAIGHT, LEFT, NOP],  # 9  CCSC
        [RIGHT, STRAIGHT, RIGHT, LEFT, NOP],  # 10 CSCC
        [LEFT, STRAIGHT, LEFT, RIGHT, NOP],  # 11 CSCC
        [LEFT, STRAIGHT, RIGHT, NOP, NOP],  # 12 CSC
        [RIGHT, STRAIGHT, LEFT, NOP, NOP],  # 13 CSC
        [LEFT, STRAIGHT, LEFT, NOP, NOP],  # 14 CSC
        [RIGHT, STRAIGHT, RIGHT, NOP, NOP],  # 15 CSC
        [LEFT, RIGHT, STRAIGHT, LEFT, RIGHT],  # 16 CCSCC
        [RIGHT, LEFT, STRAIGHT, RIGHT, LEFT],  # 17 CCSCC
    ],
    dtype=np.int64,
)
_ZERO = 10.0 * np.finfo(float).eps  # tolerance on a segment's sign (radius units)
_HALF_PI = 0.5 * math.pi
_TWO_PI = 2.0 * math.pi


@njit(cache=True)
def _mod2pi(a):  # pragma: no cover - compiled
    """Angle into [-pi, pi)."""
    v = np.fmod(a, _TWO_PI)
    if v < -math.pi:
        v += _TWO_PI
    elif v > math.pi:
        v -= _TWO_PI
    return v


@njit(cache=True)
def _polar(x, y):  # pragma: no cover - compiled
    return math.sqrt(x * x + y * y), math.atan2(y, x)


@njit(cache=True)
def _tau_omega(u, v, xi, eta, phi):  # pragma: no cover - compiled
    delta = _mod2pi(u - v)
    a = math.sin(u) - math.sin(delta)
    b = math.cos(u) - math.cos(delta) - 1.0
    t1 = math.atan2(eta * a - xi * b, xi * a + eta * b)
    t2 = 2.0 * (math.cos(delta) - math.cos(v) - math.cos(u)) + 3.0
    tau = _mod2pi(t1 + math.pi) if t2 < 0.0 else _mod2pi(t1)
    omega = _mod2pi(tau - u + v - phi)
    return tau, omega


# ---- the base formulas (Reeds & Shepp's numbering 8.1 ... 8.11); each returns ok, t, u, v ----


@njit(cache=True)
def _lsl(x, y, phi):  # pragma: no cover - compiled
    """8.1: L+ S+ L+."""
    u, t = _polar(x - math.sin(phi), y - 1.0 + math.cos(phi))
    if t >= -_ZERO:
        v = _mod2pi(phi - t)
        if v >= -_ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lsr(x, y, phi):  # pragma: no cover - compiled
    """8.2: L+ S+ R+."""
    u1, t1 = _polar(x + math.sin(phi), y - 1.0 - math.cos(phi))
    u1 = u1 * u1
    if u1 >= 4.0:
        u = math.sqrt(u1 - 4.0)
        theta = math.atan2(2.0, u)
        t = _mod2pi(t1 + theta)
        v = _mod2pi(t - phi)
        if t >= -_ZERO and v >= -_ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lrl(x, y, phi):  # pragma: no cover - compiled
    """8.3: L+ R- L."""
    xi = x - math.sin(phi)
    eta = y - 1.0 + math.cos(phi)
    u1, theta = _polar(xi, eta)
    if u1 <= 4.0:
        u = -2.0 * math.asin(0.25 * u1)
        t = _mod2pi(theta + 0.5 * u + math.pi)
        v = _mod2pi(phi - t + u)
        if t >= -_ZERO and u <= _ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lrlr_a(x, y, phi):  # pragma: no cover - compiled
    """8.7: L+ R+ L- R-."""
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho = 0.25 * (2.0 + math.sqrt(xi * xi + eta * eta))
    if rho <= 1.0:
        u = math.acos(rho)
        t, v = _tau_omega(u, -u, xi, eta, phi)
        if t >= -_ZERO and v <= _ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lrlr_b(x, y, phi):  # pragma: no cover - compiled
    """8.8: L+ R- L- R+."""
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho = (20.0 - xi * xi - eta * eta) / 16.0
    if 0.0 <= rho <= 1.0:
        u = -math.acos(rho)
        if u >= -_HALF_PI:
            t, v = _tau_omega(u, u, xi, eta, phi)
            if t >= -_ZERO and v >= -_ZERO:
                return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lrsl(x, y, phi):  # pragma: no cover - compiled
    """8.9: L+ R-(pi/2) S- L-."""
    xi = x - math.sin(phi)
    eta = y - 1.0 + math.cos(phi)
    rho, theta = _polar(xi, eta)
    if rho >= 2.0:
        r = math.sqrt(rho * rho - 4.0)
        u = 2.0 - r
        t = _mod2pi(theta + math.atan2(r, -2.0))
        v = _mod2pi(phi - _HALF_PI - t)
        if t >= -_ZERO and u <= _ZERO and v <= _ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lrsr(x, y, phi):  # pragma: no cover - compiled
    """8.10: L+ R-(pi/2) S- R-."""
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho, theta = _polar(-eta, xi)
    if rho >= 2.0:
        t = theta
        u = 2.0 - rho
        v = _mod2pi(t + _HALF_PI - phi)
        if t >= -_ZERO and u <= _ZERO and v <= _ZERO:
            return True, t, u, v
    return False, 0.0, 0.0, 0.0


@njit(cache=True)
def _lrslr(x, y, phi):  # pragma: no cover - compiled
    """8.11: L+ R-(pi/2) S- L-(pi/2) R+."""
    xi = x + math.sin(phi)
    eta = y - 1.0 - math.cos(phi)
    rho, _theta = _polar(xi, eta)
    if rho >= 2.0:
        u = 4.0 - math.sqrt(rho * rho - 4.0)
        if u <= _ZERO:
            t = _mod2pi(math.atan2((4.0 - u) * xi - 2.0 * eta, -2.0 * xi + (u - 4.0) * eta))
            v = _mod2pi(t - phi)
            if t >= -_ZERO and v >= -_ZERO:
                return True, t, u, v
    return False, 0.0, 0.0, 0.0


# ---- families: every candidate is written into (words, segs, count) ----


@njit(cache=True)
def _put(words, segs, n, word, a, b, c, d, e):  # pragma: no cover - compiled
    words[n] = word
    segs[n, 0] = a
    segs[n, 1] = b
    segs[n, 2] = c
    segs[n, 3] = d
    segs[n, 4] = e
    return n + 1


@njit(cache=True)
def _csc(x, y, phi, words, segs, n):  # pragma: no cover - compiled
    ok, t, u, v = _lsl(x, y, phi)
    if ok:
        n = _put(words, segs, n, 14, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsl(-x, y, -phi)  # timeflip
    if ok:
        n = _put(words, segs, n, 14, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lsl(x, -y, -phi)  # reflect
    if ok:
        n = _put(words, segs, n, 15, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsl(-x, -y, phi)  # timeflip + reflect
    if ok:
        n = _put(words, segs, n, 15, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lsr(x, y, phi)
    if ok:
        n = _put(words, segs, n, 12, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsr(-x, y, -phi)
    if ok:
        n = _put(words, segs, n, 12, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lsr(x, -y, -phi)
    if ok:
        n = _put(words, segs, n, 13, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lsr(-x, -y, phi)
    if ok:
        n = _put(words, segs, n, 13, -t, -u, -v, 0.0, 0.0)
    return n


@njit(cache=True)
def _ccc(x, y, phi, words, segs, n):  # pragma: no cover - compiled
    ok, t, u, v = _lrl(x, y, phi)
    if ok:
        n = _put(words, segs, n, 0, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lrl(-x, y, -phi)
    if ok:
        n = _put(words, segs, n, 0, -t, -u, -v, 0.0, 0.0)
    ok, t, u, v = _lrl(x, -y, -phi)
    if ok:
        n = _put(words, segs, n, 1, t, u, v, 0.0, 0.0)
    ok, t, u, v = _lrl(-x, -y, phi)
    if ok:
        n = _put(words, segs, n, 1, -t, -u, -v, 0.0, 0.0)
    # backwards: the same words read from the goal
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    ok, t, u, v = _lrl(xb, yb, phi)
    if ok:
        n = _put(words, segs, n, 0, v, u, t, 0.0, 0.0)
    ok, t, u, v = _lrl(-xb, yb, -phi)
    if ok:
        n = _put(words, segs, n, 0, -v, -u, -t, 0.0, 0.0)
    ok, t, u, v = _lrl(xb, -yb, -phi)
    if ok:
        n = _put(words, segs, n, 1, v, u, t, 0.0, 0.0)
    ok, t, u, v = _lrl(-xb, -yb, phi)
    if ok:
        n = _put(words, segs, n, 1, -v, -u, -t, 0.0, 0.0)
    return n


@njit(cache=True)
def _cccc(x, y, phi, words, segs, n):  # pragma: no cover - compiled
    ok, t, u, v = _lrlr_a(x, y, phi)
    if ok:
        n = _put(words, segs, n, 2, t, u, -u, v, 0.0)
    ok, t, u, v = _lrlr_a(-x, y, -phi)
    if ok:
        n = _put(words, segs, n, 2, -t, -u, u, -v, 0.0)
    ok, t, u, v = _lrlr_a(x, -y, -phi)
    if ok:
        n = _put(words, segs, n, 3, t, u, -u, v, 0.0)
    ok, t, u, v = _lrlr_a(-x, -y, phi)
    if ok:
        n = _put(words, segs, n, 3, -t, -u, u, -v, 0.0)
    ok, t, u, v = _lrlr_b(x, y, phi)
    if ok:
        n = _put(words, segs, n, 2, t, u, u, v, 0.0)
    ok, t, u, v = _lrlr_b(-x, y, -phi)
    if ok:
        n = _put(words, segs, n, 2, -t, -u, -u, -v, 0.0)
    ok, t, u, v = _lrlr_b(x, -y, -phi)
    if ok:
        n = _put(words, segs, n, 3, t, u, u, v, 0.0)
    ok, t, u, v = _lrlr_b(-x, -y, phi)
    if ok:
        n = _put(words, segs, n, 3, -t, -u, -u, -v, 0.0)
    return n


@njit(cache=True)
def _ccsc(x, y, phi, words, segs, n):  # pragma: no cover - compiled
    h = _HALF_PI
    for base in range(2):  # 0: L R S L (8.9), 1: L R S R (8.10)
        w = 4 if base == 0 else 8
        fn_ok, t, u, v = _lrsl(x, y, phi) if base == 0 else _lrsr(x, y, phi)
        if fn_ok:
            n = _put(words, segs, n, w, t, -h, u, v, 0.0)
        fn_ok, t, u, v = _lrsl(-x, y, -phi) if base == 0 else _lrsr(-x, y, -phi)
        if fn_ok:
            n = _put(words, segs, n, w, -t, h, -u, -v, 0.0)
        fn_ok, t, u, v = _lrsl(x, -y, -phi) if base == 0 else _lrsr(x, -y, -phi)
        if fn_ok:
            n = _put(words, segs, n, w + 1, t, -h, u, v, 0.0)
        fn_ok, t, u, v = _lrsl(-x, -y, phi) if base == 0 else _lrsr(-x, -y, phi)
        if fn_ok:
            n = _put(words, segs, n, w + 1, -t, h, -u, -v, 0.0)
    # backwards: C S C C words read from the goal
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for base in range(2):  # 0: L S R L (words 6, 7), 1: R S R L (words 10, 11)
        w = 6 if base == 0 else 10
        fn_ok, t, u, v = _lrsl(xb, yb, phi) if base == 0 else _lrsr(xb, yb, phi)
        if fn_ok:
            n = _put(words, segs, n, w, v, u, -h, t, 0.0)
        fn_ok, t, u, v = _lrsl(-xb, yb, -phi) if base == 0 else _lrsr(-xb, yb, -phi)
        if fn_ok:
            n = _put(words, segs, n, w, -v, -u, h, -t, 0.0)
        fn_ok, t, u, v = _lrsl(xb, -yb, -phi) if base == 0 else _lrsr(xb, -yb, -phi)
        if fn_ok:
            n = _put(words, segs, n, w + 1, v, u, -h, t, 0.0)
        fn_ok, t, u, v = _lrsl(-xb, -yb, phi) if base == 0 else _lrsr(-xb, -yb, phi)
        if fn_ok:
            n = _put(words, segs, n, w + 1, -v, -u, h, -t, 0.0)
    return n


@njit(cache=True)
def _ccscc(x, y, phi, words, segs, n):  # pragma: no cover - compiled
    h = _HALF_PI
    ok, t, u, v = _lrslr(x, y, phi)
    if ok:
        n = _put(words, segs, n, 16, t, -h, u, -h, v)
    ok, t, u, v = _lrslr(-x, y, -phi)
    if ok:
        n = _put(words, segs, n, 16, -t, h, -u, h, -v)
    ok, t, u, v = _lrslr(x, -y, -phi)
    if ok:
        n = _put(words, segs, n, 17, t, -h, u, -h, v)
    ok, t, u, v = _lrslr(-x, -y, phi)
    if ok:
        n = _put(words, segs, n, 17, -t, h, -u, h, -v)
    return n


#: Most candidate paths one problem can have (8 per family block).
MAX_CANDIDATES = 48


@njit(cache=True)
def rs_candidates(x, y, phi):  # pragma: no cover - compiled
    """Every valid path from the origin (heading 0) to (x, y, phi), all in radius units.

    Returns (words (n,), segs (n, 5), lengths (n,)) with n <= MAX_CANDIDATES; ``segs`` are signed
    segment lengths (arc angles for C, distances for S; negative = reverse).
    """
    words = np.empty(MAX_CANDIDATES, dtype=np.int64)
    segs = np.zeros((MAX_CANDIDATES, 5))
    n = _csc(x, y, phi, words, segs, 0)
    n = _ccc(x, y, phi, words, segs, n)
    n = _cccc(x, y, phi, words, segs, n)
    n = _ccsc(x, y, phi, words, segs, n)
    n = _ccscc(x, y, phi, words, segs, n)
    lengths = np.empty(n)
    for k in range(n):
        s = 0.0
        for m in range(5):
            s += abs(segs[k, m])
        lengths[k] = s
    return words[:n], segs[:n], lengths


@njit(cache=True)
def rs_normalized(x, y, phi):  # pragma: no cover - compiled
    """The shortest path in radius units: (word, segs (5,), length); word -1 if none (never)."""
    words, segs, lengths = rs_candidates(x, y, phi)
    best = -1
    lmin = np.inf
    for k in range(len(lengths)):
        if lengths[k] < lmin:
            lmin = lengths[k]
            best = k
    if best < 0:
        return -1, np.zeros(5), np.inf
    return words[best], segs[best].copy(), lmin


@njit(cache=True)
def _sum3(ok, t, u, v, best, extra):  # pragma: no cover - compiled
    if ok:
        length = abs(t) + abs(u) + abs(v) + extra
        if length < best:
            return length
    return best


@njit(cache=True)
def rs_length(x, y, phi):  # pragma: no cover - compiled
    """Length of the shortest path in radius units (no arrays: for the search's heuristic)."""
    best = np.inf
    h = _HALF_PI
    xb = x * math.cos(phi) + y * math.sin(phi)
    yb = x * math.sin(phi) - y * math.cos(phi)
    for sx, sy, sp in ((1.0, 1.0, 1.0), (-1.0, 1.0, -1.0), (1.0, -1.0, -1.0), (-1.0, -1.0, 1.0)):
        a, b, p = sx * x, sy * y, sp * phi  # the four symmetries (timeflip, reflect, both)
        ab, bb = sx * xb, sy * yb
        ok, t, u, v = _lsl(a, b, p)
        best = _sum3(ok, t, u, v, best, 0.0)
        ok, t, u, v = _lsr(a, b, p)
        best = _sum3(ok, t, u, v, best, 0.0)
        ok, t, u, v = _lrl(a, b, p)
        best = _sum3(ok, t, u, v, best, 0.0)
        ok, t, u, v = _lrl(ab, bb, p)
        best = _sum3(ok, t, u, v, best, 0.0)
        ok, t, u, v = _lrlr_a(a, b, p)
        best = _sum3(ok, t, u, v, best, abs(u))
        ok, t, u, v = _lrlr_b(a, b, p)
        best = _sum3(ok, t, u, v, best, abs(u))
        ok, t, u, v = _lrsl(a, b, p)
        best = _sum3(ok, t, u, v, best, h)
        ok, t, u, v = _lrsr(a, b, p)
        best = _sum3(ok, t, u, v, best, h)
        ok, t, u, v = _lrsl(ab, bb, p)
        best = _sum3(ok, t, u, v, best, h)
        ok, t, u, v = _lrsr(ab, bb, p)
        best = _sum3(ok, t, u, v, best, h)
        ok, t, u, v = _lrslr(a, b, p)
        best = _sum3(ok, t, u, v, best, 2.0 * h)
    return best


@njit(cache=True)
def to_local(x0, y0, psi0, x1, y1, psi1, radius):  # pragma: no cover - compiled
    """Goal (x1, y1, psi1) in the start's frame, in radius units."""
    dx = x1 - x0
    dy = y1 - y0
    c = math.cos(psi0)
    s = math.sin(psi0)
    return (c * dx + s * dy) / radius, (-s * dx + c * dy) / radius, psi1 - psi0


@njit(cache=True)
def rs_distance(x0, y0, psi0, x1, y1, psi1, radius):  # pragma: no cover - compiled
    """Length [m] of the shortest Reeds-Shepp path between two poses at ``radius`` [m]."""
    x, y, phi = to_local(x0, y0, psi0, x1, y1, psi1, radius)
    return rs_length(x, y, phi) * radius


@njit(cache=True)
def rs_advance(x, y, psi, kind, s, radius):  # pragma: no cover - compiled
    """Pose after driving segment ``kind`` for signed length ``s`` (radius units)."""
    if kind == LEFT:
        return (
            x + radius * (math.sin(psi + s) - math.sin(psi)),
            y + radius * (math.cos(psi) - math.cos(psi + s)),
            psi + s,
        )
    if kind == RIGHT:
        return (
            x + radius * (math.sin(psi) - math.sin(psi - s)),
            y + radius * (math.cos(psi - s) - math.cos(psi)),
            psi - s,
        )
    if kind == STRAIGHT:
        return x + radius * s * math.cos(psi), y + radius * s * math.sin(psi), psi
    return x, y, psi


@njit(cache=True)
def rs_sample(x0, y0, psi0, word, segs, radius, step):  # pragma: no cover - compiled
    """Poses (k, 3) along a path from (x0, y0, psi0), at most ``step`` [m] apart, and gears (k,).

    ``gear[i]`` is the gear (+1/-1) in which the car drives from pose i-1 into pose i (``gear[0]``
    repeats ``gear[1]``), so the last pose of a run of one gear is the cusp where it stops.
    Zero-length segments are skipped; the last pose is the path's end exactly.
    """
    total = 0.0
    for m in range(5):
        total += abs(segs[m]) * radius
    cap = int(total / step) + 12
    out = np.empty((cap, 3))
    gear = np.empty(cap, dtype=np.int64)
    out[0, 0] = x0
    out[0, 1] = y0
    out[0, 2] = psi0
    gear[0] = 1
    k = 1
    x, y, psi = x0, y0, psi0
    for m in range(5):
        kind = WORDS[word, m]
        s = segs[m]
        if kind == NOP or abs(s) * radius < 1e-9:
            continue
        g = 1 if s > 0.0 else -1
        n = max(1, int(math.ceil(abs(s) * radius / step)))
        for q in range(1, n + 1):
            px, py, pp = rs_advance(x, y, psi, kind, s * q / n, radius)
            out[k, 0] = px
            out[k, 1] = py
            out[k, 2] = pp
            gear[k] = g
            k += 1
        x, y, psi = out[k - 1, 0], out[k - 1, 1], out[k - 1, 2]
    if k > 1:
        gear[0] = gear[1]
    return out[:k], gear[:k]


# ---- Python wrappers ----


def distance(start: ArrayLike, goal: ArrayLike, radius: float) -> float:
    """Shortest Reeds-Shepp length [m] between poses (x, y, psi) [m, m, rad] at ``radius`` [m]."""
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    return float(rs_distance(s[0], s[1], s[2], g[0], g[1], g[2], float(radius)))


def shortest_path(
    start: ArrayLike, goal: ArrayLike, radius: float
) -> tuple[str, NDArray[np.float64], float]:
    """(word as letters like "LRSL", signed segment lengths [m] (5,), total length [m])."""
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    x, y, phi = to_local(s[0], s[1], s[2], g[0], g[1], g[2], float(radius))
    word, segs, length = rs_normalized(x, y, phi)
    letters = "".join(" LSR"[k] for k in WORDS[word] if k != NOP)
    return letters, segs * radius, float(length * radius)


def sample_path(
    start: ArrayLike, goal: ArrayLike, radius: float, step: float = 0.1
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The shortest path from ``start`` to ``goal`` as poses (k, 3) <= ``step`` [m] apart, gears."""
    s = np.asarray(start, dtype=float)
    g = np.asarray(goal, dtype=float)
    x, y, phi = to_local(s[0], s[1], s[2], g[0], g[1], g[2], float(radius))
    word, segs, _length = rs_normalized(x, y, phi)
    return rs_sample(s[0], s[1], s[2], word, segs, float(radius), float(step))
