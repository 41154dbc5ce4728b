"""Procedural chairs: many frame sub-types, back styles, seats and arms, one watertight mesh each.

Pose (../../shared/DESIGN.md): Y up, the chair's front (the side one sits down from) faces +Z,
the backrest is toward -Z, the chair is symmetric about x = 0. Units before normalization are
metre-like (a dining chair's seat is ~0.45 high); ``parts.assemble`` unions the parts and
normalizes the result (bounding-box centre at the origin, bounding-box diagonal 1).

``generate(seed, subtype=None)`` is deterministic in ``seed``. The sub-type (frame family) is drawn
uniformly from ``SUBTYPES`` unless given; every other option (seat, back, arms, legs, stretchers,
proportions, recline, curvature) is drawn per sub-type so that combinations stay realistic.

Most curved parts are built in a "ribbon" frame (``_Ribbon``): local coordinates (x across,
s = arc length along a spine curve in the y-z plane, w = offset toward the sitter), with an
optional sideways bend of radius R(s) that curls the edges toward the sitter. A subdivided,
optionally rounded box in those coordinates mapped through the ribbon gives flat or bent slabs,
slats, rails, cushions and moulded shells; rods sampled along it give spindles and posts.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from . import parts as P

SUBTYPES: tuple[str, ...] = (
    "four_leg",  # dining / side / kitchen chair: wooden or metal legs, many back styles
    "windsor",  # saddle seat, splayed turned legs, spindle back under a bow or comb
    "office",  # swivel chair: five-star base on casters, gas column, padded seat and back
    "pedestal",  # tulip / pedestal base (disk, cross or plate) under a shell or padded seat
    "sled",  # bent-tube sled runners under the seat, sometimes rising into back posts
    "cantilever",  # one bent tube per side (C / arc / Z), Cesca-style, no back legs
    "bar_stool",  # tall seat with a low back and a foot rest (legs or pedestal)
    "lounge",  # low, wide, reclined, thick cushions on wooden legs, tube sled or X frame
    "club",  # blocky upholstered armchair / small sofa
)

MIN_T = 0.016  # minimum part thickness (before normalization, ~1 m tall chair)


# ----------------------------------------------------------------------------------------------
# geometry helpers (generic; candidates for parts.py)
# ----------------------------------------------------------------------------------------------


def _mesh(v, f) -> trimesh.Trimesh:
    m = trimesh.Trimesh(np.asarray(v, float), np.asarray(f, np.int64), process=False)
    if m.volume < 0:
        m.invert()
    return m


def _ticks(lo, hi, r, nmid, nband):
    if r <= 0:
        return np.linspace(lo, hi, max(1, nmid) + 1)
    band = r * np.tan(np.linspace(0.0, np.pi / 4, nband + 1))
    low = (lo + r) - band[::-1]
    high = (hi - r) + band
    mid = np.linspace(lo + r, hi - r, max(1, nmid) + 1)[1:-1]
    return np.concatenate([low, mid, high])


def _grid_box(lo, hi, r=0.0, n=(1, 1, 1), nband=3):
    """Vertices and faces of a closed box [lo, hi] whose faces are subdivided grids (``n`` cells
    per axis on the flat part) and whose edges are rounded with per-axis radius ``r`` (0 = sharp
    along that axis). The grid lets a smooth warp bend it into slats, shells and cushions."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    ext = hi - lo
    r = np.minimum(np.broadcast_to(np.asarray(r, float), (3,)), 0.45 * ext)
    r = np.where(r < 1e-4, 0.0, r)
    n = np.broadcast_to(np.asarray(n, int), (3,))
    ticks = [_ticks(lo[a], hi[a], r[a], int(n[a]), nband) for a in range(3)]
    sh = tuple(len(t) for t in ticks)
    idx = np.arange(int(np.prod(sh))).reshape(sh)
    quads = []
    for axis in range(3):
        base = -1.0 if axis == 1 else 1.0  # sign of (u x v) . axis for the remaining axes (u < v)
        for side, out in ((0, -1.0), (-1, 1.0)):
            sl = [slice(None)] * 3
            sl[axis] = side
            g = idx[tuple(sl)]
            q = np.stack([g[:-1, :-1], g[1:, :-1], g[1:, 1:], g[:-1, 1:]], -1).reshape(-1, 4)
            quads.append(q if base * out > 0 else q[:, ::-1])
    q = np.concatenate(quads)
    f = np.concatenate([q[:, [0, 1, 2]], q[:, [0, 2, 3]]])
    used, inv = np.unique(f, return_inverse=True)
    f = inv.reshape(-1, 3)
    i, j, k = np.unravel_index(used, sh)
    v = np.column_stack([ticks[0][i], ticks[1][j], ticks[2][k]])
    if r.max() > 0:
        inner = np.clip(v, lo + r, hi - r)
        d = v - inner
        rr = np.where(r > 0, r, 1.0)
        e = np.where(r > 0, d / rr, 0.0)
        # square -> disc radial map (max-norm to Euclidean norm): on faces whose own axis is
        # rounded it projects onto the rounded edge; on flat caps it fans the corner cells
        nrm = np.linalg.norm(e, axis=1, keepdims=True)
        inf = np.abs(e).max(axis=1, keepdims=True)
        rounded = inner + np.where(r > 0, rr * e * inf / np.maximum(nrm, 1e-12), d)
        v = np.where(nrm > 1e-12, rounded, v)
    return v, f


def _block(lo, hi, r=0.0, n=(1, 1, 1), warp=None, nband=3) -> trimesh.Trimesh:
    """A (rounded, subdivided) box, optionally pushed through ``warp`` ((N, 3) -> (N, 3))."""
    v, f = _grid_box(lo, hi, r, n, nband)
    if warp is not None:
        v = warp(v)
    return _mesh(v, f)


def _cushion(size, center, r, crown=0.0, n=(4, 1, 4), rot=None) -> trimesh.Trimesh:
    """Upholstered cushion: a box of ``size`` rounded by ``r`` on every edge, its top face domed
    by ``crown`` (a pillow), centred at ``center`` and optionally rotated."""
    size = np.asarray(size, float)
    h = size / 2

    def warp(v):
        v = v.copy()
        if crown > 0:
            fx = np.clip(1 - (v[:, 0] / h[0]) ** 2, 0, 1)
            fz = np.clip(1 - (v[:, 2] / h[2]) ** 2, 0, 1)
            v[:, 1] += crown * fx * fz * (v[:, 1] + h[1]) / (2 * h[1])
        if rot is not None:
            v = v @ np.asarray(rot).T
        return v + np.asarray(center, float)

    return _block(-h, h, r, n, warp)


def _fillet(points, radius, n=5, closed=False):
    """Round the corners of a polyline with circular arcs of ``radius`` (shrunk where segments are
    short), ``n`` points per arc; for tube frames bent from one piece."""
    p = np.asarray(points, float)
    m = len(p)
    out = []
    for i in range(m):
        if not closed and (i == 0 or i == m - 1):
            out.append(p[i])
            continue
        a, b, c = p[i - 1], p[i], p[(i + 1) % m]
        u1, u2 = a - b, c - b
        l1, l2 = np.linalg.norm(u1), np.linalg.norm(u2)
        u1, u2 = u1 / l1, u2 / l2
        cosang = float(np.clip(np.dot(u1, u2), -1, 1))
        ang = math.acos(cosang)
        if ang > math.radians(175) or radius <= 0:
            out.append(b)
            continue
        d = radius / math.tan(ang / 2)
        d = min(d, 0.45 * l1, 0.45 * l2)
        r = d * math.tan(ang / 2)
        bis = u1 + u2
        bis /= np.linalg.norm(bis)
        o = b + bis * (r / math.sin(ang / 2))
        p1, p2 = b + u1 * d, b + u2 * d
        v1, v2 = p1 - o, p2 - o
        th = math.acos(float(np.clip(np.dot(v1, v2) / (np.linalg.norm(v1) * np.linalg.norm(v2)), -1, 1)))
        for t in np.linspace(0, 1, n):  # slerp
            if th < 1e-6:
                q = v1
            else:
                q = (math.sin((1 - t) * th) * v1 + math.sin(t * th) * v2) / math.sin(th)
            out.append(o + q)
    return np.array(out)


def _resample(path, step):
    """Insert points so that no polyline segment is longer than ``step``."""
    path = np.asarray(path, float)
    out = [path[0]]
    for a, b in zip(path[:-1], path[1:]):
        k = max(1, int(math.ceil(np.linalg.norm(b - a) / step)))
        for t in np.linspace(0, 1, k + 1)[1:]:
            out.append(a + (b - a) * t)
    return np.array(out)


