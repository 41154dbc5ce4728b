"""Procedural cartoon animal heads (the paper's Sec. 6 application): ten sub-types built from the
watertight parts in ``parts.py``, one watertight mesh each.

Pose (../../shared/DESIGN.md): Y up, the face (eyes, snout, nose) looks toward +Z, the back of the
head is toward -Z, the head is symmetric about x = 0. Units before normalization: the head's
half width is about 0.5; ``parts.carve`` cuts the eye sockets and nostrils, ``parts.assemble``
unions the rest (eyeballs sit in their sockets) and normalizes the result (bounding-box centre at
the origin, bounding-box diagonal 1).

``generate(seed, subtype=None)`` is deterministic in ``seed``. The sub-type is drawn uniformly
from ``SUBTYPES`` unless given; everything else is drawn per sub-type:

* ``rabbit``: egg-shaped head with full cheeks, long cupped ears (upright, swept back or lop),
  small muzzle pads, tiny nose, optional buck teeth;
* ``cat``: wide-cheeked round head, big cupped triangular ears, small muzzle pads and chin, big
  eyes;
* ``tiger``: broad head with a cheek ruff of tufts, small round ears, big muzzle pads, broad nose,
  brow ridges;
* ``dog``: oval head, long muzzle with a lower jaw, ball nose, floppy or pointed ears;
* ``bear``: round head, small round ears high on the sides, a big protruding round muzzle;
* ``mouse``: small head, pointed snout, huge round flat ears;
* ``pig``: round head with jowls, flat disc snout with carved nostrils, triangular ears
  flopping forward;
* ``goat``: long head, long snout pointing down, horns (curved back, ram curl or short),
  small horizontal side ears, optional beard;
* ``deer``: long head, long snout, big side ears, branching antlers, moose-like palmate
  antlers, or none (a doe);
* ``elephant``: big round head with twin forehead domes, a trunk curling forward, huge flat
  ears, optional tusks.

Eyes are a socket carved into the head with an eyeball in it, a bulging eyeball, or a bare
dent; some sub-types add brow ridges. The head is a star-shaped blob (``_Head``: an ellipsoid's
radius times smooth bumps for cheeks, jowls or domes), so it is watertight by construction;
ears, snouts, trunks and palmate antlers are sweeps of (optionally cupped) ellipses along
Bezier curves (``_sweep``); horns, antler beams and tines are tapered tubes.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh

from . import parts as P

SUBTYPES: tuple[str, ...] = (
    "rabbit",
    "cat",
    "tiger",
    "dog",
    "bear",
    "mouse",
    "pig",
    "goat",
    "deer",
    "elephant",
)

MIN_T = 0.022  # minimum half thickness of ears, palms, tines (head half width ~0.5)
_X = np.array([1.0, 0.0, 0.0])
_Y = np.array([0.0, 1.0, 0.0])
_Z = np.array([0.0, 0.0, 1.0])


# ----------------------------------------------------------------------------------------------
# geometry helpers
# ----------------------------------------------------------------------------------------------


def _unit(v) -> np.ndarray:
    v = np.asarray(v, float)
    return v / (np.linalg.norm(v, axis=-1, keepdims=True) + 1e-12)


def _dir(az: float, el: float) -> np.ndarray:
    """Unit direction at azimuth ``az`` (degrees from +Z toward +X) and elevation ``el`` (up)."""
    a, e = math.radians(az), math.radians(el)
    return np.array([math.sin(a) * math.cos(e), math.sin(e), math.cos(a) * math.cos(e)])


class _Head:
    """A star-shaped head: the radius in direction d is an ellipsoid's (semi-axes ``radii``, the x
    semi-axis scaled by ``1 + pear * d_y``: pear < 0 widens the cheeks, > 0 the crown) times
    ``prod(1 + a * exp((d . c - 1) / w))`` over ``bumps`` (c, a, w). Any positive radius function
    gives a closed, non-self-intersecting surface, so the mesh is always watertight."""

    def __init__(self, radii, pear=0.0, bumps=(), center=(0.0, 0.0, 0.0)):
        self.radii = np.asarray(radii, float)
        self.pear = float(pear)
        self.bumps = [(_unit(c), float(a), float(w)) for c, a, w in bumps]
        self.center = np.asarray(center, float)

    def radius(self, d) -> np.ndarray:
        d = _unit(np.atleast_2d(d))
        rx, ry, rz = self.radii
        rxd = rx * (1.0 + self.pear * d[:, 1])
        r = 1.0 / np.sqrt((d[:, 0] / rxd) ** 2 + (d[:, 1] / ry) ** 2 + (d[:, 2] / rz) ** 2)
        for c, a, w in self.bumps:
            r = r * (1.0 + a * np.exp((d @ c - 1.0) / w))
        return r

    def point(self, d, offset=0.0) -> np.ndarray:
        """The surface point in direction ``d`` (moved ``offset`` further out along d)."""
        d = _unit(d)
        return self.center + d * (float(self.radius(d)[0]) + offset)

    def normal(self, d) -> np.ndarray:
        d = _unit(d)
        ref = _X if abs(d[0]) < 0.9 else _Y
        e1 = _unit(np.cross(d, ref))
        e2 = np.cross(d, e1)
        h = 1e-3
        t1 = self.point(d + h * e1) - self.point(d - h * e1)
        t2 = self.point(d + h * e2) - self.point(d - h * e2)
        n = _unit(np.cross(t1, t2))
        return n if n @ d > 0 else -n

    def mesh(self, subdivisions=4) -> trimesh.Trimesh:
        m = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
        d = _unit(m.vertices)
        return trimesh.Trimesh(self.center + d * self.radius(d)[:, None], m.faces, process=False)


def _bezier(ctrl, n=24, dense_end=True) -> np.ndarray:
    """(n, 3) points on the Bezier curve of control points ``ctrl``, evenly spaced in arc length
    (``dense_end``: spaced as sin(pi/2 * u), so rounded tips get enough rings)."""
    ctrl = np.asarray(ctrl, float)
    k = len(ctrl) - 1
    t = np.linspace(0.0, 1.0, 256)
    coef = np.array([math.comb(k, i) for i in range(k + 1)], float)
    basis = coef[None, :] * t[:, None] ** np.arange(k + 1) * (1 - t[:, None]) ** (k - np.arange(k + 1))
    pts = basis @ ctrl
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    u = np.linspace(0.0, 1.0, n)
    if dense_end:
        u = np.sin(u * np.pi / 2)
    tu = np.interp(u * cum[-1], cum, t)
    basis = coef[None, :] * tu[:, None] ** np.arange(k + 1) * (1 - tu[:, None]) ** (k - np.arange(k + 1))
    return basis @ ctrl


def _arc_fraction(path) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return cum / max(cum[-1], 1e-12)


def _cap(u, frac, floor=0.06) -> np.ndarray:
    """Radius multiplier rounding the last ``frac`` of a sweep into an elliptic cap."""
    u = np.asarray(u, float)
    x = np.clip((u - (1.0 - frac)) / max(frac, 1e-6), 0.0, 1.0)
    return np.maximum(np.sqrt(np.clip(1.0 - x**2, 0.0, 1.0)), floor)


def _sweep(path, half_w, half_t, side, front, cup=0.0, m=20) -> trimesh.Trimesh:
    """Loft of ellipses along ``path`` (K, 3): half width ``half_w`` along ``side`` (made normal
    to the path), half thickness ``half_t`` along the third axis (signed toward ``front``).
    ``cup`` (absolute, per ring) shifts each ellipse point by cup * u^2 toward ``front`` (u = the
    point's across coordinate in [-1, 1]): the edges curl forward, the section becomes a crescent
    (a cupped ear). The shear (x, y) -> (x, y + c x^2) is one-to-one, so sections stay simple."""
    path = np.asarray(path, float)
    k = len(path)
    hw = np.broadcast_to(np.asarray(half_w, float), (k,))
    ht = np.broadcast_to(np.asarray(half_t, float), (k,))
    cp = np.broadcast_to(np.asarray(cup, float), (k,))
    t = _unit(np.gradient(path, axis=0))
    side = np.asarray(side, float)
    w_ax = _unit(side[None, :] - (t @ side)[:, None] * t)
    t_ax = np.cross(t, w_ax)
    if float(np.mean(t_ax @ np.asarray(front, float))) < 0:
        t_ax = -t_ax
    ang = np.linspace(0.0, 2 * np.pi, m, endpoint=False)
    u, v = np.cos(ang), np.sin(ang)
    rings = [path[i] + (hw[i] * u)[:, None] * w_ax[i] + (ht[i] * v + cp[i] * u**2)[:, None] * t_ax[i]
             for i in range(k)]
    return P.loft(rings)


def _tube(path, r0, r1, sections=14, power=1.0) -> trimesh.Trimesh:
    """A tapered tube (horn, antler beam, tine): radius r0 at the start to r1 at the end."""
    path = np.asarray(path, float)
    u = _arc_fraction(path)
    return P.tube(path, r0 + (r1 - r0) * u**power, sections=sections)


# ----------------------------------------------------------------------------------------------
# sampling context
# ----------------------------------------------------------------------------------------------


class _B(P.Draws):
    """Random draws (recorded into ``params``), the parts, the cutters carved out of them, and the
    parts added after carving (eyeballs)."""

    def __init__(self, rng: np.random.Generator):
        super().__init__(rng)
        self.cutters: list[trimesh.Trimesh] = []
        self.after: list[trimesh.Trimesh] = []
        self.landmarks: dict[str, np.ndarray] = {"head": np.zeros(3)}

    def mark(self, name, point):
        """Record a landmark (before normalization): head centre, right eye, muzzle tip."""
        self.landmarks[name] = np.asarray(point, float).copy()

    def pair(self, *meshes, into=None):
        """Add parts built on the +x side together with their mirror images."""
        dest = self.parts if into is None else into
        for m in meshes:
            if m is not None:
                dest.append(m)
                dest.append(P.mirror_x(m))


# ----------------------------------------------------------------------------------------------
# shared head components
# ----------------------------------------------------------------------------------------------


def _head(b: _B, rx, ry_rel, rz_rel, pear, cheeks=(0.0, 0.0), extra=()) -> _Head:
    """Draw the head blob: half width in ``rx`` (lo, hi), height and depth relative to it, pear
    factor, cheek bump amplitude range; ``extra`` = more (direction, amplitude, width) bumps."""
    hx = b.u("head_rx", *rx)
    hy = hx * b.u("head_ry_rel", *ry_rel)
    hz = hx * b.u("head_rz_rel", *rz_rel)
    pr = b.u("head_pear", *pear)
    bumps = list(extra)
    if cheeks[1] > 0:
        a = b.u("cheek_bulge", *cheeks)
        az, el = b.u("cheek_az", 48, 72), b.u("cheek_el", -35, -15)
        for s in (1, -1):
            bumps.append((_dir(s * az, el), a, 0.12))
    head = _Head((hx, hy, hz), pr, bumps)
    b.add(head.mesh(4))
    return head


def _eyes(b: _B, head: _Head, az, el, r, styles=("socket", "bulge", "dent"), weights=None, brow_p=0.0):
    """Two eyes at (azimuth, elevation) ranges on the head, radius range ``r``."""
    a, e, rr = b.u("eye_az", *az), b.u("eye_el", *el), b.u("eye_r", *r)
    style = b.pick("eye_style", styles, weights)
    d = _dir(a, e)
    s = head.point(d)
    n = head.normal(d)
    b.mark("eye", s)
    if style == "socket":
        big = rr * 1.3
        b.pair(P.sphere(big, s + n * 0.38 * big, 3), into=b.cutters)
        b.pair(P.sphere(rr, s - n * 0.72 * big, 3), into=b.after)
    elif style == "bulge":
        b.pair(P.sphere(rr, s - n * 0.35 * rr, 3))
        if b.flag("eyelid", 0.5):  # an upper lid: a flattened shell over the ball's top
            lid = P.ellipsoid((rr * 1.12, rr * 0.62, rr * 1.05), s - n * 0.3 * rr + _Y * 0.42 * rr,
                              _frame(n), 3)
            b.pair(lid)
    else:  # a bare dent (closed, sleepy or painted-on eyes)
        big = rr * 1.15
        b.pair(P.sphere(big, s + n * 0.62 * big, 3), into=b.cutters)
    if brow_p and b.flag("brow", brow_p):
        rb = b.u("brow_r", 0.22, 0.4) * rr
        lift = b.u("brow_lift", 1.2, 1.8) * rr
        pts = []
        for t in np.linspace(-1, 1, 9):
            dd = _unit(d + _unit(np.cross(n, _Y)) * t * 1.6 * rr + _Y * lift * (1 - 0.35 * t * t))
            pts.append(head.point(dd, -0.2 * rb))
        b.pair(P.tube(np.array(pts), rb * (1 - 0.45 * np.linspace(-1, 1, 9) ** 2), sections=10))
    return d, s, rr


def _frame(forward) -> np.ndarray:
    """A rotation whose z axis is ``forward`` and whose y axis is as close to up as possible."""
    z = _unit(forward)
    x = _unit(np.cross(_Y, z)) if abs(z[1]) < 0.99 else _X
    y = np.cross(z, x)
    return np.column_stack([x, y, z])


def _ear(b: _B, head: _Head, prefix: str, az, el, length, width, thick, kind, tilt_out, tilt_back,
         yaw=(0.0, 0.0), cup=(0.0, 0.0), bend=(0.0, 0.0), embed=0.35):
    """One upright-ish ear (mirrored): base on the head at (az, el), pointing up, tilted outward
    and back by the given degrees, its opening turned outward by ``yaw``. ``kind`` sets the
    outline: long (rabbit), pointed (triangle), round (disc), oval (pointed oval)."""
    a, e = b.u(f"{prefix}_az", *az), b.u(f"{prefix}_el", *el)
    L, W = b.u(f"{prefix}_len", *length), b.u(f"{prefix}_w", *width)
    T = max(b.u(f"{prefix}_t", *thick), MIN_T)
    to, tb = b.u(f"{prefix}_tilt_out", *tilt_out), b.u(f"{prefix}_tilt_back", *tilt_back)
    yw = b.u(f"{prefix}_yaw", *yaw) if yaw[1] > yaw[0] else yaw[0]
    cp = b.u(f"{prefix}_cup", *cup) if cup[1] > cup[0] else cup[0]
    bd = b.u(f"{prefix}_bend", *bend) if bend[1] > bend[0] else bend[0]
    base = head.point(_dir(a, e))
    axis = P.rotation("x", -tb) @ (P.rotation("z", -to) @ _Y)  # tilt out toward +x, back toward -z
    opening = _unit(P.rotation("y", yw) @ (P.rotation("x", -tb) @ _Z))
    back = _unit(np.cross(_unit(np.cross(axis, opening)), axis))  # the ear's front, made normal
    p0 = base - axis * embed * W
    p2 = base + axis * L
    p1 = (p0 + p2) / 2 - back * bd * L
    path = _bezier([p0, p1, p2], 22)
    s = np.clip((_arc_fraction(path) * (L + embed * W) - embed * W) / L, -1.0, 1.0)
    sp = np.clip(s, 0.0, 1.0)
    if kind == "long":
        f = (0.62 + 0.38 * np.sin(np.pi / 2 * np.minimum(sp / 0.4, 1.0))) * _cap(sp, 0.45, 0.08)
    elif kind == "pointed":
        f = np.maximum((1.0 - sp) * (1.0 + 0.3 * np.sin(np.pi * sp)), 0.06)
    elif kind == "round":
        f = np.maximum(np.sqrt(np.clip(1.0 - (2 * sp - 1) ** 2, 0.0, 1.0)), np.where(sp < 0.5, 0.72, 0.08))
    else:  # oval: widest at 40 %, a pointed-round tip
        f = np.maximum(np.sin(np.pi * (0.2 + 0.8 * sp)) ** 0.75, 0.07)
    hw = W * f
    ht = np.maximum(T * (1.0 - 0.45 * sp), MIN_T) * np.minimum(1.0, 0.4 + 3 * f)
    ht = np.minimum(ht, hw * 0.9)
    cups = cp * hw * np.clip(s / 0.2, 0.0, 1.0)
    side = np.cross(axis, opening)
    b.pair(_sweep(path, hw, ht, side, opening, cups, m=22))
    return base, axis


def _hanging_ear(b: _B, head: _Head, prefix: str, az, el, length, width, thick, fwd=(0.0, 0.0), kind="oval"):
    """A floppy ear (mirrored): from the top of the head along its side, then hanging down."""
    a, e = b.u(f"{prefix}_az", *az), b.u(f"{prefix}_el", *el)
    L, W = b.u(f"{prefix}_len", *length), b.u(f"{prefix}_w", *width)
    T = max(b.u(f"{prefix}_t", *thick), MIN_T)
    fw = b.u(f"{prefix}_fwd", *fwd) if fwd[1] > fwd[0] else fwd[0]
    gap = T * 0.8
    els = np.linspace(e, min(e - 20.0, 5.0), 8)
    top = [head.point(_dir(a, x), gap * min(1.0, k / 2) - (1 - min(1.0, k / 2)) * 2 * T)
           for k, x in enumerate(els)]
    lo = top[-1]
    out = _unit(np.array([head.normal(_dir(a, els[-1]))[0], 0.0, 0.0]) + 1e-9)
    drop = max(L - np.linalg.norm(np.diff(np.array(top), axis=0), axis=1).sum(), 0.3 * L)
    end = lo + np.array([0.0, -drop, fw * drop]) + out * 0.12 * drop
    ctrl = np.array(top + [lo + (end - lo) * 0.5 + out * 0.1 * drop, end])
    path = _bezier(ctrl, 26)
    sp = _arc_fraction(path)
    if kind == "long":
        f = (0.55 + 0.45 * np.sin(np.pi / 2 * np.minimum(sp / 0.45, 1.0))) * _cap(sp, 0.4, 0.08)
    else:
        f = (0.5 + 0.5 * np.sin(np.pi / 2 * np.minimum(sp / 0.5, 1.0))) * _cap(sp, 0.5, 0.08)
    hw = W * f
    ht = np.minimum(np.maximum(T * (1.0 - 0.3 * sp), MIN_T), hw * 0.9)
    b.pair(_sweep(path, hw, ht, _Z, _X, 0.0, m=20))


def _muzzle(b: _B, head: _Head, length, w0, h0, taper, drop, y0, tip_frac=0.45, prefix="snout"):
    """A long muzzle along +z from inside the head: elliptic sections tapering to a rounded tip,
    pointing down by ``drop`` (a fraction of the length). Returns (tip, tip half width, tip half
    height, tip tangent, path, half widths, half heights)."""
    L = b.u(f"{prefix}_len", *length)
    W0, H0 = b.u(f"{prefix}_w", *w0), b.u(f"{prefix}_h", *h0)
    tp = b.u(f"{prefix}_taper", *taper)
    dr = b.u(f"{prefix}_drop", *drop)
    yb = b.u(f"{prefix}_y", *y0) * head.radii[1]
    zf = head.point(_unit([0.0, yb / head.radii[1] * 0.8, 1.0]))[2]
    p0 = np.array([0.0, yb + 0.1 * H0, 0.35 * zf])
    p2 = np.array([0.0, yb - dr * L, zf + L])
    p1 = np.array([0.0, yb - 0.15 * dr * L, zf + 0.35 * L])
    path = _bezier([p0, p1, p2], 24)
    u = _arc_fraction(path)
    total = np.linalg.norm(np.diff(path, axis=0), axis=1).sum()
    frac = min(tip_frac, (1 - tp) * max(W0, H0) * 1.1 / total)
    g = _cap(u, frac, 0.1)
    hw = W0 * (1 - tp * u) * g
    hh = H0 * (1 - tp * u) * g
    b.add(_sweep(path, hw, hh, _X, _Y, 0.0, m=24))
    b.mark("muzzle", path[-1])
    tangent = _unit(path[-1] - path[-3])
    return path[-1], W0 * (1 - tp), H0 * (1 - tp), tangent, path, hw, hh


def _pads(b: _B, head: _Head, r, spread, el, chin_p=0.8, nose=(0.4, 0.6)):
    """Short cat / rabbit / tiger muzzle: two whisker pads side by side under a small nose, and a
    chin under them."""
    rp = b.u("pad_r", *r)
    sp = b.u("pad_spread", *spread)
    e = b.u("pad_el", *el)
    face = head.point(_dir(0.0, e))
    c = face + np.array([sp * rp, 0.0, -0.3 * rp])
    b.pair(P.ellipsoid((rp, rp * 0.85, rp * 0.95), c, None, 3))
    nr = b.u("nose_r", *nose) * rp
    nose_c = face + np.array([0.0, 0.75 * rp, 0.35 * rp])
    b.mark("muzzle", nose_c)
    b.add(P.ellipsoid((nr * 1.25, nr * 0.8, nr * 0.9), nose_c, None, 2))
    chin = None
    if b.flag("chin", chin_p):
        chin = face + np.array([0.0, -0.9 * rp, -0.45 * rp])
        b.add(P.ellipsoid((rp * 0.8, rp * 0.55, rp * 0.75), chin, None, 3))
    return face, c, rp


def _neck(b: _B, head: _Head, p=0.5):
    if not b.flag("neck", p):
        return
    hx, hy, hz = head.radii
    rn = b.u("neck_r", 0.5, 0.72) * hx
    ln = b.u("neck_len", 0.35, 0.7) * hy
    lean = b.u("neck_lean", 0.1, 0.45)
    top = np.array([0.0, -0.2 * hy, -0.25 * hz])
    bot = np.array([0.0, -hy - ln, -0.25 * hz - lean * (hy + ln)])
    b.add(P.frustum(rn, rn * b.u("neck_flare", 1.0, 1.2), top, bot, sections=28))


# ----------------------------------------------------------------------------------------------
# sub-types
# ----------------------------------------------------------------------------------------------


def _rabbit(b: _B):
    head = _head(b, (0.38, 0.48), (0.88, 1.05), (0.95, 1.15), (-0.2, 0.05), cheeks=(0.06, 0.16))
    style = b.pick("ears", ("upright", "swept", "lop"), (0.55, 0.25, 0.2))
    if style == "lop":
        _hanging_ear(b, head, "ear", (55, 80), (50, 65), (0.8, 1.2), (0.14, 0.2), (0.035, 0.05),
                     fwd=(-0.1, 0.15), kind="long")
    else:
        back = (0.0, 18.0) if style == "upright" else (30.0, 55.0)
        _ear(b, head, "ear", (18, 40), (58, 75), (0.85, 1.45), (0.12, 0.19), (0.035, 0.05), "long",
             tilt_out=(0, 22), tilt_back=back, yaw=(0, 30), cup=(0.3, 0.9), bend=(0.0, 0.18))
    face, _, rp = _pads(b, head, (0.1, 0.14), (0.55, 0.75), (-22, -10), chin_p=0.6, nose=(0.35, 0.5))
    if b.flag("teeth", 0.6):
        tw, tl = b.u("tooth_w", 0.035, 0.05), b.u("tooth_len", 0.06, 0.1)
        c = face + np.array([0.55 * tw, -0.6 * rp - 0.4 * tl, 0.15 * rp])
        b.pair(P.box((tw, tl, 0.05), c))
    _eyes(b, head, (30, 45), (8, 24), (0.07, 0.1))
    _neck(b, head, 0.4)


def _cat(b: _B):
    head = _head(b, (0.44, 0.54), (0.78, 0.92), (0.8, 0.95), (-0.3, -0.1), cheeks=(0.04, 0.12))
    _ear(b, head, "ear", (38, 58), (42, 58), (0.32, 0.55), (0.2, 0.3), (0.04, 0.06), "pointed",
         tilt_out=(8, 35), tilt_back=(-5, 15), yaw=(5, 30), cup=(0.4, 0.8), bend=(-0.05, 0.1))
    _pads(b, head, (0.08, 0.12), (0.6, 0.8), (-24, -12), chin_p=0.8, nose=(0.45, 0.6))
    _eyes(b, head, (24, 36), (6, 20), (0.09, 0.13), weights=(0.55, 0.3, 0.15))
    if b.flag("tufts", 0.3):
        _tufts(b, head, 2, (0.08, 0.14))
    _neck(b, head, 0.4)


def _tufts(b: _B, head: _Head, n, length):
    """Cheek ruff: ``n`` flat, pointed tufts of fur per side, fanning out and down from the lower
    cheeks."""
    for k in range(n):
        a = b.u(f"tuft{k}_az", 72, 100)
        e = b.u(f"tuft{k}_el", -40 + 14 * k, -26 + 14 * k)
        L = b.u(f"tuft{k}_len", *length)
        d = _dir(a, e)
        s = head.point(d)
        out = _unit(d + np.array([0.0, -0.45, -0.45]))
        path = _bezier([s - d * 0.12, s + out * 0.5 * L + _Y * 0.03, s + out * L], 12, False)
        sp = np.clip((_arc_fraction(path) * (L + 0.12) - 0.12) / L, 0.0, 1.0)
        hw = np.maximum(0.7 * L * (1.0 - sp), 0.025)
        ht = np.minimum(np.full_like(sp, 0.035), hw * 0.9)
        b.pair(_sweep(path, hw, ht, _Y, d, 0.0, m=16))


def _tiger(b: _B):
    head = _head(b, (0.5, 0.6), (0.76, 0.9), (0.82, 0.98), (-0.3, -0.12), cheeks=(0.1, 0.2))
    _tufts(b, head, b.i("tufts", 2, 3), (0.12, 0.2))
    _ear(b, head, "ear", (48, 66), (42, 58), (0.2, 0.3), (0.12, 0.17), (0.04, 0.055), "round",
         tilt_out=(15, 40), tilt_back=(0, 15), yaw=(0, 20), cup=(0.3, 0.7))
    _pads(b, head, (0.13, 0.18), (0.55, 0.75), (-26, -14), chin_p=0.9, nose=(0.5, 0.7))
    _eyes(b, head, (24, 34), (10, 22), (0.06, 0.085), weights=(0.5, 0.35, 0.15), brow_p=0.7)
    _neck(b, head, 0.5)


def _dog(b: _B):
    head = _head(b, (0.4, 0.5), (0.85, 1.02), (0.88, 1.08), (-0.05, 0.12))
    tip, tw, th, tan, path, hw, hh = _muzzle(b, head, (0.28, 0.6), (0.17, 0.24), (0.18, 0.26),
                                              (0.05, 0.25), (0.0, 0.2), (-0.38, -0.18))
    if b.flag("jaw", 0.7):  # a lower jaw under the muzzle, shorter and flatter: a mouth line
        k = int(len(path) * b.u("jaw_len", 0.7, 0.88))
        u = np.linspace(0.0, 1.0, k)
        j = path[:k] - (hh[:k] * 0.75)[:, None] * _Y
        g = _cap(u, 0.3, 0.15)
        b.add(_sweep(j, hw[:k] * 0.82 * g, hh[:k] * 0.55 * g, _X, _Y, 0.0, m=20))
    nr = b.u("nose_r", 0.6, 0.85) * min(tw, th)
    b.add(P.ellipsoid((nr * 1.15, nr * 0.85, nr * 0.8), tip - tan * 0.25 * nr + _Y * 0.45 * th, None, 3))
    if b.pick("ears", ("floppy", "pointed"), (0.55, 0.45)) == "floppy":
        _hanging_ear(b, head, "ear", (62, 85), (45, 65), (0.45, 0.8), (0.13, 0.2), (0.035, 0.05),
                     fwd=(-0.05, 0.25))
    else:
        _ear(b, head, "ear", (38, 58), (45, 62), (0.35, 0.6), (0.15, 0.22), (0.04, 0.055), "pointed",
             tilt_out=(5, 30), tilt_back=(0, 20), yaw=(0, 25), cup=(0.3, 0.7), bend=(-0.05, 0.1))
    _eyes(b, head, (26, 40), (12, 26), (0.06, 0.09), brow_p=0.5)
    _neck(b, head, 0.5)


def _bear(b: _B):
    head = _head(b, (0.5, 0.58), (0.86, 1.0), (0.85, 1.0), (-0.12, 0.05), cheeks=(0.03, 0.1))
    _ear(b, head, "ear", (42, 62), (48, 64), (0.2, 0.32), (0.13, 0.2), (0.045, 0.06), "round",
         tilt_out=(15, 45), tilt_back=(-5, 15), yaw=(0, 25), cup=(0.25, 0.6))
    e = b.u("muzzle_el", -24, -10)
    face = head.point(_dir(0.0, e))
    mx, my, mz = b.u("muzzle_w", 0.2, 0.3), b.u("muzzle_h", 0.15, 0.22), b.u("muzzle_d", 0.18, 0.3)
    c = face + np.array([0.0, 0.0, mz * 0.35])
    b.add(P.ellipsoid((mx, my, mz), c, None, 3))
    nr = b.u("nose_r", 0.4, 0.6) * my
    b.add(P.ellipsoid((nr * 1.3, nr * 0.85, nr), c + np.array([0.0, 0.55 * my, 0.8 * mz]), None, 3))
    b.mark("muzzle", c + np.array([0.0, 0.0, mz]))
    _eyes(b, head, (22, 34), (10, 24), (0.05, 0.075), weights=(0.45, 0.4, 0.15), brow_p=0.3)
    _neck(b, head, 0.5)


def _mouse(b: _B):
    head = _head(b, (0.36, 0.45), (0.85, 1.0), (1.0, 1.2), (-0.05, 0.15), cheeks=(0.0, 0.08))
    tip, tw, th, tan, *_ = _muzzle(b, head, (0.25, 0.5), (0.19, 0.25), (0.16, 0.22), (0.65, 0.8),
                                   (-0.05, 0.1), (-0.35, -0.15), tip_frac=0.3)
    nr = b.u("nose_r", 0.045, 0.07)
    b.add(P.sphere(nr, tip - tan * 0.3 * nr, 2))
    _ear(b, head, "ear", (40, 62), (35, 55), (0.45, 0.75), (0.22, 0.36), (0.035, 0.045), "round",
         tilt_out=(25, 55), tilt_back=(0, 20), yaw=(0, 25), cup=(0.15, 0.4), embed=0.15)
    _eyes(b, head, (30, 45), (12, 26), (0.06, 0.09), weights=(0.3, 0.6, 0.1))
    _neck(b, head, 0.3)


def _pig(b: _B):
    jowl = b.u("jowls", 0.05, 0.16)
    head = _head(b, (0.5, 0.6), (0.8, 0.95), (0.85, 1.0), (-0.2, 0.0),
                 extra=[(_dir(s * 55, -40), jowl, 0.15) for s in (1, -1)])
    rs = b.u("snout_r", 0.15, 0.22)
    asp = b.u("snout_aspect", 0.7, 0.95)
    ls = b.u("snout_len", 0.08, 0.22)
    e = b.u("snout_el", -18, -5)
    face = head.point(_dir(0.0, e))
    rim = min(0.045, 0.4 * ls + 0.01)
    z0, z1 = 0.4 * face[2], face[2] + ls
    zs = np.concatenate([np.linspace(z0, z1 - rim, 6), z1 - rim + rim * np.sin(np.linspace(0, np.pi / 2, 7)[1:])])
    g = np.ones_like(zs)
    g[6:] = (rs - rim + rim * np.cos(np.linspace(0, np.pi / 2, 7)[1:])) / rs
    path = np.column_stack([np.zeros_like(zs), np.full_like(zs, face[1]), zs])
    b.add(_sweep(path, rs * g, rs * asp * g, _X, _Y, 0.0, m=32))
    b.mark("muzzle", path[-1])
    nd = b.u("nostril_depth", 0.04, 0.08)
    nrx = b.u("nostril_w", 0.18, 0.3) * rs
    b.pair(P.ellipsoid((nrx, nrx * 1.4 * asp, nd), (0.4 * rs, face[1], z1), None, 2), into=b.cutters)
    _ear(b, head, "ear", (40, 60), (40, 58), (0.3, 0.5), (0.18, 0.27), (0.04, 0.055), "pointed",
         tilt_out=(15, 45), tilt_back=(-60, -20), yaw=(0, 25), cup=(0.2, 0.6), bend=(-0.15, 0.0))
    _eyes(b, head, (26, 38), (14, 28), (0.045, 0.07), weights=(0.4, 0.3, 0.3))
    _neck(b, head, 0.4)


def _horn(b: _B, head: _Head):
    style = b.pick("horns", ("curved", "ram", "short"), (0.5, 0.3, 0.2))
    ram = style == "ram"
    a, e = b.u("horn_az", *((28, 42) if ram else (16, 34))), b.u("horn_el", *((50, 64) if ram else (58, 74)))
    r0 = b.u("horn_r", *((0.075, 0.1) if ram else (0.055, 0.09)))
    d = _dir(a, e) + np.array([0.0, 0.0, -0.25])
    base = head.point(_unit(d))
    n = head.normal(_unit(d))
    # the plane the horn curls in: tilted outward from the vertical by the splay (a ram's curl
    # runs down the side of the head)
    splay = math.radians(b.u("horn_splay", *((50, 72) if ram else (5, 30))))
    up = _unit(np.array([math.sin(splay), math.cos(splay), -0.15]))
    back = _unit(np.cross(np.array([math.cos(splay), -math.sin(splay), 0.0]), up))  # -z-ish
    if back[2] > 0:
        back = -back
    out = _unit(np.cross(up, back))
    if out[0] < 0:
        out = -out
    if style == "short":
        L = b.u("horn_len", 0.2, 0.4)
        path = _bezier([base - n * r0, base + up * 0.5 * L, base + up * 0.8 * L + back * 0.35 * L], 12, False)
        tip = 0.2
    else:
        if style == "curved":
            R, phi = b.u("horn_R", 0.3, 0.55), math.radians(b.u("horn_sweep", 70, 130))
            drift = b.u("horn_drift", 0.0, 0.15)
            shrink = 0.0
        else:
            R, phi = b.u("horn_R", 0.24, 0.34), math.radians(b.u("horn_sweep", 220, 290))
            drift = b.u("horn_drift", 0.1, 0.2)
            shrink = 0.35
        t = np.linspace(0.0, 1.0, 28)
        rr = R * (1 - shrink * t)
        ang = phi * t
        path = (base[None, :] - n[None, :] * r0 + (rr * np.sin(ang))[:, None] * up
                + (rr * (1 - np.cos(ang)))[:, None] * back + (drift * t * R * 3)[:, None] * out)
        tip = 0.18
    b.pair(_tube(path, r0, max(r0 * tip, 0.02), sections=14, power=1.4))


def _goat(b: _B):
    head = _head(b, (0.34, 0.42), (0.95, 1.12), (1.0, 1.2), (-0.05, 0.15))
    tip, tw, th, tan, path, hw, hh = _muzzle(b, head, (0.25, 0.45), (0.2, 0.27), (0.22, 0.3),
                                              (0.1, 0.3), (0.3, 0.7), (-0.25, 0.0))
    b.add(P.ellipsoid((tw * 0.9, th * 0.6, th * 0.6), tip - tan * 0.2 * th + _Y * 0.35 * th, None, 2))
    _horn(b, head)
    _ear(b, head, "ear", (72, 92), (18, 40), (0.28, 0.45), (0.09, 0.14), (0.035, 0.045), "oval",
         tilt_out=(70, 105), tilt_back=(0, 30), yaw=(0, 30), cup=(0.2, 0.5))
    if b.flag("beard", 0.6):
        k = int(len(path) * b.u("beard_at", 0.25, 0.5))
        top = path[k] - _Y * hh[k] * 0.6
        lb = b.u("beard_len", 0.25, 0.5)
        rb = b.u("beard_r", 0.07, 0.11)
        b.add(_tube(_bezier([top + _Y * 0.5 * rb, top - _Y * 0.5 * lb, top - _Y * lb + _Z * 0.12 * lb], 12, False),
                    rb, 0.03, sections=12, power=0.7))
    _eyes(b, head, (42, 58), (14, 28), (0.055, 0.08), weights=(0.45, 0.45, 0.1))
    _neck(b, head, 0.5)


def _antlers(b: _B, head: _Head):
    style = b.pick("antlers", ("branching", "palmate", "none"), (0.55, 0.25, 0.2))
    if style == "none":
        return
    a, e = b.u("antler_az", 18, 32), b.u("antler_el", 62, 78)
    d = _unit(_dir(a, e) + np.array([0.0, 0.0, -0.15]))
    base = head.point(d)
    n = head.normal(d)
    r0 = b.u("antler_r", 0.045, 0.065)
    if style == "branching":
        L = b.u("antler_len", 0.8, 1.4)
        out, back = b.u("antler_out", 0.35, 0.8), b.u("antler_back", 0.1, 0.45)
        ctrl = [base - n * r0, base + np.array([out * 0.5, 0.55, -back]) * L * 0.5,
                base + np.array([out, 0.8, -back * 0.4 + 0.1]) * L * 0.75,
                base + np.array([out * 1.1, 1.0, 0.15]) * L * 0.8]
        beam = _bezier(ctrl, 30, False)
        b.pair(_tube(beam, r0, 0.022, sections=12))
        ntines = b.i("tines", 2, 4)
        lt = b.u("tine_len", 0.22, 0.42)
        for k in range(ntines):
            s = 0.25 + 0.6 * k / max(ntines - 1, 1) + b.u(f"tine{k}_jit", -0.05, 0.05)
            i = int(np.clip(s, 0.05, 0.95) * (len(beam) - 1))
            p = beam[i]
            tang = _unit(beam[min(i + 1, len(beam) - 1)] - beam[max(i - 1, 0)])
            tdir = _unit(np.array([0.1, 1.0, b.u(f"tine{k}_fwd", 0.1, 0.7)]) - 0.4 * tang)
            ln = lt * (1.0 - 0.35 * k / max(ntines, 1))
            rt = max(r0 * (1 - 0.6 * s) * 0.85, 0.024)
            b.pair(_tube([p - tdir * rt * 0.5, p + tdir * ln * 0.55 + tang * 0.05 * ln, p + tdir * ln],
                         rt, 0.018, sections=10))
    else:  # palmate (moose): a short beam, then a broad flat palm with tines along its rim
        lb = b.u("beam_len", 0.18, 0.3)
        p1 = base + np.array([0.8, 0.45, -0.1]) * lb
        b.pair(_tube([base - n * r0, (base + p1) / 2, p1], r0 * 1.2, r0 * 1.1, sections=12))
        lp = b.u("palm_len", 0.45, 0.75)
        wp = b.u("palm_w", 0.16, 0.26)
        rise = b.u("palm_rise", 0.25, 0.6)
        path = _bezier([p1 - np.array([0.05, 0.02, 0.0]), p1 + np.array([0.5, rise * 0.4, -0.05]) * lp,
                        p1 + np.array([0.9, rise, 0.05]) * lp], 20)
        u = _arc_fraction(path)
        f = np.maximum(np.sin(np.pi * (0.12 + 0.88 * u)) ** 0.6, 0.12)
        hw = wp * f
        ht = np.minimum(np.full_like(u, max(0.03, MIN_T)), hw * 0.8)
        side = _unit(np.array([0.0, 0.6, -1.0]))
        b.pair(_sweep(path, hw, ht, side, _Y, hw * 0.25, m=20))
        for k in range(b.i("palm_tines", 3, 5)):
            s = 0.25 + 0.7 * k / 4
            i = int(s * (len(path) - 1))
            p = path[i]
            tang = _unit(path[min(i + 1, len(path) - 1)] - path[max(i - 1, 0)])
            w_ax = _unit(side - (side @ tang) * tang)
            if w_ax[1] < 0:
                w_ax = -w_ax
            edge = p + w_ax * hw[i] * 0.8
            ln = b.u(f"palm_tine{k}_len", 0.1, 0.2)
            b.pair(_tube([edge - w_ax * 0.03, edge + w_ax * ln], 0.035, 0.016, sections=10))


def _deer(b: _B):
    head = _head(b, (0.32, 0.4), (0.9, 1.05), (1.05, 1.25), (-0.05, 0.1))
    tip, tw, th, tan, *_ = _muzzle(b, head, (0.35, 0.6), (0.17, 0.23), (0.19, 0.25), (0.25, 0.45),
                                   (0.05, 0.35), (-0.3, -0.1))
    nr = b.u("nose_r", 0.7, 0.9) * min(tw, th)
    b.add(P.ellipsoid((nr * 1.1, nr * 0.8, nr * 0.8), tip - tan * 0.3 * nr + _Y * 0.3 * th, None, 3))
    _ear(b, head, "ear", (62, 82), (32, 52), (0.38, 0.62), (0.14, 0.21), (0.035, 0.045), "oval",
         tilt_out=(40, 75), tilt_back=(0, 25), yaw=(0, 35), cup=(0.4, 0.8))
    _antlers(b, head)
    _eyes(b, head, (42, 58), (14, 30), (0.055, 0.08), weights=(0.5, 0.4, 0.1))
    _neck(b, head, 0.55)


def _elephant(b: _B):
    dome = b.u("dome", 0.04, 0.12)
    head = _head(b, (0.5, 0.6), (0.9, 1.05), (0.85, 1.0), (0.0, 0.12),
                 extra=[(_dir(s * 25, 55), dome, 0.08) for s in (1, -1)])
    hz = head.radii[2]
    r0 = b.u("trunk_r", 0.15, 0.2)
    r1 = r0 * b.u("trunk_taper", 0.4, 0.6)
    L = b.u("trunk_len", 0.9, 1.4)
    curl = b.u("trunk_curl", 0.0, 0.45)
    reach = b.u("trunk_reach", 0.2, 0.5)
    face = head.point(_dir(0.0, b.u("trunk_el", -12, 5)))
    b.mark("muzzle", face)  # the root of the trunk
    p0 = face - _Z * 0.45 * hz
    ctrl = [p0, face + np.array([0.0, -0.05, 0.4 * reach]) * L,
            face + np.array([0.0, -0.75, reach * 0.6]) * L,
            face + np.array([0.0, -0.85 + curl, reach + curl * 0.6]) * L]
    path = _bezier(ctrl, 30, False)
    u = _arc_fraction(path)
    rim = min(0.4 * r1, 0.03)
    r = r0 + (r1 - r0) * u
    b.add(_sweep(path, r, r, _X, _Y, 0.0, m=20))
    tan = _unit(path[-1] - path[-2])
    b.add(P.ellipsoid((r1 + rim * 0.2, r1 + rim * 0.2, rim), path[-1], _frame(tan), 2))
    b.pair(P.sphere(r1 * 0.32, path[-1] + tan * rim * 0.9 + _frame(tan)[:, 0] * r1 * 0.4, 2), into=b.cutters)
    # ears: big flat flaps at the sides, facing forward
    ea, ee = b.u("ear_az", 72, 92), b.u("ear_el", 0, 25)
    er = b.u("ear_r", 0.32, 0.5)
    et = max(b.u("ear_t", 0.035, 0.05), MIN_T)
    base = head.point(_dir(ea, ee))
    droop = b.u("ear_droop", 0.2, 0.7)
    ax = _unit(np.array([1.0, -droop, -b.u("ear_back", 0.1, 0.5)]))
    p0, p2 = base - ax * 0.25 * er, base + ax * 1.6 * er
    path = _bezier([p0, (p0 + p2) / 2 + np.array([0.0, 0.0, -0.08]), p2], 22)
    sp = _arc_fraction(path)
    f = np.maximum(np.sin(np.pi * (0.18 + 0.82 * sp)) ** 0.55, 0.1)
    hw = er * f
    ht = np.minimum(np.full_like(sp, et), hw * 0.8)
    b.pair(_sweep(path, hw, ht, _Y, _Z, -0.25 * hw * np.clip(sp / 0.3, 0, 1), m=22))
    if b.flag("tusks", 0.6):
        lt = b.u("tusk_len", 0.3, 0.55)
        rt = b.u("tusk_r", 0.04, 0.06)
        s = face + np.array([0.55 * r0 + rt, -0.45 * r0 - 0.1, -0.1])
        b.pair(_tube(_bezier([s, s + np.array([0.05, -0.35, 0.6]) * lt, s + np.array([0.1, -0.25, 1.0]) * lt],
                             14, False), rt, 0.02, sections=12))
    _eyes(b, head, (38, 52), (4, 18), (0.045, 0.065), weights=(0.5, 0.3, 0.2), brow_p=0.4)
    _neck(b, head, 0.3)


_BUILDERS = {
    "rabbit": _rabbit,
    "cat": _cat,
    "tiger": _tiger,
    "dog": _dog,
    "bear": _bear,
    "mouse": _mouse,
    "pig": _pig,
    "goat": _goat,
    "deer": _deer,
    "elephant": _elephant,
}


def generate(seed: int, subtype: str | None = None) -> tuple[trimesh.Trimesh, dict]:
    """A random cartoon animal head, deterministic in ``seed``: (watertight normalized mesh, info).

    ``info`` = {"category": "animal", "subtype", "seed", "attempt", "jitter", "params": {...},
    "landmarks": {...}, "faces"}; params holds every option and dimension drawn (JSON-serializable);
    landmarks are points in the normalized frame: ``head`` (the head blob's centre), ``eye`` (the
    right eye, x > 0, on the head surface) and ``muzzle`` (the tip of the snout or nose, or the
    root of the trunk, on x = 0). If a boolean
    ever fails, the same design is retried with its parts nudged by ~1e-5, then the options are
    redrawn deterministically (attempt 1, 2, ...) within the same sub-type.
    """
    seed = int(seed)
    if subtype is None:
        subtype = P.subtype_for(seed, SUBTYPES)
    if subtype not in SUBTYPES:
        raise ValueError(f"unknown animal subtype {subtype!r}; expected one of {SUBTYPES}")
    builder = _BUILDERS[subtype]
    err = None
    for attempt in range(6):  # a fresh design per attempt
        b = _B(np.random.default_rng([seed % (2**63), 1, SUBTYPES.index(subtype), attempt]))
        try:
            builder(b)
        except (ValueError, np.linalg.LinAlgError) as e:  # pragma: no cover - defensive
            err = e
            continue
        for jitter in range(3):  # the same design, parts nudged against exact coincidences
            key = (seed % (2**63), attempt, jitter)
            try:
                parts = b.parts if jitter == 0 else _nudged(b.parts, key)
                after = b.after if jitter == 0 else _nudged(b.after, key + (1,))
                body = P.carve(parts, b.cutters) if b.cutters else None
                raw = P.assemble(([body] if body is not None else parts) + after, normalize=False)
                mesh = P.normalize_solid(raw)
            except ValueError as e:
                err = e
                continue
            lo, hi = raw.bounds
            marks = {k: [round(float(c), 5) for c in (v - (lo + hi) / 2) / np.linalg.norm(hi - lo)]
                     for k, v in b.landmarks.items()}
            info = {"category": "animal", "subtype": subtype, "seed": seed, "attempt": attempt,
                    "jitter": jitter, "params": b.params, "landmarks": marks, "faces": int(len(mesh.faces))}
            return mesh, info
    raise RuntimeError(f"animal seed {seed} ({subtype}) failed after 6 attempts: {err}")  # pragma: no cover


def _nudged(parts, key):
    """Copies of ``parts`` each translated by its own tiny random offset in y and z (deterministic
    in ``key``; x stays, so mirrored pairs stay mirrored)."""
    rng = np.random.default_rng([int(k) for k in key] + [3])
    scale = 1e-5 * key[2]
    return [trimesh.Trimesh(p.vertices + rng.normal(size=3) * scale * np.array([0.0, 1.0, 1.0]), p.faces,
                            process=False) for p in parts]