def _loop_tube(path, radius, sections=12) -> trimesh.Trimesh:
    """Tube of ``radius`` around a closed polyline (a ring, a foot rest, a frame loop); the
    parallel-transport twist is spread around the loop so the surface closes up (a torus-like
    watertight solid)."""
    path = np.asarray(path, float)
    k = len(path)
    t = np.roll(path, -1, 0) - np.roll(path, 1, 0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    ref = np.array([0.0, 1.0, 0.0]) if abs(t[0][1]) < 0.9 else np.array([1.0, 0.0, 0.0])
    n0 = np.cross(t[0], ref)
    n0 /= np.linalg.norm(n0)
    normals = [n0]
    n = n0
    for i in range(1, k + 1):
        ti = t[i % k]
        n = n - np.dot(n, ti) * ti
        n /= np.linalg.norm(n)
        normals.append(n)
    # twist mismatch after going round once
    nend = normals[-1]
    b0 = np.cross(t[0], n0)
    twist = math.atan2(float(np.dot(nend, b0)), float(np.dot(nend, n0)))
    ang = np.linspace(0, 2 * np.pi, sections, endpoint=False)
    verts = []
    for i in range(k):
        ti, ni = t[i], normals[i]
        bi = np.cross(ti, ni)
        a = -twist * i / k
        nr = math.cos(a) * ni + math.sin(a) * bi
        br = np.cross(ti, nr)
        verts.append(path[i] + radius * (np.cos(ang)[:, None] * nr + np.sin(ang)[:, None] * br))
    verts = np.vstack(verts)
    faces = []
    for i in range(k):
        a0, a1 = i * sections, ((i + 1) % k) * sections
        for j in range(sections):
            j1 = (j + 1) % sections
            faces.append((a0 + j, a1 + j, a1 + j1))
            faces.append((a0 + j, a1 + j1, a0 + j1))
    return _mesh(verts, faces)


def _sweep_rect(path, half_w, half_d, r=0.0, closed_ends=True, ref=(1.0, 0.0, 0.0)) -> trimesh.Trimesh:
    """Sweep a (rounded) rectangle ``2 half_w`` (along world x where possible) by ``2 half_d``
    along a polyline: square wooden posts, flat steel bars."""
    path = np.asarray(path, float)
    prof = _rrect(half_w, half_d, r)
    t = np.gradient(path, axis=0)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    ref = np.asarray(ref, float)
    n = ref - np.dot(ref, t[0]) * t[0]
    if np.linalg.norm(n) < 1e-6:
        n = np.array([0.0, 0.0, 1.0]) - t[0][2] * t[0]
    n /= np.linalg.norm(n)
    rings = []
    for i in range(len(path)):
        if i > 0:
            n = n - np.dot(n, t[i]) * t[i]
            n /= np.linalg.norm(n)
        b = np.cross(t[i], n)
        rings.append(path[i] + prof[:, :1] * n + prof[:, 1:] * b)
    return P._loft_rings(rings, closed_ends)


def _rrect(hw, hd, r=0.0, n=3):
    """(M, 2) counter-clockwise rounded rectangle outline."""
    r = min(r, 0.95 * hw, 0.95 * hd)
    if r <= 1e-4:
        return np.array([(hw, hd), (-hw, hd), (-hw, -hd), (hw, -hd)], float)
    pts = []
    for cx, cy, a0 in ((hw - r, hd - r, 0), (-hw + r, hd - r, 90), (-hw + r, -hd + r, 180), (hw - r, -hd + r, 270)):
        for t in np.linspace(math.radians(a0), math.radians(a0 + 90), n):
            pts.append((cx + r * math.cos(t), cy + r * math.sin(t)))
    return np.array(pts)


def _square_leg(p_top, p_bot, a_top, a_bot, r=0.0) -> trimesh.Trimesh:
    """Straight or tapered leg of square section (horizontal sections), half sizes a_top/a_bot."""
    p_top, p_bot = np.asarray(p_top, float), np.asarray(p_bot, float)
    rings = []
    for p, a in ((p_bot, a_bot), (p_top, a_top)):
        pr = _rrect(a, a, r * a / max(a_top, a_bot))
        rings.append(np.column_stack([p[0] + pr[:, 0], np.full(len(pr), p[1]), p[2] - pr[:, 1]]))
    return P.loft(rings)


def _turned(p_bot, p_top, radius, profile=None, sections=12) -> trimesh.Trimesh:
    """Lathe-turned spindle/leg between two points: a tube whose radius follows a bead profile."""
    if profile is None:
        profile = ((0.0, 0.72), (0.12, 0.82), (0.38, 1.0), (0.45, 0.78), (0.52, 1.06),
                   (0.6, 0.8), (0.86, 0.92), (1.0, 0.8))
    prof = np.asarray(profile, float)
    p_bot, p_top = np.asarray(p_bot, float), np.asarray(p_top, float)
    path = p_bot + prof[:, :1] * (p_top - p_bot)
    return P.tube(path, np.maximum(radius * prof[:, 1], MIN_T / 2), sections=sections)


def _rod(p0, p1, r, sections=12) -> trimesh.Trimesh:
    return P.cylinder(max(r, MIN_T / 2), p0, p1, sections)


def _beam(p0, p1, hw0, hh0, hw1=None, hh1=None, up=(0.0, 1.0, 0.0), r=0.0) -> trimesh.Trimesh:
    """Straight (tapered) bar of rounded-rectangle section from p0 to p1: half width ``hw``
    sideways (perpendicular to the bar and to ``up``), half height ``hh`` toward ``up``."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    hw1 = hw0 if hw1 is None else hw1
    hh1 = hh0 if hh1 is None else hh1
    ax = (p1 - p0) / np.linalg.norm(p1 - p0)
    side = np.cross(ax, np.asarray(up, float))
    if np.linalg.norm(side) < 1e-6:
        side = np.cross(ax, [1.0, 0.0, 0.0])
    side /= np.linalg.norm(side)
    upv = np.cross(side, ax)
    rings = []
    for p, hw, hh in ((p0, hw0, hh0), (p1, hw1, hh1)):
        pr = _rrect(hw, hh, min(r, 0.9 * hw, 0.9 * hh))
        rings.append(p + pr[:, :1] * side + pr[:, 1:] * upv)
    return P.loft(rings)


def _disc(radius, y0, y1, x=0.0, z=0.0, edge=0.004, sections=32) -> trimesh.Trimesh:
    """Horizontal disc (base plate, round seat) with slightly rounded rims."""
    e = min(edge, (y1 - y0) * 0.35, radius * 0.3)
    ys = [y0, y0 + e, y1 - e, y1]
    rs = [radius - e, radius, radius, radius - e]
    return P.tube([(x, y, z) for y in ys], rs, sections=sections)


class _Ribbon:
    """Local (x, s, w) -> world. ``s`` is arc length along a spine in the y-z plane made of
    constant-curvature pieces ``segs`` = [(length, turn_degrees), ...] starting at ``start`` =
    (y, z) with direction angle ``phi0`` (degrees; 0 = straight up, 90 = toward -Z, so a back
    reclined by a has phi0 = a and a seat going backward has phi0 = 90); ``w`` is the offset along
    the sitter-side normal N = (0, sin phi, cos phi); ``x`` runs across. ``bend`` (a radius, or a
    function of s, None = flat) bends the surface sideways about the spine, edges toward +w;
    ``widen`` (a function of s) scales x."""

    def __init__(self, start, phi0, segs=(), bend=None, widen=None):
        self.start = (float(start[0]), float(start[1]))
        self.phi0 = math.radians(phi0)
        self.bend, self.widen = bend, widen
        self.S, self.Y, self.Z, self.PHI, self.K = [0.0], [self.start[0]], [self.start[1]], [self.phi0], []
        for length, turn in segs:
            k = math.radians(turn) / length
            y, z, ph = self._arc(self.Y[-1], self.Z[-1], self.PHI[-1], k, length)
            self.K.append(k)
            self.S.append(self.S[-1] + length)
            self.Y.append(y)
            self.Z.append(z)
            self.PHI.append(ph)
        self.length = self.S[-1]

    @staticmethod
    def _arc(y0, z0, ph0, k, s):
        if abs(k) < 1e-9:
            return y0 + s * np.cos(ph0), z0 - s * np.sin(ph0), ph0 + 0 * s
        ph = ph0 + k * s
        return y0 + (np.sin(ph) - np.sin(ph0)) / k, z0 + (np.cos(ph) - np.cos(ph0)) / k, ph

    def spine(self, s):
        """(y, z, phi) arrays at arc lengths ``s`` (straight extrapolation beyond both ends)."""
        s = np.asarray(s, float)
        y = np.empty_like(s)
        z = np.empty_like(s)
        ph = np.empty_like(s)
        nseg = len(self.K)
        seg = np.clip(np.searchsorted(self.S, s, side="right") - 1, 0, max(nseg - 1, 0))
        before, after = s < 0, s > self.length
        for i in range(max(nseg, 1)):
            m = (seg == i) & ~before & ~after
            if nseg == 0:
                m = ~before & ~after
                yy, zz, pp = self._arc(self.Y[0], self.Z[0], self.PHI[0], 0.0, s[m])
            else:
                yy, zz, pp = self._arc(self.Y[i], self.Z[i], self.PHI[i], self.K[i], s[m] - self.S[i])
            y[m], z[m], ph[m] = yy, zz, pp
        if before.any():
            yy, zz, pp = self._arc(self.Y[0], self.Z[0], self.PHI[0], 0.0, s[before])
            y[before], z[before], ph[before] = yy, zz, pp
        if after.any():
            yy, zz, pp = self._arc(self.Y[-1], self.Z[-1], self.PHI[-1], 0.0, s[after] - self.length)
            y[after], z[after], ph[after] = yy, zz, pp
        return y, z, ph

    def __call__(self, local):
        local = np.asarray(local, float)
        x, s, w = local[:, 0], local[:, 1], local[:, 2]
        y, z, ph = self.spine(s)
        if self.widen is not None:
            x = x * self.widen(s)
        if self.bend is None:
            X, Wn = x, w
        else:
            R = np.broadcast_to(np.asarray(self.bend(s) if callable(self.bend) else self.bend, float), x.shape)
            flat = ~(np.abs(R) < 50.0)
            Rs = np.where(flat, 1.0, R)
            X = np.where(flat, x, (Rs - w) * np.sin(x / Rs))
            Wn = np.where(flat, w, Rs - (Rs - w) * np.cos(x / Rs))
        return np.column_stack([X, y + Wn * np.sin(ph), z + Wn * np.cos(ph)])

    def point(self, x, s, w=0.0):
        return self(np.array([[x, s, w]], float))[0]

    def s_at_height(self, y_target, x=0.0, w=0.0):
        """Arc length where the spine (at x, w) reaches height ``y_target`` (bisection)."""
        lo, hi = -1.0, self.length + 1.0
        for _ in range(40):
            mid = (lo + hi) / 2
            if self.point(x, mid, w)[1] < y_target:
                lo = mid
            else:
                hi = mid
        return (lo + hi) / 2

    def box(self, x0, x1, s0, s1, w0, w1, r=0.0, step=0.035, nband=3):
        """A (rounded) slab occupying [x0, x1] x [s0, s1] x [w0, w1] in ribbon coordinates."""
        nx = 1 if (self.bend is None and self.widen is None) else max(1, int(math.ceil((x1 - x0) / step)))
        curved = any(abs(k) > 1e-9 for k in self.K) or self.widen is not None or callable(self.bend)
        ns = max(1, int(math.ceil((s1 - s0) / step))) if curved else 1
        return _block((x0, s0, w0), (x1, s1, w1), r, (nx, ns, 1), self, nband)

    def rod(self, x, s0, s1, w, radius, step=0.04, sections=10, radii=None):
        """A round rod following the ribbon at fixed (x, w) from s0 to s1."""
        k = max(1, int(math.ceil(abs(s1 - s0) / step)))
        s = np.linspace(s0, s1, k + 1)
        path = self(np.column_stack([np.full_like(s, x), s, np.full_like(s, w)]))
        return P.tube(path, radius if radii is None else radii(np.linspace(0, 1, k + 1)), sections=sections)

    def path(self, xs, ss, ws):
        n = max(np.size(xs), np.size(ss), np.size(ws))
        return self(np.column_stack([np.broadcast_to(xs, n), np.broadcast_to(ss, n), np.broadcast_to(ws, n)]))


# ----------------------------------------------------------------------------------------------
# sampling context
# ----------------------------------------------------------------------------------------------


class _B(P.Draws):
    """Random draws (recorded into ``params``) and the growing list of parts."""

    def pair(self, *meshes):
        """Add side parts built on the +x side together with their mirror images."""
        for m in meshes:
            if m is not None:
                self.parts.append(m)
                self.parts.append(P.mirror_x(m))


# ----------------------------------------------------------------------------------------------
# shared chair components
# ----------------------------------------------------------------------------------------------


def _seat(b, kind, H, W, D, t, taper=0.0, rc=0.03, z0=0.0, cushion=None, crown=0.0, bend=0.8):
    """Seat whose top is at height H, centred at z0; returns underside height function y(x, z).

    kind: 'board' (flat slab, rounded corners, front wider by ``taper``), 'padded' (thin board +
    upholstered cushion of thickness ``cushion``), 'dished' (slab bent sideways with radius
    ``bend``), 'cushion' (one thick upholstered block), 'round' (disc of diameter W)."""
    if kind == "round":
        R, e = W / 2, min(0.012, t * 0.35)
        ys = [H - t, H - t + e * 0.3, H - t + e, H - e, H - e * 0.3, H]
        rs = [R - e, R - e * 0.3, R, R, R - e * 0.3, R - e]
        b.add(P.tube([(0, y, z0) for y in ys], rs, sections=40))
        return lambda x, z: H - t
    if kind == "dished":
        rib = _Ribbon((H, z0 + D / 2), 90, [(D, 0)], bend=bend,
                      widen=(lambda s: 1 + taper * (0.5 - s / D)) if taper else None)
        b.add(rib.box(-W / 2, W / 2, 0, D, -t, 0, r=(rc, rc, min(0.006, t * 0.3)), step=0.05))
        return lambda x, z: float(rib.point(x, z0 + D / 2 - z, -t)[1])

    def tap(v):
        v = v.copy()
        v[:, 0] *= 1 + taper * ((v[:, 2] - z0) / D)
        return v

    if kind == "cushion":
        ry = min(0.03, t * 0.45)
        b.add(_block((-W / 2, H - t, z0 - D / 2), (W / 2, H, z0 + D / 2), (rc, ry, rc), (3, 1, 3),
                     lambda v: _crown(tap(v), H - t, H, W / 2, D / 2, z0, crown)))
        rcx, rcz = min(rc, 0.45 * W), min(rc, 0.45 * D)

        def under(x, z):  # the rounded rims lift the underside toward the edges (a pillow)
            hx = W / 2 * (1 + taper * ((z - z0) / D))
            ex = max(abs(x) - (hx - rcx), 0.0) / rcx
            ez = max(abs(z - z0) - (D / 2 - rcz), 0.0) / rcz
            e2 = min(ex * ex + ez * ez, 1.0)
            return H - t + ry * (1 - math.sqrt(1 - e2))

        return under
    board = t if kind == "board" else max(MIN_T, min(0.025, t * 0.4))
    b.add(_block((-W / 2, H - t, z0 - D / 2), (W / 2, H - t + board, z0 + D / 2),
                 (rc, min(0.005, board * 0.3), rc), (1, 1, 1), tap))
    if kind == "padded":
        c = cushion if cushion is not None else t - board
        ins = 0.008
        b.add(_block((-W / 2 + ins, H - c - 0.004, z0 - D / 2 + ins), (W / 2 - ins, H, z0 + D / 2 - ins * 0.5),
                     (max(rc - ins, 0.01), min(0.02, c * 0.45), max(rc - ins, 0.01)), (3, 1, 3),
                     lambda v: _crown(tap(v), H - c, H, W / 2, D / 2, z0, crown)))
    return lambda x, z: H - t


def _crown(v, y0, y1, hx, hz, z0, crown):
    if crown <= 0:
        return v
    v = v.copy()
    fx = np.clip(1 - (v[:, 0] / hx) ** 2, 0, 1)
    fz = np.clip(1 - ((v[:, 2] - z0) / hz) ** 2, 0, 1)
    v[:, 1] += crown * fx * fz * np.clip((v[:, 1] - y0) / (y1 - y0), 0, 1)
    return v


def _leg(style, top, bot, a):
    """One leg from ``top`` to ``bot`` with half-thickness ``a`` at the top."""
    if style in ("square",):
        return _square_leg(top, bot, a, a, r=0.25 * a)
    if style == "tapered_square":
        return _square_leg(top, bot, a, max(MIN_T / 2, 0.6 * a), r=0.2 * a)
    if style == "turned":
        return _turned(bot, top, a)
    if style in ("tapered_round", "splayed"):
        return P.frustum(max(MIN_T / 2, 0.58 * a), a, bot, top, 14)
    return P.cylinder(a, bot, top, 14)  # round (metal or dowel)


def _lerp_h(top, bot, y):
    """Point at height y on the straight segment bot-top."""
    top, bot = np.asarray(top, float), np.asarray(bot, float)
    t = (y - bot[1]) / (top[1] - bot[1])
    return bot + t * (top - bot)


def _stretchers(b, kind, legs, y, r, square=False):
    """Rungs between the four legs (given as (top, bottom) of front-right and rear-right legs;
    the left ones are mirrors): 'H', 'box', 'sides', 'front_sides', 'ring' (a foot ring)."""
    (ft, fb), (rt, rb) = legs
    f = _lerp_h(ft, fb, y)
    k = _lerp_h(rt, rb, y)
    fl, kl = f * [-1, 1, 1], k * [-1, 1, 1]

    def bar(p, q):
        if square:
            return _sweep_rect([p, q], r, r * 1.3, r * 0.3)
        return _rod(p, q, r)

    if kind == "ring":  # through the four legs, just outside their axes
        pts = [p + np.sign(p * [1, 0, 1]) * [r * 0.2, 0, r * 0.2] for p in (f, fl, kl, k)]
        b.add(_loop_tube(_fillet(pts, 0.05, 5, closed=True), r))
        return y
    if kind in ("H", "box", "sides", "front_sides"):
        b.pair(bar(f, k))
    if kind == "H":
        mid, midl = (f + k) / 2, (fl + kl) / 2
        b.add(bar(mid, midl))
    if kind == "box":
        b.add(bar(f, fl), bar(k, kl))
    if kind == "front_sides":
        f2 = _lerp_h(ft, fb, y + 0.06)
        b.add(bar(f2, f2 * [-1, 1, 1]))
    return y


def _back(b, rib, style, hw, s_lo, s_hi, posts="own", post_r=0.014, square=False, t=0.02,
          pad=False, prefix="back", post_from=None):
    """Back rest on ribbon ``rib`` between arc lengths s_lo (at the seat) and s_hi (the top),
    half width hw. posts: 'own' (build side posts), 'given' (posts already exist at x = +-hw),
    'none'. Styles: panel, slats_h, slats_v, spindle, frame, cross."""
    L = s_hi - s_lo
    t = max(t, MIN_T)
    needs = style in ("slats_h", "frame", "cross")
    if needs and posts == "none":
        posts = "own"
    if posts == "own":
        s0 = s_lo - 0.03 if post_from is None else post_from
        k = max(2, int(math.ceil((s_hi - s0) / 0.04)))
        path = rib.path(hw, np.linspace(s0, s_hi + 0.01, k), 0.0)
        if square:
            b.pair(_sweep_rect(path, post_r, post_r * 1.15, post_r * 0.3))
        else:
            b.pair(P.tube(path, post_r, sections=12))
    has_posts = posts != "none"
    inner = hw - post_r * 0.4 if has_posts else hw
    rr = lambda h: (0.0, min(0.006, h * 0.3), min(0.005, t * 0.3))  # noqa: E731

    def rail(s0, s1, tt=t):
        return rib.box(-inner, inner, s0, s1, -tt / 2, tt / 2, r=rr(s1 - s0))

    top_h = b.u(prefix + "_rail_h", 0.045, 0.1)
    if style == "panel":
        if has_posts and b.flag(prefix + "_splat", 0.6):
            ph = b.u(prefix + "_panel_frac", 0.3, 0.85) * L
            s0 = s_hi - ph
        else:
            s0 = s_lo - 0.02
        if pad:
            tt = b.u(prefix + "_pad_t", 0.04, 0.075)
            rc = b.u(prefix + "_corner", 0.02, 0.08)
            b.add(rib.box(-inner, inner, s0, s_hi, -tt / 2, tt / 2, r=(rc, rc, tt * 0.4)))
        else:
            rc = b.u(prefix + "_corner", 0.0, 0.1) if not has_posts else 0.0
            b.add(rib.box(-inner, inner, s0, s_hi, -t / 2, t / 2, r=(rc, rc, min(0.005, t * 0.3))))
    elif style == "slats_h":
        n = b.i(prefix + "_slats", 2, 5)
        hs = b.u(prefix + "_slat_h", 0.03, 0.075)
        lowest = s_lo + L * b.u(prefix + "_slat_low", 0.15, 0.6)
        b.add(rail(s_hi - top_h, s_hi))
        avail = s_hi - top_h - lowest
        while n > 1 and (avail - (n - 1) * hs) / (n - 1) < 0.02:
            n -= 1
        if n > 1:
            gap = (avail - (n - 1) * hs) / (n - 1)
            for k in range(1, n):
                st = s_hi - top_h - k * gap - (k - 1) * hs
                b.add(rail(st - hs, st))
    elif style == "slats_v":
        gap = b.u(prefix + "_gap", 0.0, 0.12) * (1 if has_posts else 0)
        s_b = s_lo + gap
        bh = b.u(prefix + "_bot_h", 0.03, 0.06)
        b.add(rail(s_hi - top_h, s_hi))
        if gap > 0.01:
            b.add(rail(s_b, s_b + bh))
        else:
            s_b = s_lo - 0.03
        n = b.i(prefix + "_slats", 2, 6)
        sw = b.u(prefix + "_slat_w", 0.02, 0.06)
        xs = np.linspace(-inner, inner, n + 2)[1:-1] if n > 1 else [0.0]
        if not has_posts:
            xs = np.linspace(-inner + sw / 2, inner - sw / 2, n)
        for x in xs:
            ts = max(t * 0.4, MIN_T / 2)
            b.add(rib.box(x - sw / 2, x + sw / 2, s_b + 0.005, s_hi - top_h + 0.005, -ts, ts,
                          r=(min(0.005, sw * 0.3), 0, min(0.004, t * 0.3))))
    elif style == "spindle":
        b.add(rail(s_hi - top_h, s_hi, max(t, 0.025)))
        n = b.i(prefix + "_spindles", 4, 9)
        r = b.u(prefix + "_spindle_r", 0.0085, 0.011)
        xs = np.linspace(-inner, inner, n + 2)[1:-1]
        for x in xs:
            b.add(rib.rod(x, s_lo - 0.03, s_hi - top_h / 2, 0.0, r))
    elif style == "caned":
        gap = b.u(prefix + "_gap", 0.0, 0.05)
        bh = b.u(prefix + "_bot_h", 0.03, 0.05)
        b.add(rail(s_hi - top_h, s_hi, max(t, 0.022)))
        b.add(rail(s_lo + gap, s_lo + gap + bh, max(t, 0.022)))
        b.add(rib.box(-inner + 0.0023, inner - 0.0023, s_lo + gap + bh - 0.005, s_hi - top_h + 0.005, -MIN_T / 2, MIN_T / 2))
    elif style in ("frame", "cross"):
        b.add(rail(s_hi - top_h, s_hi))
        gap = b.u(prefix + "_gap", 0.03, 0.14)
        bh = b.u(prefix + "_bot_h", 0.025, 0.05)
        b.add(rail(s_lo + gap, s_lo + gap + bh))
        if style == "cross":
            r = b.u(prefix + "_cross_r", 0.009, 0.012)
            k = 12
            s_a, s_b = s_lo + gap + bh / 2, s_hi - top_h / 2
            path = rib.path(np.linspace(-inner, inner, k), np.linspace(s_a, s_b, k), 0.0)
            b.pair(P.tube(path, r, sections=10))
        elif b.flag(prefix + "_mid_rail", 0.35):
            m = (s_lo + gap + bh + s_hi - top_h) / 2
            b.add(rail(m - bh / 2, m + bh / 2))
    return has_posts


def _back_ribbon(start, recline, length, lumbar=0.0, bend=None, widen=None):
    return _Ribbon(start, recline, [(length * 0.45, 0.0), (length * 0.55, lumbar)], bend=bend, widen=widen)


def _pick_bend(b, name, p_flat, lo, hi):
    return None if b.flag(name + "_flat", p_flat) else b.u(name, lo, hi)


def _shell(b, H, W, D, recline, back_len, bend_seat, bend_back, back_w=None, t=0.02, tilt=4.0,
           rb=0.09, z_front=None, corner=0.05, prefix="shell"):
    """Moulded one-piece seat + back (plywood/plastic shell). Returns the ribbon (s = 0 at the
    seat front) and the arc length where the back begins."""
    z_front = D / 2 if z_front is None else z_front
    back_w = W if back_w is None else back_w
    turn = -(90 + tilt - recline)
    lbend = rb * abs(math.radians(turn))
    ls = max(0.1, D - rb)
    segs = [(ls, 0.0), (lbend, turn), (back_len, 0.0)]
    s_b0, s_b1 = ls, ls + lbend
    kb = 1.0 / bend_seat if bend_seat else 0.0
    kk = 1.0 / bend_back if bend_back else 0.0

    def smooth(s):
        return np.clip((s - s_b0) / (s_b1 - s_b0 + 0.1), 0, 1) ** 2 * (3 - 2 * np.clip((s - s_b0) / (s_b1 - s_b0 + 0.1), 0, 1))

    def bend(s):
        k = kb + (kk - kb) * smooth(s)
        return np.where(np.abs(k) > 1e-3, 1.0 / np.where(np.abs(k) > 1e-3, k, 1.0), 1e9)

    def widen(s):
        return 1.0 + (back_w / W - 1.0) * smooth(s)

    rib = _Ribbon((H, z_front), 90 + tilt, segs, bend=bend, widen=widen)
    L = rib.length
    b.add(rib.box(-W / 2, W / 2, 0, L, -t, 0, r=(corner, corner, 0.0), step=0.026))
    return rib, s_b1


# ----------------------------------------------------------------------------------------------
# sub-types
# ----------------------------------------------------------------------------------------------


def _arms_on_posts(b, H, front, back_pt, ya, aw, at, post_r, square, front_post=True):
    """Wooden/metal arm: a rest from above the front post back to the back post, plus the front
    post from the seat up to the rest. ``front`` = (x, z) of the post, ``back_pt`` = 3D point on
    the back post at arm height."""
    xf, zf = front
    bp = np.asarray(back_pt, float)
    p0 = np.array([xf, ya, zf + b.u("arm_overhang", 0.01, 0.05)])
    p1 = np.array([bp[0], ya, bp[2] - 0.005])
    b.pair(_sweep_rect([p0, p1], aw, at, min(aw, at) * 0.5))
    if front_post:
        post_r *= 0.92  # thinner than the leg it continues, so no faces coincide
        if square:
            b.pair(_square_leg((xf, ya, zf), (xf, H - 0.03, zf), post_r, post_r, 0.25 * post_r))
        else:
            b.pair(_rod((xf, H - 0.03, zf), (xf, ya, zf), post_r))


def _shell_on_legs(b: _B, H, W, D, metal):
    """Moulded shell (seat and back in one) on four splayed dowel or rod legs with wire bracing,
    the mid-century side chair."""
    t = b.u("shell_t", 0.018, 0.025)
    recline = b.u("recline", 8.0, 16.0)
    rib, s_b = _shell(b, H, W, D, recline, b.u("back_len", 0.34, 0.46), b.u("seat_bend", 0.7, 2.0),
                      b.u("back_bend", 0.3, 0.7), back_w=W * b.u("back_w", 0.9, 1.15), t=t,
                      tilt=b.u("tilt", 2.0, 5.0), rb=b.u("bend_r", 0.06, 0.12), corner=b.u("corner", 0.04, 0.1))
    a = b.u("leg_r", 0.008, 0.011) if metal else b.u("leg_r", 0.014, 0.018)
    xt, zt = b.u("mount_x", 0.09, 0.15), b.u("mount_z", 0.08, 0.14)
    xb = W / 2 * b.u("foot_x", 0.8, 1.0)
    zfb, zrb = D / 2 * b.u("foot_zf", 0.75, 0.95), -D / 2 * b.u("foot_zr", 0.8, 1.0)
    z_mid = D / 2 - D * 0.5
    tops = []
    for z in (z_mid + zt, z_mid - zt):
        y = float(rib.point(xt, D / 2 - z, -t)[1]) + 0.006
        tops.append(np.array([xt, y, z]))
    feet = [np.array([xb, 0.0, zfb]), np.array([xb, 0.0, zrb])]
    for tp, ft in zip(tops, feet):
        b.pair(_leg("round" if metal else "tapered_round", tp, ft, a))
    # mounting rails under the shell
    ym = min(tp[1] for tp in tops) - 0.004
    b.pair(_beam(tops[0] + [0, -0.004, 0.02], tops[1] + [0, -0.004, -0.02], 0.011, 0.008))
    b.add(_beam((-xt - 0.02, ym, z_mid), (xt + 0.02, ym, z_mid), 0.011, 0.008))
    # wire bracing: an X from the legs to a centre ring, front and rear wires
    ys = b.u("brace_y", 0.14, 0.22)
    wr = MIN_T / 2 + 0.0005
    pf, pr = _lerp_h(tops[0], feet[0], ys), _lerp_h(tops[1], feet[1], ys)
    c = np.array([0.0, ys + 0.03, z_mid])
    b.pair(_rod(pf, c + [0.012, 0, 0.008], wr, 8), _rod(pr, c + [0.012, 0, -0.008], wr, 8))
    b.add(_sphere_joint(c, 0.02))
    if b.flag("front_wires", 0.6):
        b.add(_rod(pf * [-1, 1, 1], pf, wr, 8), _rod(pr * [-1, 1, 1], pr, wr, 8))


def _sphere_joint(c, r):
    return P.sphere(r, c, subdivisions=2)


def _four_leg(b: _B):
    """Dining / side / kitchen chair. Wood (square, tapered square, tapered round, turned or
    splayed legs) or metal (round, splayed or hairpin); seat board, padded, dished or a moulded
    shell (then ``_shell_on_legs``); rear legs often run on as the back posts (raked, bent at the
    seat); apron; stretchers none / H / box / sides / front + sides; back panel (plain, splat or
    padded), horizontal slats, vertical slats, spindles, open frame, cross (X) or rarely none;
    wooden arms on posts sometimes."""
    H = b.u("seat_height", 0.42, 0.48)
    W = b.u("seat_width", 0.40, 0.52)
    D = b.u("seat_depth", 0.38, 0.50)
    metal = b.flag("metal", 0.3)
    if metal:
        legs = b.pick("legs", ["round", "splayed", "hairpin"], [0.5, 0.3, 0.2])
        a = b.u("leg_r", 0.009, 0.013)
    else:
        legs = b.pick("legs", ["square", "tapered_square", "tapered_round", "turned", "splayed"],
                      [0.28, 0.2, 0.18, 0.14, 0.2])
        a = b.u("leg_r", 0.014, 0.022)
    seat = b.pick("seat", ["board", "padded", "dished", "shell"], [0.36, 0.3, 0.22, 0.12])
    if seat == "shell":
        return _shell_on_legs(b, H, W, D, metal)
    t = {"board": b.u("seat_t", 0.022, 0.045), "padded": b.u("seat_t", 0.05, 0.09),
         "dished": b.u("seat_t", 0.018, 0.03)}[seat]
    taper = b.u("seat_taper", 0.0, 0.18)
    rc = b.u("seat_corner", 0.005, 0.06)
    bend = b.u("seat_bend", 0.6, 1.4)
    under = _seat(b, seat, H, W, D, t, taper=taper, rc=rc, crown=b.u("crown", 0.0, 0.015), bend=bend)
    yb = H - t + 0.01

    back = b.pick("back", ["panel", "slats_h", "slats_v", "spindle", "frame", "cross", "none"],
                  [0.22, 0.2, 0.13, 0.0 if metal else 0.12, 0.15, 0.12, 0.03])
    splay = legs in ("splayed",)
    cont = back not in ("none",) and not splay and legs != "hairpin" and b.flag("continuous_posts", 0.7)
    inset = b.u("leg_inset", 0.0, 0.03) if not splay else b.u("leg_inset", 0.03, 0.07)
    xf = W / 2 * (1 + taper / 2) - inset - a
    xr = W / 2 * (1 - taper / 2) - inset - a
    zf, zr = D / 2 - inset - a, -D / 2 + inset + a
    if splay:
        sp = b.u("splay", 0.03, 0.08)
        dfx, dfz, drx, drz = sp, sp, sp, sp
    else:
        dfx, dfz, drx = 0.0, 0.0, 0.0
        drz = b.u("rear_rake", 0.0, 0.06) if (cont or b.rng.random() < 0.3) else 0.0
    recline = b.u("recline", 3.0, 14.0)
    bend_b = _pick_bend(b, "back_bend", 0.5, 0.45, 1.3)
    top = H + b.u("back_height", 0.36, 0.52)
    lumbar = b.u("lumbar", -3.0, 8.0)
    square_posts = legs in ("square", "tapered_square")
    post_r = a if cont else b.u("post_r", 0.011, 0.016)
    if cont:
        y0 = yb - 0.02
        rib = _back_ribbon((y0, zr), recline, (top - y0) / math.cos(math.radians(recline)), lumbar, bend_b)
        s_lo = (H - y0) / math.cos(math.radians(recline))
        s_hi = rib.length
        # rear legs rise into the back posts
        ptop = rib.point(xr, 0.0)
        foot = np.array([xr + drx, 0.0, ptop[2] - drz])
        s = np.linspace(0, s_hi + b.u("post_extra", 0.0, 0.03), max(3, int(s_hi / 0.05)))
        path = np.vstack([foot, rib.path(xr, s, 0.0)])
        path = _fillet(path, 0.04, 4)
        if square_posts:
            b.pair(_sweep_rect(path, a, a, 0.25 * a))
        else:
            b.pair(P.tube(path, a, sections=14))
        rear = (ptop, foot)
    else:
        rear_top = np.array([xr, under(xr, zr) + 0.01, zr])
        rear = (rear_top, np.array([xr + drx, 0.0, zr - drz]))
        b.pair(_leg(legs, rear[0], rear[1], a) if legs != "hairpin" else None)
    front = (np.array([xf, under(xf, zf) + 0.01, zf]), np.array([xf + dfx, 0.0, zf + dfz]))
    if legs == "hairpin":
        for tp, _ in (front, rear):  # a rod bent into a V under each corner
            q = [tp + [0, 0.005, 0.04], np.array([tp[0], a, tp[2]]), tp + [0, 0.005, -0.04]]
            b.pair(P.tube(_fillet(q, 0.012, 5), a, sections=10))
    else:
        b.pair(_leg(legs, front[0], front[1], a))

    # apron and stretchers
    if not metal and not splay and seat != "dished" and b.flag("apron", 0.55):
        ah = b.u("apron_h", 0.04, 0.09)
        at = 0.018
        b.pair(_block((xf + a - at, yb - ah, zr), (xf + a - 0.001, yb + 0.005, zf), 0.0))
        b.add(_block((-xf, yb - ah, zf + a - at), (xf, yb + 0.005, zf + a - 0.001), 0.0))
        b.add(_block((-xr, yb - ah, zr - a + 0.001), (xr, yb + 0.005, zr - a + at), 0.0))
    st = b.pick("stretchers", ["none", "H", "box", "sides", "front_sides"],
                [0.35, 0.2, 0.2, 0.1, 0.15] if legs != "hairpin" else [1, 0, 0, 0, 0])
    if st != "none":
        ys = b.u("stretcher_y", 0.1, 0.22)
        rr = b.u("stretcher_r", 0.008, 0.012) if not metal else a * 0.85
        rl = (rear[0], rear[1]) if not cont else (_lerp_h(rear[0], rear[1], H - 0.1), rear[1])
        _stretchers(b, st, ((front[0], front[1]), rl), ys, rr, square=square_posts)

    # back
    if back == "none":
        return
    if not cont:
        zb = -D / 2 + b.u("back_inset", 0.01, 0.03)
        y0 = H - t * 0.5
        rib = _back_ribbon((y0, zb), recline, (top - y0) / math.cos(math.radians(recline)), lumbar, bend_b)
        s_lo = (H - y0) / math.cos(math.radians(recline))
        s_hi = rib.length
    posts = "given" if cont else ("own" if b.flag("own_posts", 0.6) else "none")
    hw = xr if cont else b.u("back_half_w", 0.7, 1.0) * (W / 2 * (1 - taper / 2)) - post_r
    has_posts = _back(b, rib, back, hw, s_lo, s_hi, posts=posts, post_r=post_r, square=square_posts,
                      t=b.u("back_t", 0.018, 0.028), pad=(seat == "padded" and b.rng.random() < 0.5))
    # arms
    if has_posts and not splay and legs != "hairpin" and b.flag("arms", 0.25):
        ya = H + b.u("arm_height", 0.19, 0.25)
        s_a = rib.s_at_height(ya, hw)
        _arms_on_posts(b, H, (xf, zf), rib.point(hw, s_a), ya, b.u("arm_w", 0.018, 0.03),
                       b.u("arm_t", 0.011, 0.016), a if cont else post_r, square_posts)


def _windsor(b: _B):
    """Windsor: thick saddle seat (narrowing to the back, dished), splayed turned legs with an H
    (or box) stretcher, 5-9 spindles fanning into a bow (hoop), a comb crest rail, or through a
    bent arm rail (sack-back / arm-comb armchairs with turned arm stumps)."""
    H = b.u("seat_height", 0.43, 0.47)
    W = b.u("seat_width", 0.44, 0.54)
    D = b.u("seat_depth", 0.40, 0.47)
    t = b.u("seat_t", 0.038, 0.05)
    rc = b.u("seat_corner", 0.05, 0.11)
    narrow = b.u("seat_narrow", 0.05, 0.25)
    dish = b.u("seat_dish", 0.006, 0.014)

    def saddle(v):
        v = v.copy()
        v[:, 0] *= 1 - narrow * np.clip((D / 2 - v[:, 2]) / D, 0, 1) ** 2
        top = np.clip((v[:, 1] - (H - t)) / t, 0, 1)
        hollow = np.exp(-((np.abs(v[:, 0]) - 0.09) / 0.1) ** 2) * np.exp(-((v[:, 2] + 0.02) / 0.15) ** 2)
        v[:, 1] -= dish * hollow * top
        return v

    b.add(_block((-W / 2, H - t, -D / 2), (W / 2, H, D / 2), (rc, 0.012, rc), (8, 1, 8), saddle))
    yb = H - t + 0.012
    a = b.u("leg_r", 0.017, 0.022)
    ix, izf, izr = b.u("leg_inset_x", 0.05, 0.08), b.u("leg_inset_f", 0.05, 0.08), b.u("leg_inset_r", 0.06, 0.1)
    sx = b.u("splay", 0.04, 0.07)
    front = (np.array([W / 2 - ix, yb, D / 2 - izf]), np.array([W / 2 - ix + sx, 0.0, D / 2 - izf + b.u("rake_f", 0.02, 0.05)]))
    rear = (np.array([W / 2 * (1 - narrow * 0.6) - ix, yb, -D / 2 + izr]),
            np.array([W / 2 * (1 - narrow * 0.6) - ix + sx, 0.0, -D / 2 + izr - b.u("rake_r", 0.04, 0.08)]))
    for tp, bt in (front, rear):
        b.pair(_turned(bt, tp, a))
    st = b.pick("stretchers", ["H", "box", "none"], [0.7, 0.15, 0.15])
    if st == "H":
        ys = b.u("stretcher_y", 0.12, 0.2)
        f, k = _lerp_h(*front, ys), _lerp_h(*rear, ys)
        prof = ((0, 0.7), (0.2, 0.9), (0.5, 1.1), (0.8, 0.9), (1, 0.7))
        b.pair(_turned(k, f, 0.013, prof))
        m = (f + k) / 2
        b.add(_turned(m * [-1, 1, 1], m, 0.013, prof))
    elif st == "box":
        _stretchers(b, "box", (front, rear), b.u("stretcher_y", 0.12, 0.2), 0.011)

    style = b.pick("back", ["bow", "comb", "sack", "arm_comb"], [0.35, 0.25, 0.2, 0.2])
    recline = b.u("recline", 8.0, 18.0)
    y0 = H - t * 0.5
    zb = -D / 2 + b.u("back_inset", 0.05, 0.08)
    top = H + b.u("back_height", 0.42, 0.6)
    L = (top - y0) / math.cos(math.radians(recline))
    fan = b.u("fan", 0.0, 0.35)
    rib = _Ribbon((y0, zb), recline, [(L, 0.0)], bend=b.u("back_bend", 0.35, 0.7), widen=lambda s: 1 + fan * np.clip(s, 0, None) / L)
    n = b.i("spindles", 5, 9)
    sr = b.u("spindle_r", 0.0085, 0.0105)
    hs = b.u("spindle_half_w", 0.12, 0.19)
    xs = np.linspace(-hs, hs, n)
    s_lo = -0.02
    armed = style in ("sack", "arm_comb")
    if armed:  # arm rail bent around the back, ending in hand holds over front stumps
        ya = H + b.u("arm_height", 0.19, 0.25)
        s_a = rib.s_at_height(ya)
        xa = W / 2 + b.u("arm_out", -0.03, 0.02)
        za = D / 2 - b.u("arm_back", 0.02, 0.09)
        xb = hs / (1 + fan * s_a / L) * 1.25
        back_arc = rib.path(np.linspace(xb, -xb, 9), s_a, 0.0)
        back_arc[:, 1] = ya
        path = np.vstack([[xa, ya, za], back_arc[0] + [0.03, 0, 0.06], back_arc, back_arc[-1] + [-0.03, 0, 0.06], [-xa, ya, za]])
        path = _resample(_fillet(path, 0.07, 6), 0.04)
        b.add(_sweep_rect(path, b.u("arm_w", 0.018, 0.026), 0.01, 0.006, ref=(0.0, 1.0, 0.0)))
        stump = np.array([xa - 0.015, yb, za - 0.03])
        b.pair(_turned(stump, np.array([xa, ya, za - 0.02]), 0.014))
        for k in range(b.i("arm_spindles", 0, 2)):
            zz = za - 0.08 - 0.07 * k
            b.pair(_rod((xa - 0.02 - 0.01 * k, yb, zz), (xa - 0.005 - 0.01 * k, ya, zz - 0.005), sr))
    if style in ("bow", "sack"):
        s0 = s_a if style == "sack" else s_lo
        bw = hs * b.u("bow_w", 1.05, 1.25)
        fr = b.u("bow_round", 0.55, 0.95) * bw
        loc = np.array([(bw, s0 - 0.01), (bw, L), (-bw, L), (-bw, s0 - 0.01)])
        loc = _resample(_fillet(loc, fr, 10), 0.03)
        path = rib.path(loc[:, 0], loc[:, 1], 0.0)
        b.add(P.tube(path, b.u("bow_r", 0.012, 0.015), sections=12))
        arc = loc[loc[:, 1] > L - fr - 0.01]
        order = np.argsort(arc[:, 0])
        for x in xs * 0.92:
            s_top = float(np.interp(x, arc[order, 0], arc[order, 1]))
            b.add(rib.rod(x, s_lo, s_top, 0.0, sr))
    else:  # comb back
        hc = b.u("comb_h", 0.05, 0.09)
        cw = hs * b.u("comb_w", 1.1, 1.5)
        b.add(rib.box(-cw, cw, L - hc, L, -0.013, 0.013, r=(0.025, 0.02, 0.006)))
        for i, x in enumerate(xs):
            if i in (0, n - 1) and not armed:
                b.add(rib.rod(x, s_lo, L - hc / 2, 0.0, 0.0, radii=lambda q: np.maximum(
                    sr * 1.6 * (1.0 - 0.35 * np.sin(np.pi * q * 3) ** 2), MIN_T / 2), step=0.03))
            else:
                b.add(rib.rod(x, s_lo, L - hc / 2, 0.0, sr))


def _caster_base(b, casters=True, n=5):
    """Five-star (or n-star) swivel base: hub, arms, casters or glides; returns the hub top."""
    La = b.u("base_radius", 0.27, 0.34)
    rw = b.u("caster_r", 0.024, 0.032) if casters else 0.0
    y_end = 2 * rw + 0.012 if casters else 0.03
    y_hub = y_end + b.u("hub_rise", 0.015, 0.05)
    aw, ah = b.u("star_arm_w", 0.016, 0.024), b.u("star_arm_h", 0.012, 0.02)
    d0 = 1.5 * aw / math.tan(math.pi / n)  # arms start apart from each other, inside the hub
    hub_r = b.u("hub_r", d0 + 0.012, d0 + 0.025)
    b.add(P.frustum(hub_r, hub_r * 0.8, (0, y_hub - ah - 0.008, 0), (0, y_hub + ah + 0.025, 0), 20))
    for k in range(n):
        ang = 2 * math.pi * k / n
        d = np.array([math.sin(ang), 0.0, math.cos(ang)])
        side = np.array([d[2], 0.0, -d[0]])
        p0 = np.array([0.0, y_hub, 0.0]) + d * d0
        p1 = np.array([0.0, y_end + ah * 0.7, 0.0]) + d * La
        b.add(_beam(p0, p1, aw, ah, aw * 0.75, ah * 0.7, r=ah * 0.5))
        e = d * (La - 0.005)
        if casters:
            b.add(_rod(e + [0, y_end + 0.01, 0], e + [0, 2 * rw - 0.004, 0], 0.0085))
            c = e + [0, rw, 0] + d * (-0.012)
            b.add(P.cylinder(rw, c - side * 0.012, c + side * 0.012, 14))
        else:
            b.add(P.frustum(0.018, 0.014, e + [0, 0.0, 0], e + [0, y_end + 0.005, 0], 12))
    return y_hub + ah + 0.02


def _pad_rear_w(x, hw, tb, rc, kind="padded"):
    """Local w of the rear face of a ``_padded_back`` at x (its rounded rims make a padded back
    pillow-shaped, so the face recedes toward the sides); supports are sunk relative to it."""
    if kind == "mesh":
        return -0.008
    if kind != "padded":
        return -tb / 2
    rc = min(rc, 0.9 * hw)
    rw = tb * 0.42
    e = min(max(abs(x) - (hw - rc), 0.0) / rc, 1.0)
    return -tb / 2 + rw * (1 - math.sqrt(1 - e * e))


def _padded_back(b, rib, hw, s0, s1, kind, tb, rc):
    if kind == "padded":
        b.add(rib.box(-hw, hw, s0, s1, -tb / 2, tb / 2, r=(rc, rc, tb * 0.42)))
    elif kind == "mesh":
        fr = b.u("frame_r", 0.012, 0.017)
        loc = _rrect(hw, (s1 - s0) / 2, rc, 6) + [0, (s0 + s1) / 2]
        loc = _resample(np.vstack([loc, loc[:1]]), 0.03)[:-1]
        b.add(_loop_tube(rib.path(loc[:, 0], loc[:, 1], 0.0), fr, 10))
        b.add(rib.box(-hw + 0.004, hw - 0.004, s0 + 0.004, s1 - 0.004, -0.008, 0.008, r=(rc, rc, 0.0)))
    else:  # shell with a padded insert
        b.add(rib.box(-hw, hw, s0, s1, -tb / 2, -tb / 2 + 0.018, r=(rc, rc, 0.0)))
        m = b.u("insert_margin", 0.02, 0.05)
        tc = tb - 0.018
        rw = tc * 0.4
        w0 = -tb / 2 + 0.018 - 0.2 * rw  # sunk into the shell between two rings of its rounded rim
        # corner radius off the shell's own grid lines (a shared tick line gives degenerate cuts)
        ri = max(rc - m, 0.012) * 0.83
        b.add(rib.box(-hw + m, hw - m, s0 + m, s1 - m, w0, tb / 2, r=(ri, ri, rw)))


def _office(b: _B):
    """Swivel office chair: five-star base on casters (or glides), gas column with shroud,
    mechanism, padded seat (optional pan); back padded, mesh (tube frame + membrane) or shell
    with insert, reclined, often curved and tapered, optional headrest; back carried by a spine
    or twin bars; arms (75 %) T-shaped with pads or tube loops."""
    H = b.u("seat_height", 0.46, 0.53)
    W = b.u("seat_width", 0.46, 0.53)
    D = b.u("seat_depth", 0.44, 0.50)
    ts = b.u("seat_t", 0.06, 0.1)
    casters = b.flag("casters", 0.85)
    y_hub = _caster_base(b, casters)
    mech_h = b.u("mech_h", 0.035, 0.06)
    y_mech = H - ts - mech_h - 0.005
    shroud = b.u("shroud_h", 0.1, 0.2)
    rp = b.u("piston_r", 0.014, 0.02)
    b.add(P.cylinder(rp + b.u("shroud_extra", 0.008, 0.018), (0, y_hub - 0.01, 0), (0, min(y_hub + shroud, y_mech - 0.05), 0), 18))
    b.add(P.cylinder(rp, (0, y_hub, 0), (0, y_mech + 0.01, 0), 16))
    mw, md = b.u("mech_w", 0.07, 0.12), b.u("mech_d", 0.07, 0.11)
    b.add(_block((-mw, y_mech, -md - 0.03), (mw, H - ts + 0.01, md - 0.03), (0.01, 0.008, 0.01)))
    if b.flag("seat_pan", 0.6):
        b.add(_block((-W / 2 + 0.02, H - ts - 0.012, -D / 2 + 0.02), (W / 2 - 0.02, H - ts + 0.02, D / 2 - 0.02), (0.04, 0.005, 0.04)))
    _seat(b, "cushion", H, W, D, ts, rc=b.u("seat_corner", 0.03, 0.09), crown=b.u("crown", 0.005, 0.02))

    kind = b.pick("back", ["padded", "mesh", "shell"], [0.45, 0.3, 0.25])
    recline = b.u("recline", 5.0, 16.0)
    gap = b.u("back_gap", 0.02, 0.1)
    Lb = b.u("back_len", 0.42, 0.68)
    tb = b.u("back_t", 0.05, 0.085) if kind != "mesh" else 0.03
    tp = b.u("back_taper", -0.3, 0.12)
    hwb = W / 2 * b.u("back_w", 0.8, 1.0)
    zb = -D / 2 + b.u("back_z", -0.02, 0.03)
    rib = _Ribbon((H + gap, zb), recline, [(Lb * 0.4, 0.0), (Lb * 0.6, b.u("lumbar", -4.0, 10.0))],
                  bend=_pick_bend(b, "back_bend", 0.3, 0.45, 1.1), widen=lambda s: 1 + tp * np.clip(s / Lb, 0, 1))
    rc = b.u("back_corner", 0.03, 0.14)
    _padded_back(b, rib, hwb, 0.0, Lb, kind, tb, rc)
    if Lb > 0.5 and b.flag("headrest", 0.4):
        hs0 = Lb + b.u("head_gap", 0.03, 0.07)
        hh = b.u("head_h", 0.1, 0.15)
        hwh = b.u("head_w", 0.1, 0.16) / (1 + tp)
        b.add(rib.box(-hwh, hwh, hs0, hs0 + hh, -tb / 2, tb / 2, r=(0.04, 0.04, tb * 0.4)))
        b.add(_sweep_rect(rib.path(0.0, np.linspace(Lb - 0.12, hs0 + hh * 0.6, 6),
                                       _pad_rear_w(0.0, hwb, tb, rc, kind) - 0.0041), 0.018, 0.009, 0.004))
    # support from the mechanism up behind the back
    y_s = H - ts - 0.004
    if b.pick("support", ["spine", "twin"], [0.6, 0.4]) == "spine":
        s_up = Lb * b.u("spine_len", 0.3, 0.6)
        back_pts = rib.path(0.0, np.linspace(0.017, s_up, 6), _pad_rear_w(0.0, hwb, tb, rc, kind) - 0.0047)
        start = np.array([0.0, y_s, -0.03])
        corner = np.array([0.0, y_s, back_pts[0][2]])
        path = _resample(_fillet(np.vstack([start, corner, back_pts[1:]]), 0.05, 5), 0.04)
        b.add(_sweep_rect(path, b.u("spine_w", 0.022, 0.04), 0.011, 0.005))
    else:
        xsu = hwb * 0.75
        back_pts = rib.path(xsu, np.linspace(0.017, Lb * 0.45, 6), _pad_rear_w(xsu, hwb, tb, rc, kind) - 0.0047)
        start = np.array([xsu, y_s, -0.02])
        corner = np.array([xsu, y_s, back_pts[0][2]])
        path = _resample(_fillet(np.vstack([start, corner, back_pts[1:]]), 0.05, 5), 0.04)
        b.pair(_sweep_rect(path, 0.015, 0.01, 0.004))
        b.add(_beam((-xsu, y_s, -0.02), (xsu, y_s, -0.02), 0.015, 0.01))
    if b.flag("arms", 0.75):
        ya = H + b.u("arm_height", 0.17, 0.25)
        xa = W / 2 + b.u("arm_out", 0.01, 0.05)
        pad_l = b.u("pad_len", 0.2, 0.3)
        if b.pick("arm_style", ["T", "loop"], [0.6, 0.4]) == "T":
            za = b.u("arm_z", -0.08, 0.02)
            path = _fillet([(W / 2 - 0.09, y_s, za), (xa, y_s, za), (xa, ya, za + 0.02)], 0.04, 5)
            b.pair(_sweep_rect(_resample(path, 0.04), 0.016, 0.012, 0.005))
            b.pair(_cushion((b.u("pad_w", 0.055, 0.085), 0.03, pad_l), (xa, ya + 0.01, za + 0.03), 0.012, n=(1, 1, 2)))
        else:
            r = b.u("arm_tube_r", 0.011, 0.015)
            zf, zr = D / 2 - b.u("arm_front", 0.05, 0.12), -D / 2 + 0.05
            pts = [(W / 2 - 0.06, y_s, zf - 0.04), (xa, y_s, zf - 0.02), (xa, ya, zf), (xa, ya, zr), (xa, y_s, zr - 0.02),
                   (W / 2 - 0.06, y_s, zr)]
            b.pair(P.tube(_resample(_fillet(pts, 0.05, 6), 0.04), r, sections=10))
            if b.flag("arm_pad", 0.6):
                b.pair(_cushion((0.06, 0.026, pad_l), (xa, ya + r + 0.006, (zf + zr) / 2 + 0.03), 0.011, n=(1, 1, 2)))


def _tulip_base(b, y_top, rt):
    Rb = b.u("base_radius", 0.22, 0.29)
    rs = b.u("stem_r", 0.028, 0.045)
    q = np.linspace(0, 1, 14)
    ys = [0.0, 0.006, 0.016] + list(0.018 + (y_top - 0.018) * q)
    trumpet = rs + (Rb * 0.9 - rs) * np.exp(-q / b.u("flare", 0.07, 0.16)) + (rt - rs) * np.clip((q - 0.75) / 0.25, 0, 1) ** 2
    rs_ = [Rb - 0.006, Rb, Rb * 0.985] + list(np.minimum(trumpet, Rb * 0.97))
    b.add(P.tube([(0.0, y, 0.0) for y in ys], rs_, sections=32))


def _column_base(b, kind, y_top):
    """Pedestal bases other than the tulip: 'disk', 'cross' (four glided feet), 'plate'."""
    rs = b.u("stem_r", 0.022, 0.035)
    if kind == "disk":
        Rb = b.u("base_radius", 0.2, 0.27)
        th = b.u("base_t", 0.017, 0.03)
        b.add(_disc(Rb, 0.0, th, edge=0.006, sections=36))
        if b.flag("base_cone", 0.5):
            b.add(P.frustum(Rb * 0.5, rs * 1.17, (0, th - 0.002, 0), (0, th + 0.05, 0), 24))
    elif kind == "cross":
        La = b.u("base_radius", 0.24, 0.32)
        y1 = b.u("cross_rise", 0.03, 0.07)
        for k in range(4):
            ang = math.pi / 4 + k * math.pi / 2
            d = np.array([math.sin(ang), 0.0, math.cos(ang)])
            b.add(_beam(d * 0.027 + [0, y1, 0], d * La + [0, 0.025, 0], 0.018, 0.014, 0.014, 0.01, r=0.006))
            b.add(P.frustum(0.016, 0.014, d * (La - 0.01), d * (La - 0.01) + [0, 0.03, 0], 10))
        b.add(P.cylinder(rs + 0.01, (0, y1 - 0.02, 0), (0, y1 + 0.03, 0), 16))
    else:  # plate
        hp = b.u("base_radius", 0.18, 0.24)
        b.add(_block((-hp, 0.0, -hp), (hp, 0.017, hp), (b.u("plate_corner", 0.01, 0.1), 0.004, 0.0)))
    b.add(P.cylinder(rs, (0, 0.005, 0), (0, y_top, 0), 20))


def _pedestal(b: _B):
    """Pedestal chair: tulip trumpet base, disk, four-prong cross or plate under a column;
    tulip cup shell (strong wrap, optional cushion), Eames-like moulded shell, or padded seat
    with a padded back on twin supports."""
    H = b.u("seat_height", 0.43, 0.47)
    W = b.u("seat_width", 0.44, 0.54)
    D = b.u("seat_depth", 0.42, 0.5)
    base = b.pick("base", ["tulip", "disk", "cross", "plate"], [0.4, 0.25, 0.2, 0.15])
    seat = b.pick("seat", ["tulip", "shell", "padded"], [0.6, 0.3, 0.1] if base == "tulip" else [0.25, 0.45, 0.3])
    t = b.u("shell_t", 0.018, 0.026)
    if seat in ("tulip", "shell"):
        if seat == "tulip":
            rib, s_b = _shell(b, H, W, D, b.u("recline", 8, 16), b.u("back_len", 0.26, 0.42), b.u("seat_bend", 0.35, 0.7),
                              b.u("back_bend", 0.17, 0.28), back_w=W * b.u("back_w", 1.0, 1.25), t=t,
                              tilt=b.u("tilt", 2, 6), rb=b.u("bend_r", 0.08, 0.14), corner=b.u("corner", 0.04, 0.12))
        else:
            rib, s_b = _shell(b, H, W, D, b.u("recline", 8, 16), b.u("back_len", 0.34, 0.46), b.u("seat_bend", 0.7, 2.0),
                              b.u("back_bend", 0.3, 0.7), back_w=W * b.u("back_w", 0.9, 1.15), t=t,
                              tilt=b.u("tilt", 2, 6), rb=b.u("bend_r", 0.06, 0.12), corner=b.u("corner", 0.05, 0.12))
        if b.flag("seat_cushion", 0.65 if seat == "tulip" else 0.3):
            tc = b.u("cushion_t", 0.03, 0.07)
            b.add(rib.box(-W / 2 + 0.03, W / 2 - 0.03, 0.015, s_b - 0.06, -0.004, tc, r=(0.05, 0.05, tc * 0.4)))
        s_mid = D * 0.5
        y_under = float(rib.point(0.0, s_mid, -t)[1]) + 0.008
        z_c = float(rib.point(0.0, s_mid, -t)[2])
        b.add(_disc(b.u("spider_r", 0.06, 0.11), y_under - 0.02, y_under + 0.004, z=z_c))
    else:
        ts = b.u("seat_t", 0.05, 0.09)
        _seat(b, "cushion", H, W, D, ts, rc=b.u("seat_corner", 0.03, 0.1), crown=b.u("crown", 0.0, 0.015))
        y_under = H - ts + 0.005
        z_c = 0.0
        recline = b.u("recline", 6, 15)
        Lb = b.u("back_len", 0.32, 0.5)
        tb = b.u("back_t", 0.04, 0.07)
        rib = _Ribbon((H + b.u("back_gap", 0.03, 0.08), -D / 2 + 0.02), recline, [(Lb, 0.0)],
                      bend=b.u("back_bend", 0.4, 1.0))
        hwb, rcb = W / 2 * b.u("back_w", 0.8, 1.0), b.u("back_corner", 0.03, 0.12)
        _padded_back(b, rib, hwb, 0.0, Lb, "padded", tb, rcb)
        for xs in (b.u("support_x", 0.08, 0.18),):
            back_pts = rib.path(xs, np.linspace(0.017, Lb * 0.5, 5), _pad_rear_w(xs, hwb, tb, rcb) - 0.0041)
            path = _fillet(np.vstack([[xs, H - ts - 0.004, -0.05], [xs, H - ts - 0.004, back_pts[0][2]], back_pts[1:]]), 0.04, 5)
            b.pair(_sweep_rect(_resample(path, 0.04), 0.014, 0.009, 0.004))
        b.add(_block((-0.1, y_under - 0.03, -0.08), (0.1, y_under + 0.005, 0.08), 0.008))
    if base == "tulip":
        _tulip_base(b, y_under, b.u("stem_top_r", 0.06, 0.1))
    else:
        _column_base(b, base, y_under)
    b.set("z_stem", round(z_c, 4))


def _sled(b: _B):
    """Sled frame: bent-tube side runners — closed loops under the seat (with a moulded shell
    or a seat + back on posts), runners rising at the rear into the back posts, or side loops
    forming the arm rests; seat board / padded / dished; back panel, slats, frame or caned."""
    H = b.u("seat_height", 0.43, 0.47)
    W = b.u("seat_width", 0.44, 0.5)
    D = b.u("seat_depth", 0.42, 0.48)
    r = b.u("tube_r", 0.0095, 0.012)
    xr = W / 2 - b.u("runner_in", 0.0, 0.03)
    runner = b.pick("runner", ["loop", "rise", "arm"], [0.4, 0.35, 0.25])
    seat = b.pick("seat", ["shell", "board", "padded", "dished"], [0.35, 0.25, 0.25, 0.15] if runner == "loop" else [0, 0.35, 0.4, 0.25])
    recline = b.u("recline", 6.0, 15.0)
    zf_floor = D / 2 + b.u("floor_front", -0.02, 0.05)
    zf_seat = D / 2 - b.u("seat_front_in", 0.02, 0.08)
    if seat == "shell":
        t = b.u("shell_t", 0.018, 0.025)
        rib_s, s_b = _shell(b, H, W, D, recline, b.u("back_len", 0.34, 0.46), b.u("seat_bend", 0.7, 2.0), b.u("back_bend", 0.3, 0.7),
                            back_w=W * b.u("back_w", 0.9, 1.1), t=t, tilt=b.u("tilt", 2, 5), rb=b.u("bend_r", 0.06, 0.12))
        sf, sr = D / 2 - zf_seat, D - b.u("seat_rear_in", 0.08, 0.14)
        yf = float(rib_s.point(xr, sf, -t)[1]) - r * 0.5
        yr = float(rib_s.point(xr, sr, -t)[1]) - r * 0.5
        zr_seat = D / 2 - sr
        zr_floor = zr_seat - b.u("floor_rear", -0.02, 0.06)
        pts = [(xr, r, zf_floor), (xr, yf, zf_seat), (xr, yr, zr_seat), (xr, r, zr_floor)]
        b.pair(_loop_tube(_resample(_fillet(pts, 0.04, 6, closed=True), 0.04), r))
        return
    t = {"board": b.u("seat_t", 0.02, 0.035), "padded": b.u("seat_t", 0.05, 0.09), "dished": b.u("seat_t", 0.018, 0.028)}[seat]
    w_seat = W if runner == "loop" else 2 * xr + 0.8 * r
    under = _seat(b, seat, H, w_seat, D, t, rc=b.u("seat_corner", 0.01, 0.06), bend=b.u("seat_bend", 0.7, 1.5))
    ys = under(xr, 0.0) - r * 0.5  # the runners' top rails carry the seat (dished seats rise sideways)
    zb = -D / 2 + b.u("back_z", 0.0, 0.03)
    zr_seat = -D / 2 + b.u("seat_rear_in", 0.02, 0.08)
    if runner == "loop":  # back posts stand on the straight part of the top rail
        zb = zr_seat + 0.045
    top = H + b.u("back_height", 0.36, 0.48)
    rib = _back_ribbon((ys, zb), recline, (top - ys) / math.cos(math.radians(recline)), b.u("lumbar", -2.0, 6.0),
                       _pick_bend(b, "back_bend", 0.5, 0.5, 1.2))
    s_lo = (H - ys) / math.cos(math.radians(recline))
    s_floor = rib.s_at_height(r, xr)
    rear_floor = rib.point(xr, s_floor)
    if runner == "loop":
        pts = [(xr, r, zf_floor), (xr, ys, zf_seat), (xr, ys, zr_seat), (xr, r, zr_seat - b.u("floor_rear", 0.0, 0.06))]
        b.pair(_loop_tube(_resample(_fillet(pts, 0.04, 6, closed=True), 0.04), r))
        style = b.pick("back", ["panel", "slats_h", "frame"], [0.6, 0.2, 0.2])
        _back(b, rib, style, xr, s_lo, rib.length, posts="own", post_r=r * 0.9, t=b.u("back_t", 0.018, 0.025),
              pad=seat == "padded", post_from=-0.012)
        return
    if runner == "rise":
        up = rib.path(xr, np.linspace(rib.length, 0.0, 8), 0.0)
        xi = xr - 0.35 * r
        zm = (zf_seat + zb) / 2
        pts = np.vstack([up, [rear_floor, (xr, r, zf_floor), (xi, ys, zf_seat), (xi, ys, zm)]])
        b.pair(P.tube(_resample(_fillet(pts, 0.04, 6), 0.04), r, sections=12))
        # the seat rail runs on into the rear riser as its own (slightly thinner) piece, so that
        # no tube touches itself
        b.pair(P.tube(_resample([(xi, ys, zm + 0.03), (xi, ys, zb + 0.01)], 0.04), r * 0.96, sections=12))
        hw, top_s = xr, rib.length
    else:  # arm loop: floor -> front riser up to arm height -> arm rest -> down the back line
        ya = H + b.u("arm_height", 0.18, 0.24)
        s_a = rib.s_at_height(ya, xr)
        pa = rib.point(xr, s_a)
        pts = [(xr, r, zf_floor), (xr, ya, zf_seat + 0.02), tuple(pa), tuple(rear_floor)]
        b.pair(_loop_tube(_resample(_fillet(pts, 0.045, 6, closed=True), 0.04), r))
        zfr = float(np.interp(ys, [r, ya], [zf_floor, zf_seat + 0.02]))
        b.add(_rod((-xr, ys, zfr), (xr, ys, zfr), r * 0.85))
        zrr = float(np.interp(ys, [rear_floor[1], pa[1]], [rear_floor[2], pa[2]]))  # on the straight riser
        b.add(_rod((-xr, ys, zrr), (xr, ys, zrr), r * 0.85))
        # back posts rise on from the loop's rear corner (a bit thinner than the loop tube)
        b.pair(rib.rod(xr, s_a - 0.03, rib.length + 0.01, 0.0, r * 0.93))
        hw, top_s = xr, rib.length
    style = b.pick("back", ["panel", "slats_h", "frame", "caned"], [0.5, 0.2, 0.15, 0.15])
    _back(b, rib, style, hw, s_lo, top_s, posts="given", post_r=r, t=b.u("back_t", 0.018, 0.025),
          pad=seat == "padded")


def _cantilever(b: _B):
    """Cantilever: one continuous tube (back posts, seat rails, a C / big arc (MR) / Z bend to
    the floor runners, floor cross bar); seat board, padded or caned; back panel, padded,
    slats or caned between the tube posts; optional tube arms with wooden pads."""
    H = b.u("seat_height", 0.44, 0.47)
    W = b.u("seat_width", 0.44, 0.5)
    D = b.u("seat_depth", 0.42, 0.48)
    r = b.u("tube_r", 0.0105, 0.0135)
    shape = b.pick("shape", ["cesca", "arc", "z"], [0.45, 0.3, 0.25])
    seat = b.pick("seat", ["board", "padded", "cushion", "caned"], [0.3, 0.25, 0.25, 0.2])
    t = {"board": b.u("seat_t", 0.02, 0.035), "padded": b.u("seat_t", 0.045, 0.07), "cushion": b.u("seat_t", 0.05, 0.08),
         "caned": b.u("seat_t", 0.022, 0.03)}[seat]
    xr = W / 2 - b.u("tube_in", -0.005, 0.02)
    ys = H - t - r * 0.6
    zsf = D / 2 - b.u("seat_front_in", 0.0, 0.05)
    zsr = -D / 2 + b.u("seat_rear_in", 0.01, 0.04)
    recline = b.u("recline", 5.0, 15.0)
    top = H + b.u("back_height", 0.36, 0.48)
    rib = _back_ribbon((ys, zsr), recline, (top - ys) / math.cos(math.radians(recline)), b.u("lumbar", -2.0, 6.0),
                       _pick_bend(b, "back_bend", 0.6, 0.5, 1.2))
    s_lo = (H - ys) / math.cos(math.radians(recline))
    back = rib.path(xr, np.linspace(rib.length, 0.0, 8), 0.0)
    fr = b.u("bend_r", 0.035, 0.07)
    if shape == "cesca":
        zff = D / 2 + b.u("floor_front", -0.02, 0.05)
        zfr = -D / 2 + b.u("floor_rear", -0.05, 0.06)
        side = np.vstack([back, [(xr, ys, zsf), (xr, r, zff), (xr, r, zfr)]])
    elif shape == "arc":
        R = (ys - r) / 2
        k = b.u("arc_depth", 0.6, 1.1)
        th = np.linspace(math.pi / 2, -math.pi / 2, 13)
        arc = np.column_stack([np.full_like(th, xr), (ys + r) / 2 + R * np.sin(th), zsf - 0.02 + k * R * np.cos(th)])
        zfr = -D / 2 + b.u("floor_rear", -0.05, 0.05)
        side = np.vstack([back, [(xr, ys, zsf - 0.03)], arc, [(xr, r, zfr)]])
    else:  # z
        zfoot = -D / 2 + b.u("z_foot", -0.02, 0.12)
        zff = D / 2 + b.u("floor_front", 0.0, 0.06)
        side = np.vstack([back, [(xr, ys, zsf), (xr, r, zfoot), (xr, r, zff)]])
    side = _resample(_fillet(side, fr, 7), 0.035)
    other = side[::-1] * [-1, 1, 1]
    path = np.vstack([side, other])
    b.add(P.tube(_fillet(path, fr, 7), r, sections=12))
    _seat(b, "padded" if seat in ("padded", "cushion") else "board", H, 2 * xr + 0.8 * r, D, t,
          rc=b.u("seat_corner", 0.01, 0.06), crown=0.01)
    style = {"board": "panel", "padded": "panel", "cushion": "panel", "caned": "caned"}[seat]
    if seat == "board" and b.rng.random() < 0.3:
        style = "slats_h"
    _back(b, rib, style, xr, s_lo + 0.04, rib.length, posts="given", post_r=r, t=b.u("back_t", 0.018, 0.025),
          pad=seat in ("padded", "cushion"))
    if b.flag("arms", 0.35):
        ya = H + b.u("arm_height", 0.18, 0.24)
        s_a = rib.s_at_height(ya, xr)
        pa = rib.point(xr, s_a)
        zfa = D / 2 - b.u("arm_front", 0.02, 0.08)
        pts = [pa, (xr, ya, zfa), (xr, ys, zfa - 0.06)]
        b.pair(P.tube(_resample(_fillet(pts, 0.05, 6), 0.035), r * 0.88, sections=12))
        if b.flag("arm_pad", 0.5):
            b.pair(_sweep_rect([(xr, ya + r, zfa + 0.01), (xr, ya + r, pa[2] + 0.03)], 0.02, 0.01, 0.006))


def _bar_stool(b: _B):
    """Bar / counter chair: seat 0.62-0.8 high (round disc, board, padded, dished, cushion) on
    four splayed legs with a foot ring or rungs, or on a pedestal with a base disc and a foot ring
    on spokes; low back (frame, panel, slats, spindles) or rarely none."""
    H = b.u("seat_height", 0.62, 0.8)
    W = b.u("seat_width", 0.36, 0.46)
    D = W * b.u("seat_aspect", 0.88, 1.05)
    frame = b.pick("frame", ["legs", "pedestal"], [0.65, 0.35])
    seat = b.pick("seat", ["round", "board", "padded", "dished", "cushion"], [0.25, 0.2, 0.25, 0.15, 0.15])
    t = {"round": b.u("seat_t", 0.03, 0.06), "board": b.u("seat_t", 0.025, 0.045), "padded": b.u("seat_t", 0.05, 0.09),
         "dished": b.u("seat_t", 0.02, 0.03), "cushion": b.u("seat_t", 0.05, 0.09)}[seat]
    if seat == "round":
        D = W
    under = _seat(b, seat, H, W, D, t, rc=b.u("seat_corner", 0.02, 0.1), crown=b.u("crown", 0.0, 0.015),
                  bend=b.u("seat_bend", 0.5, 1.2))
    yb = H - t + 0.008
    metal = b.flag("metal", 0.55)
    back = b.pick("back", ["frame", "panel", "slats_h", "spindle", "none"], [0.28, 0.3, 0.2, 0.0 if metal else 0.14, 0.08])
    recline = b.u("recline", 3.0, 12.0)
    post_r = b.u("post_r", 0.01, 0.015)
    rf = 0.72 if seat == "round" else 0.92
    if frame == "legs":
        a = b.u("leg_r", 0.011, 0.015) if metal else b.u("leg_r", 0.015, 0.021)
        legs = "round" if metal else b.pick("legs", ["square", "tapered_round", "tapered_square"])
        inset = b.u("leg_inset", 0.02, 0.06) + (0.03 if seat == "round" else 0.0)
        sp = b.u("splay", 0.04, 0.1)
        x, z = W / 2 * rf - inset, D / 2 * rf - inset
        front = (np.array([x, under(x, z) + 0.008, z]), np.array([x + sp, 0.0, z + sp]))
        rear = (np.array([x, under(x, -z) + 0.008, -z]), np.array([x + sp, 0.0, -z - sp]))
        b.pair(_leg(legs, *front, a), _leg(legs, *rear, a))
        fr = b.pick("footrest", ["ring", "box", "front_sides", "H"], [0.4, 0.3, 0.2, 0.1])
        ys = b.u("footrest_y", 0.22, 0.32)
        _stretchers(b, fr, (front, rear), ys, b.u("footrest_r", 0.009, 0.013), square=(legs != "round" and fr != "ring"))
        if fr != "ring" and b.flag("upper_rungs", 0.4):
            _stretchers(b, "box", (front, rear), H - b.u("upper_drop", 0.12, 0.2), 0.009, square=(legs != "round"))
    else:
        rs = b.u("stem_r", 0.022, 0.035)
        Rb = b.u("base_radius", 0.18, 0.24)
        b.add(_disc(Rb, 0.0, b.u("base_t", 0.017, 0.03), edge=0.006, sections=36))
        b.add(P.cylinder(rs, (0, 0.01, 0), (0, yb, 0), 18))
        if b.flag("gas_shroud", 0.5):
            b.add(P.cylinder(rs + 0.012, (0, 0.01, 0), (0, b.u("shroud_h", 0.2, 0.35), 0), 18))
        b.add(_disc(b.u("mount_r", 0.08, 0.13), yb - 0.025, yb + 0.004))
        rr = b.u("ring_r", 0.14, 0.2)
        yr = b.u("footrest_y", 0.22, 0.32)
        th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
        ringr = b.u("footrest_r", 0.009, 0.013)
        b.add(_loop_tube(np.column_stack([rr * np.sin(th), np.full_like(th, yr), rr * np.cos(th)]), ringr, 10))
        nsp = b.pick("spokes", [2, 4], [0.5, 0.5])
        for k in range(nsp):
            ang = (math.pi / 2 + k * math.pi) if nsp == 2 else (math.pi / 4 + k * math.pi / 2)
            d = np.array([math.sin(ang), 0, math.cos(ang)])
            b.add(_rod(d * rs * 0.6 + [0, yr, 0], d * rr + [0, yr, 0], ringr * 0.9))
        metal = True
    if back == "none":
        return
    hw = (W / 2 * rf - b.u("back_in", 0.01, 0.05)) if seat != "round" else W / 2 * 0.62
    zb = -D / 2 * (0.9 if seat != "round" else 0.62) + 0.02
    y0 = H - t * 0.5
    top = H + b.u("back_height", 0.2, 0.38)
    rib = _back_ribbon((y0, zb), recline, (top - y0) / math.cos(math.radians(recline)), 0.0,
                       _pick_bend(b, "back_bend", 0.35, 0.25, 0.7))
    s_lo = (H - y0) / math.cos(math.radians(recline))
    _back(b, rib, back, hw, s_lo, rib.length, posts="own", post_r=post_r, square=not metal,
          t=b.u("back_t", 0.018, 0.028), pad=seat in ("padded", "cushion"))


def _lounge(b: _B):
    """Lounge chair: low, wide and deep, reclined 14-30 degrees, thick seat and back cushions on
    a wooden frame with short splayed legs, a tube sled frame, a box base, or an X frame of bent
    flat bars (Barcelona-like); arms as panels, wooden rests on posts, tube loops, or none."""
    H = b.u("seat_height", 0.36, 0.44)
    W = b.u("seat_width", 0.6, 0.8)
    D = b.u("seat_depth", 0.55, 0.7)
    frame = b.pick("frame", ["wood", "tube", "block", "xframe"], [0.35, 0.2, 0.25, 0.2])
    recline = b.u("recline", 14.0, 30.0)
    tilt = b.u("seat_tilt", 2.0, 8.0)
    tc = b.u("cushion_t", 0.09, 0.16)
    tb = b.u("back_cushion_t", 0.08, 0.14)
    Lb = b.u("back_len", 0.45, 0.68)
    arms = b.pick("arms", ["panel", "wood", "none"], [0.35, 0.4, 0.25] if frame in ("wood", "block") else [0, 0.5, 0.5])
    aw = b.u("arm_w", 0.08, 0.16) if arms == "panel" else b.u("arm_w", 0.03, 0.05)
    ya = H + b.u("arm_height", 0.1, 0.2)
    hw = W / 2
    yf = H - tc  # cushion bottom = frame top
    zr = -D / 2
    # seat cushion, slightly tilted back
    rot = P.rotation("x", -tilt)
    b.add(_cushion((W - 0.01, tc, D), (0, H - tc / 2, 0.01), b.u("cushion_r", 0.02, 0.05), crown=b.u("crown", 0.005, 0.02), rot=rot))
    ytilt = yf - math.sin(math.radians(tilt)) * D / 2
    rib = _Ribbon((ytilt - 0.02, zr + 0.02), recline, [(Lb * 0.5, 0.0), (Lb * 0.5 + 0.05, b.u("lumbar", -6.0, 6.0))],
                  bend=_pick_bend(b, "back_bend", 0.5, 0.6, 1.5))
    s0 = (H - (ytilt - 0.02)) / math.cos(math.radians(recline)) - 0.05
    x_arm = hw + 0.005  # centre line of wooden arms, just outside the seat cushion
    back_w = hw - (aw if arms == "panel" else 0.0) - 0.005
    if arms == "wood":
        back_w = x_arm - aw - 0.004
    b.add(rib.box(-back_w, back_w, s0, rib.length, 0.005, 0.005 + tb, r=(0.04, 0.04, tb * 0.42)))
    if frame == "block":
        hf = b.pick("feet", [0.0, 0.05, 0.12], [0.4, 0.3, 0.3])
        b.add(_block((-hw, hf, zr), (hw, yf + 0.01, D / 2), (0.02, 0.015, 0.02)))
        b.add(rib.box(-hw, hw, rib.s_at_height(hf + 0.02), rib.length - 0.03, -0.06, 0.01, r=(0.03, 0.03, 0.02)))
        if hf > 0:
            _feet(b, hw - 0.05, D / 2 - 0.05, zr + 0.05, hf, b.pick("foot", ["bun", "taper"]))
    elif frame == "wood":
        b.u("frame_y", 0.12, 0.22)  # (drawn for a stable random stream; the frame sits under the cushion)
        a = b.u("leg_r", 0.015, 0.022)
        rail = b.u("rail_h", 0.04, 0.07)
        b.add(_block((-hw, yf - rail, zr + 0.01), (hw, yf + 0.005, D / 2 - 0.01), (0.01, 0.005, 0.01)))
        bw = x_arm + 0.3 * aw if arms == "wood" else hw - 0.02
        b.add(rib.box(-bw, bw, rib.s_at_height(yf - rail + 0.0037), rib.length - 0.043, -0.025, 0.008, r=(0.02, 0.02, 0.006)))
        sp = b.u("splay", 0.0, 0.05)
        for tp in ((hw - 0.04, yf - rail + 0.005, D / 2 - 0.06), (hw - 0.04, yf - rail + 0.005, zr + 0.07)):
            tp = np.array(tp)
            b.pair(_leg("tapered_round", tp, tp + [sp, -tp[1], sp * np.sign(tp[2])], a))
    elif frame == "tube":
        r = b.u("tube_r", 0.011, 0.014)
        xr = hw + r
        pa = rib.point(xr, rib.s_at_height(ya, xr), -0.02)
        rear_floor = rib.point(xr, rib.s_at_height(r, xr), -0.02)
        pts = [(xr, r, D / 2 + 0.03), (xr, ya, D / 2 - 0.03), tuple(pa), tuple(rear_floor)]
        b.pair(_loop_tube(_resample(_fillet(pts, 0.05, 6, closed=True), 0.04), r))
        xi = xr - 0.4 * r
        yc = yf - 0.012
        zc_f = float(np.interp(yc, [r, ya], [D / 2 + 0.03, D / 2 - 0.03]))
        zc_r = float(rib.point(xr, rib.s_at_height(yc, xr), -0.02)[2])
        b.add(_rod((-xr, yc, zc_f), (xr, yc, zc_f), r * 0.85), _rod((-xr, yc, zc_r), (xr, yc, zc_r), r * 0.85))
        b.add(_block((-xi, yf - 0.025, zc_r), (xi, yf + 0.005, zc_f), (0.0, 0.005, 0.0)))
        b.add(rib.box(-xi, xi, rib.s_at_height(yf - 0.02), rib.length - 0.043, -0.035, 0.008, r=(0.0, 0.02, 0.006)))
        arms = "wood" if arms == "wood" else "tube"
        if arms == "wood":
            b.pair(_sweep_rect([(xr, ya + r, D / 2 - 0.01), (xr, ya + r, pa[2] + 0.02)], aw, 0.01, 0.008))
        return
    else:  # xframe: bent flat steel bars crossing under the seat (Barcelona-like)
        xb = hw + 0.012
        bh = b.u("bar_h", 0.018, 0.028)
        yfr = yf - 0.02
        back_pts = rib.path(xb, np.linspace(rib.s_at_height(yfr, xb), rib.length * 0.85, 6), -0.03)
        q0 = np.array([xb, 0.0 + bh, D / 2 - 0.02])
        c0 = np.array([xb, 0.03, -0.1])
        bez = [((1 - u) ** 2) * q0 + 2 * u * (1 - u) * c0 + u ** 2 * back_pts[0] for u in np.linspace(0, 1, 10)]
        b.pair(_sweep_rect(np.vstack([bez, back_pts[1:]]), 0.009, bh, 0.004))
        q1 = np.array([xb, bh, zr + 0.05])
        c1 = np.array([xb, 0.05, D / 2 * 0.7])
        e1 = np.array([xb, yfr, D / 2 - 0.02])
        bez = [((1 - u) ** 2) * q1 + 2 * u * (1 - u) * c1 + u ** 2 * e1 for u in np.linspace(0, 1, 10)]
        b.pair(_sweep_rect(np.array(bez), 0.009, bh, 0.004))
        xi = xb - 0.0035
        b.add(_block((-xi, yfr - 0.01, zr + 0.03), (xi, yf + 0.005, D / 2 - 0.01), (0.0, 0.004, 0.01)))
        b.add(rib.box(-xi, xi, rib.s_at_height(yfr), rib.length * 0.9, -0.035, 0.008, r=(0.0, 0.02, 0.006)))
        return
    if arms == "panel":
        ya_top = ya
        y_lo = 0.0 if frame == "block" else yf - 0.07
        b.pair(_block((hw - aw, y_lo, zr + 0.0), (hw, ya_top, D / 2), (0.02, 0.03, 0.03), n=(1, 2, 2)))
    elif arms == "wood":
        a = 0.018
        zf = D / 2 - 0.05
        pa = rib.point(x_arm, rib.s_at_height(ya, x_arm), -0.01)
        b.pair(_square_leg((x_arm, ya, zf), (x_arm, yf - 0.06, zf), a, a, 0.004))
        b.pair(_block((x_arm - aw, ya - 0.008, pa[2] - 0.02), (x_arm + aw * 0.6, ya + 0.014, zf + 0.05), (0.01, 0.006, 0.02)))


def _feet(b, x, zf, zr, h, kind):
    for z in (zf, zr):
        if kind == "bun":
            b.pair(P.ellipsoid((0.035, h * 0.6 + 0.01, 0.035), (x, h * 0.5, z), subdivisions=2))
        else:
            b.pair(P.frustum(0.013, 0.022, (x, 0.0, z), (x, h + 0.02, z), 12))


def _club(b: _B):
    """Upholstered club armchair or small sofa (1-3 seats): box body, reclined back block with
    optional loose back cushions, arm blocks (square, rolled, sloped, track), optional wings,
    on a plinth, bun feet or tapered legs."""
    n = b.pick("seats", [1, 2, 3], [0.8, 0.17, 0.03])
    Ws = b.u("seat_unit_w", 0.48, 0.62)
    aw = b.u("arm_w", 0.08, 0.22)
    W = n * Ws + 2 * aw
    D = b.u("depth", 0.72, 0.92)
    H = b.u("seat_height", 0.41, 0.47)
    tc = b.u("cushion_t", 0.09, 0.15)
    feet = b.pick("feet", ["plinth", "bun", "legs"], [0.4, 0.25, 0.35])
    hf = 0.0 if feet == "plinth" else b.u("feet_h", 0.04, 0.14)
    ya = b.u("arm_height", 0.55, 0.68)
    top = b.u("back_top", 0.72, 0.95)
    tb = b.u("back_t", 0.12, 0.22)
    recline = b.u("recline", 4.0, 15.0)
    hw = W / 2
    zr, zf = -D / 2, D / 2
    r_body = b.u("body_round", 0.015, 0.04)
    # base body
    b.add(_block((-hw + aw * 0.5, hf, zr + tb * 0.5), (hw - aw * 0.5, H - tc + 0.01, zf), (r_body, r_body, r_body)))
    # back block, reclined
    rib = _Ribbon((hf, zr + tb / 2), recline, [((top - hf) / math.cos(math.radians(recline)), 0.0)],
                  bend=_pick_bend(b, "back_bend", 0.7, 1.0, 2.5))
    b.add(rib.box(-hw + 0.01, hw - 0.01, 0.0, rib.length, -tb / 2, tb / 2, r=(0.03, b.u("back_round", 0.02, 0.07), 0.04)))
    # arms
    arm = b.pick("arm_style", ["square", "rolled", "slope", "track"], [0.3, 0.3, 0.2, 0.2])
    ar = {"square": min(0.04, aw * 0.3), "rolled": aw * 0.45, "slope": 0.03, "track": 0.01}[arm]
    za_f = zf - (b.u("arm_set_back", 0.0, 0.06) if arm != "rolled" else 0.0)

    def slope(v):
        v = v.copy()
        if arm == "slope":
            k = np.clip((v[:, 2] - zr) / (za_f - zr), 0, 1)
            top_w = np.clip((v[:, 1] - H) / (ya - H), 0, 1)
            v[:, 1] -= 0.07 * k * top_w
        return v

    b.pair(_block((hw - aw, hf, zr + 0.02), (hw, ya, za_f), (ar * 0.7, ar, min(ar, 0.04)), (1, 2, 2), slope))
    if arm == "rolled":
        ro = aw * 0.62
        b.pair(P.cylinder(ro, (hw - aw * 0.5 + ro * 0.15, ya - ro * 0.7, zr + 0.05), (hw - aw * 0.5 + ro * 0.15, ya - ro * 0.7, zf + 0.012), 18))
    # seat cushions and back cushions
    sw = (W - 2 * aw) / n
    crown = b.u("crown", 0.005, 0.02)
    back_cush = b.flag("back_cushions", 0.65)
    tcb = b.u("back_cushion_t", 0.08, 0.15)
    z_back_face = float(rib.point(0.0, (H - hf) / math.cos(math.radians(recline)), tb / 2)[2])
    if back_cush:
        z_back_face += tcb * 0.85
    zs0 = z_back_face - 0.02
    for i in range(n):
        x0 = -hw + aw + i * sw
        cx = x0 + sw / 2
        b.add(_cushion((sw - 0.004, tc, zf - zs0 + 0.01), (cx, H - tc / 2, (zf + zs0) / 2 + 0.005), min(0.04, tc * 0.4), crown=crown))
        if back_cush:
            s0 = (H - hf) / math.cos(math.radians(recline)) - 0.02
            b.add(rib.box(x0 + 0.002 + (0.01 if i == 0 else 0.0), x0 + sw - 0.002 - (0.01 if i == n - 1 else 0.0), s0, rib.length - 0.03,
                          tb / 2 - 0.02, tb / 2 + tcb, r=(0.04, 0.05, tcb * 0.42)))
    if n == 1 and b.flag("wings", 0.3):
        wt = b.u("wing_t", 0.05, 0.08)
        wd = b.u("wing_depth", 0.18, 0.3)
        b.pair(rib.box(hw - wt - 0.005, hw - 0.005, (ya - hf - 0.08) / math.cos(math.radians(recline)), rib.length - 0.01,
                       -tb / 2, tb / 2 + wd, r=(0.02, 0.08, 0.06)))
    if feet != "plinth":
        _feet(b, hw - 0.06, zf - 0.06, zr + 0.06, hf, "bun" if feet == "bun" else "taper")


_BUILDERS = {
    "four_leg": _four_leg,
    "windsor": _windsor,
    "office": _office,
    "pedestal": _pedestal,
    "sled": _sled,
    "cantilever": _cantilever,
    "bar_stool": _bar_stool,
    "lounge": _lounge,
    "club": _club,
}


def generate(seed: int, subtype: str | None = None) -> tuple[trimesh.Trimesh, dict]:
    """A random chair, deterministic in ``seed``: (watertight normalized mesh, info).

    ``info`` = {"category": "chair", "subtype", "seed", "attempt", "params": {...}}; params holds
    every option and dimension drawn (JSON-serializable). If the union of a draw ever fails, the
    generator redraws the options deterministically (attempt 1, 2, ...) within the same sub-type.
    """
    seed = int(seed)
    if subtype is None:
        subtype = P.subtype_for(seed, SUBTYPES)
    if subtype not in SUBTYPES:
        raise ValueError(f"unknown chair subtype {subtype!r}; expected one of {SUBTYPES}")
    builder = _BUILDERS[subtype]
    err = None
    for attempt in range(6):  # a fresh design (options and sizes) per attempt
        b = _B(np.random.default_rng([seed, 1, attempt]))
        try:
            builder(b)
        except (ValueError, np.linalg.LinAlgError) as e:  # pragma: no cover - defensive
            err = e
            continue
        for jitter in range(3):  # then the same design, parts nudged by ~10 um against coincidences
            try:
                mesh = P.assemble(b.parts if jitter == 0 else _nudged(b.parts, (seed, attempt, jitter)))
            except ValueError as e:
                err = e
                continue
            info = {"category": "chair", "subtype": subtype, "seed": seed, "attempt": attempt,
                    "jitter": jitter, "params": b.params, "faces": int(len(mesh.faces))}
            return mesh, info
    raise RuntimeError(f"chair seed {seed} ({subtype}) failed after 6 attempts: {err}")  # pragma: no cover


def _nudged(parts, key):
    """Copies of ``parts`` each translated by its own tiny random offset (deterministic in key):
    breaks the exact coincidences (shared grid lines, touching rims) that make a union degenerate,
    without changing the design visibly (1e-5 on a ~1 m chair)."""
    rng = np.random.default_rng([int(k) for k in key] + [3])
    scale = 1e-5 * key[-1]
    return [trimesh.Trimesh(p.vertices + rng.normal(size=3) * scale, p.faces, process=False) for p in parts]
