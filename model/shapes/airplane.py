"""Procedural airplanes: seven sub-types built from the watertight parts in ``parts.py``.

``generate(seed, subtype=None)`` returns one watertight, normalized airplane and a JSON-able
description of how it was made. Every shape is in the canonical pose (../shared/DESIGN.md): Y up,
the nose toward +Z (the fuselage runs along Z), the wings spanning X, symmetric about x = 0.

Sub-types (``SUBTYPES``) and what varies within each:

* ``airliner``: fineness, oval section, nose and tail-cone shape, low swept tapered wing with
  dihedral (optional trailing-edge kink, plain / winglet / raked tips), 2 or 4 under-wing
  turbofans on pylons (quads optionally with a 747-like upper deck), optional belly fairing,
  conventional tail with optional dorsal fillet;
* ``business_jet``: slimmer, pointier fuselage, low swept wing (optional winglets), two rear
  fuselage engines on stub pylons, T-tail (optional bullet fairing);
* ``fighter``: ogive nose, blended flat section, canopy, side or chin intakes, delta (optional
  canards, optional stabilators) or trapezoidal wing (optional LERX, stabilators), single or twin
  canted fins, one or two nozzles, optional wing-tip missiles;
* ``light_prop``: short boxy fuselage with cabin, high wing with (single or V) struts or low
  wing, rectangular / outer-tapered / tapered planform, round or square tips, conventional or
  T-tail, 2- or 3-blade tractor propeller, tricycle / tail-dragger / no gear, optional wheel pants;
* ``glider``: pod-and-boom fuselage, long canopy, very long high-aspect shoulder wing (optional
  polyhedral, winglets), T-tail or conventional tail, optional monowheel;
* ``biplane``: boxy fuselage, cowled or exposed rotary engine, 2- or 4-blade propeller, staggered
  upper and lower wings, cabane and interplane struts (1 or 2 bays), fixed gear, tail skid;
* ``twin_boom``: central pod, two booms from the wing to the tail joined by the stabilizer
  (at boom or fin-top height), twin fins (optional ventral parts), pusher, tractor (engines at
  the boom fronts) or push-pull propellers.

Units before normalization: the overall length is about 1. Wing and tail thickness never drops
below ``tmin`` = max(0.012, 0.0075 x the estimated bounding-box diagonal), so surfaces stay a few
pixels thick in 256² renders; propeller blades and struts respect the same floor.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from scipy.interpolate import PchipInterpolator

from . import parts as P

SUBTYPES: tuple[str, ...] = (
    "airliner",
    "business_jet",
    "fighter",
    "light_prop",
    "glider",
    "biplane",
    "twin_boom",
)
# how often each sub-type comes up when ``subtype`` is None (airliners and fighters dominate
# real collections such as ShapeNet's)
_WEIGHTS = (0.22, 0.13, 0.19, 0.15, 0.11, 0.09, 0.11)
_MAX_ATTEMPTS = 9

_DOWN_Z = (0.0, 0.0, -1.0)  # chord direction: leading edge in front (+z), trailing edge behind


def generate(seed: int, subtype: str | None = None) -> tuple[trimesh.Trimesh, dict]:
    """Deterministic from seed. Returns (watertight normalized mesh, info) where info is a
    JSON-serializable dict with at least {"category": "airplane", "subtype": str, "seed": int,
    "params": {...}}."""
    seed = int(seed)
    base = seed % (2**63)
    if subtype is None:
        subtype = SUBTYPES[int(np.random.default_rng([base, 1]).choice(len(SUBTYPES), p=_WEIGHTS))]
    if subtype not in SUBTYPES:
        raise ValueError(f"unknown airplane subtype {subtype!r}; expected one of {SUBTYPES}")
    builder = _BUILDERS[subtype]
    last_error: Exception | None = None
    for attempt in range(_MAX_ATTEMPTS):
        # a failed union is almost always a numerical coincidence (manifold emitting two
        # vertices at one position, which the final vertex merge then fuses): first retry the
        # same design with every part but the first nudged by a few 1e-5 (in y and z only, so
        # the plane stays symmetric), and only then move on to a design from a derived seed
        design, nudge = divmod(attempt, 3)
        params = _Params(np.random.default_rng([base, 2, SUBTYPES.index(subtype), design]))
        parts = builder(params)
        if nudge:
            for part in parts[1:]:
                part.apply_translation((0.0, 1.7e-5 * nudge, -1.1e-5 * nudge))
        try:
            mesh = P.assemble(parts)
        except ValueError as exc:
            last_error = exc
            continue
        # one solid: a part that misses the rest (e.g. a main-gear strut anchored just outside
        # a round fuselage, seed 520) would float beside the plane; draw again
        if mesh.body_count > 1:
            last_error = ValueError(f"{mesh.body_count} separate solids")
            continue
        info = {
            "category": "airplane",
            "subtype": subtype,
            "seed": seed,
            "attempt": attempt,
            "params": params.values,
            "faces": int(len(mesh.faces)),
        }
        return mesh, info
    raise RuntimeError(f"airplane seed {seed} ({subtype}) failed {_MAX_ATTEMPTS} times: {last_error}")


# --------------------------------------------------------------------------------------------
# parameter drawing


class _Params:
    """Draws parameters from one generator and records them (JSON-able) under their names."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng
        self.values: dict = {}

    def uniform(self, name: str, lo: float, hi: float) -> float:
        v = float(self.rng.uniform(lo, hi))
        self.values[name] = round(v, 5)
        return v

    def choice(self, name: str, options, p=None):
        v = options[int(self.rng.choice(len(options), p=p))]
        self.values[name] = v
        return v

    def flag(self, name: str, prob: float) -> bool:
        v = bool(self.rng.random() < prob)
        self.values[name] = v
        return v

    def integer(self, name: str, lo: int, hi: int) -> int:
        """Integer in [lo, hi] (inclusive)."""
        v = int(self.rng.integers(lo, hi + 1))
        self.values[name] = v
        return v

    def note(self, name: str, value):
        self.values[name] = round(float(value), 5) if isinstance(value, float) else value
        return value


def _tmin(length: float, span: float) -> float:
    """Minimum absolute thickness of lifting surfaces, blades and struts for a plane of overall
    ``length`` and full ``span``."""
    return max(0.012, 0.0075 * math.hypot(length, span))


# --------------------------------------------------------------------------------------------
# fuselages, pods, booms


class _Body:
    """A fuselage-like body: superelliptic cross-sections along -z, from the nose at ``z0`` to
    the tail at ``z0 - length``. Profiles are given at stations ``s`` (0 = nose, 1 = tail) for
    the top line, bottom line, half width and superellipse exponent (2 = ellipse, larger =
    boxier), interpolated monotonically (PCHIP). ``nose`` / ``tail`` = (fraction of length, k,
    y of the tip, floor) round the ends: over that fraction the section shrinks toward the tip
    height as (1 - (1 - t)^k)^(1/k), never below ``floor`` of its size (k = 2 is elliptic,
    k -> 1 is conical)."""

    def __init__(self, z0, length, s_keys, top, bot, half_w, expo=2.0, nose=None, tail=None,
                 samples=40, m=32):
        self.z0, self.length = float(z0), float(length)
        ks = np.asarray(s_keys, float)
        self.keys = ks
        self._f = [PchipInterpolator(ks, np.broadcast_to(np.asarray(v, float), ks.shape))
                   for v in (top, bot, half_w, expo)]
        self.nose, self.tail = nose, tail
        self.samples, self.m = samples, m

    def eval(self, s):
        s = np.clip(np.asarray(s, float), 0.0, 1.0)
        top, bot, w, n = (f(s) for f in self._f)
        for cap, t in ((self.nose, s), (self.tail, 1.0 - s)):
            if cap is None:
                continue
            frac, k, ytip, floor = cap
            t = np.clip(t / frac, 0.0, 1.0)
            g = floor + (1 - floor) * (1 - (1 - t) ** k) ** (1 / k)
            top = ytip + (top - ytip) * g
            bot = ytip + (bot - ytip) * g
            w = w * g
        return top, bot, w, n

    def s_of(self, z):
        return (self.z0 - np.asarray(z, float)) / self.length

    def z_of(self, s):
        return self.z0 - np.asarray(s, float) * self.length

    def at(self, z):
        """(y centre, half width, half height) of the section at ``z``."""
        top, bot, w, _ = self.eval(self.s_of(z))
        return float((top + bot) / 2), float(w), float((top - bot) / 2)

    def top(self, z) -> float:
        return float(self.eval(self.s_of(z))[0])

    def bot(self, z) -> float:
        return float(self.eval(self.s_of(z))[1])

    def min_top(self, z_a, z_b) -> float:
        """Lowest top line over [z_b, z_a] (for seating fins on sloping tail cones)."""
        return float(np.min(self.eval(self.s_of(np.linspace(z_a, z_b, 12)))[0]))

    def mesh(self) -> trimesh.Trimesh:
        u = np.linspace(0, 1, self.samples)
        s = np.unique(np.round(np.concatenate([0.5 - 0.5 * np.cos(np.pi * u), self.keys]), 6))
        top, bot, w, n = self.eval(s)
        yc, h = (top + bot) / 2, (top - bot) / 2
        # half-step angular offset: no vertex lies on the symmetry plane x = 0, where other
        # centreline parts have edges (coplanar contacts make the union fragile)
        th = 2 * np.pi * (np.arange(self.m) + 0.5) / self.m
        c, sn = np.cos(th), np.sin(th)
        rings = []
        for i in range(len(s)):
            e = 2.0 / n[i]
            x = w[i] * np.sign(c) * np.abs(c) ** e
            y = yc[i] + h[i] * np.sign(sn) * np.abs(sn) ** e
            rings.append(np.column_stack([x, y, np.full(self.m, self.z0 - s[i] * self.length)]))
        return P.loft(rings)


def _z_tube(z_profile, radii, x=0.0, y=0.0, sections=16) -> trimesh.Trimesh:
    """A round body of revolution along z (nacelles, spinners, booms, nozzles)."""
    path = [(x, y, float(z)) for z in z_profile]
    return _half_turn(P.tube(path, np.asarray(radii, float), sections=sections), (x, y, 0.0), (0.0, 0.0, 1.0), sections)


def _half_turn(mesh, point, axis, sections):
    """Rotate a swept part about its axis by half a section step, so a centreline part keeps its
    mirror symmetry but has no vertex on the plane x = 0."""
    t = trimesh.transformations.rotation_matrix(math.pi / sections, np.asarray(axis, float), np.asarray(point, float))
    mesh.apply_transform(t)
    return mesh


def _airfoil(chord, thickness, m=14):
    """(2m, 2) closed symmetric airfoil (NACA 00xx thickness law) with leading edge at x = 0,
    counter-clockwise, symmetric about its chord line point for point (``parts.airfoil`` puts
    its leading- and trailing-edge points on the upper side only, which would make centreline
    fins slightly asymmetric)."""
    beta = np.linspace(0, np.pi, m)
    x = (1 - np.cos(beta)) / 2
    yt = 5 * thickness * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3 - 0.1036 * x**4)
    yt = np.maximum(yt, 0.004)
    upper = np.column_stack([x, yt])[::-1]
    lower = np.column_stack([x, -yt])
    return np.vstack([upper, lower]) * chord


def _ellipsoid(radii, center, m=20, k=12):
    """Ellipsoid lofted from rings along z (half-step offset, no vertex on its x = centre plane),
    for canopies, fairings and wheel pants."""
    rx, ry, rz = (float(r) for r in radii)
    cx, cy, cz = (float(c) for c in center)
    alpha = np.linspace(0.12, np.pi - 0.12, k)
    th = 2 * np.pi * (np.arange(m) + 0.5) / m
    rings = [np.column_stack([cx + rx * math.sin(a) * np.cos(th), cy + ry * math.sin(a) * np.sin(th),
                              np.full(m, cz + rz * math.cos(a))]) for a in alpha]
    return P.loft(rings)


def _turbofan(front, length, radius) -> trimesh.Trimesh:
    """Turbofan nacelle with intake lip, fan cowl, core cowl and exhaust plug, pointing +z."""
    prof = ((0.0, 0.86), (0.04, 0.97), (0.14, 1.0), (0.55, 0.97), (0.82, 0.82), (0.9, 0.62),
            (1.0, 0.55), (1.12, 0.36), (1.2, 0.1))
    x, y, z = front
    return _z_tube([z - a * length for a, _ in prof], [r * radius for _, r in prof], x, y, 16)


def _superellipse_loft(stations, n=4.0, m=20) -> trimesh.Trimesh:
    """Loft of superelliptic (rounded-rectangle) rings; ``stations`` = (cx, cy, z, half_w,
    half_h, z_rake) with the ring's z tilted by ``z_rake`` per unit of height (raked intakes)."""
    th = 2 * np.pi * (np.arange(m) + 0.5) / m  # half-step offset: no vertex on x = cx
    c, s = np.cos(th), np.sin(th)
    e = 2.0 / n
    ex, ey = np.sign(c) * np.abs(c) ** e, np.sign(s) * np.abs(s) ** e
    rings = []
    for cx, cy, z, a, b, rake in stations:
        rings.append(np.column_stack([cx + a * ex, cy + b * ey, z + rake * b * ey]))
    return P.loft(rings)


# --------------------------------------------------------------------------------------------
# lifting surfaces


def _planform(span, etas, chords, sweep_le, round_tip=0.0, rake=None, center=0.35):
    """Stations (eta, le_dz, chord) of a planform: chords at ``etas`` (linear between), leading
    edge swept back by ``sweep_le`` degrees; ``round_tip`` > 0 rounds the outer fraction of the
    span elliptically about ``center`` of the chord; ``rake`` = (extra eta, chord factor, extra
    sweep degrees) adds a raked tip."""
    etas, chords = list(map(float, etas)), list(map(float, chords))
    tan = math.tan(math.radians(sweep_le))

    def chord_at(e):
        return float(np.interp(e, etas, chords))

    st = [(e, e * span * tan, c) for e, c in zip(etas, chords)]
    if round_tip > 0:
        e0 = 1.0 - round_tip
        st = [x for x in st if x[0] < e0 - 1e-3]
        st.append((e0, e0 * span * tan, chord_at(e0)))
        for u in (0.4, 0.65, 0.82, 0.93, 1.0):
            e = e0 + u * round_tip
            c_lin = chord_at(e)
            g = max(math.sqrt(max(1 - u * u, 0.0)), 0.28)
            c = c_lin * g
            st.append((e, e * span * tan + (c_lin - c) * center, c))
    if rake is not None:
        de, cf, extra = rake
        e_t, dz_t, c_t = st[-1]
        tan2 = math.tan(math.radians(sweep_le + extra))
        st.append((e_t + de, dz_t + de * span * tan2, c_t * cf))
    return st


class _Wing:
    """A lifting surface lofted through airfoil sections (leading edge toward +z).

    ``kind`` 'h': horizontal and symmetric, built as one loft from the left tip to the right tip
    through the root at ``root_le`` (x of ``root_le`` must be 0); the span line rises with
    ``dihedral`` (and ``dihedral2`` beyond ``break_eta``). ``kind`` 'v': one-sided, rising along
    (sin cant, cos cant, 0) from ``root_le``; ``embed`` extends the root section down into
    whatever it sits on. ``stations`` = (eta, le_dz, chord) from ``_planform``. Thickness ratio
    goes linearly from ``t_ratio[0]`` at the root to ``t_ratio[1]`` at eta = 1, never below
    ``tmin`` absolute."""

    def __init__(self, root_le, span, stations, t_ratio, tmin, kind="h", dihedral=0.0,
                 dihedral2=None, break_eta=None, cant=0.0, embed=0.0, m=14):
        self.root = np.asarray(root_le, float)
        self.span = float(span)
        self.st = [tuple(map(float, s)) for s in stations]
        self.t_ratio, self.tmin = t_ratio, float(tmin)
        self.kind, self.m, self.embed = kind, m, float(embed)
        if kind == "h":
            d1 = math.radians(dihedral)
            d2 = math.radians(dihedral if dihedral2 is None else dihedral2)
            self.dirs = [(np.array([math.cos(d), math.sin(d), 0.0]), np.array([-math.sin(d), math.cos(d), 0.0]))
                         for d in (d1, d2)]
        else:
            c = math.radians(cant)
            pair = (np.array([math.sin(c), math.cos(c), 0.0]), np.array([math.cos(c), -math.sin(c), 0.0]))
            self.dirs = [pair, pair]
        self.break_eta = 10.0 if break_eta is None else float(break_eta)

    # planform queries -------------------------------------------------------------------
    def _interp(self, eta, k):
        es = [s[0] for s in self.st]
        return float(np.interp(eta, es, [s[k] for s in self.st]))

    def chord(self, eta):
        return self._interp(eta, 2)

    def thickness(self, eta):
        c = self.chord(eta)
        tr = self.t_ratio[0] + (self.t_ratio[1] - self.t_ratio[0]) * min(max(eta, 0.0), 1.0)
        return max(tr * c, self.tmin)

    def spine(self, eta):
        (a1, _), (a2, _) = self.dirs
        e1 = min(eta, self.break_eta)
        e2 = max(eta - self.break_eta, 0.0)
        return self.span * (e1 * a1 + e2 * a2)

    def normal(self, eta):
        (_, n1), (_, n2) = self.dirs
        if abs(eta - self.break_eta) < 1e-6:
            n = n1 + n2
            return n / np.linalg.norm(n)
        return n1 if eta < self.break_eta else n2

    def le(self, eta):
        """Leading-edge point at ``eta`` (right side)."""
        return self.root + self.spine(eta) + np.array([0.0, 0.0, -self._interp(eta, 1)])

    def point(self, eta, frac, side=0.0):
        """Point at chord fraction ``frac`` at ``eta``, moved ``side`` x half thickness along the
        section normal (+1 upper surface, -1 lower surface)."""
        return (self.le(eta) + np.array([0.0, 0.0, -frac * self.chord(eta)])
                + side * 0.5 * self.thickness(eta) * self.normal(eta))

    def tip_eta(self):
        return self.st[-1][0]

    # mesh ---------------------------------------------------------------------------------
    def _ring(self, eta, le, chord, normal):
        t = max(self.tmin, self.thickness(eta)) / chord
        return P.ring(_airfoil(chord, t, self.m), le, _DOWN_Z, normal)

    def mesh(self) -> trimesh.Trimesh:
        right = []
        for eta, _, c in self.st:
            n = self.normal(eta)
            if self.kind == "h" and eta == 0.0:
                n = np.array([0.0, 1.0, 0.0])
            right.append(self._ring(eta, self.le(eta), c, n))
        if self.kind == "h":
            flip = np.array([-1.0, 1.0, 1.0])
            rings = [r * flip for r in right[:0:-1]] + right
        else:
            rings = right
            if self.embed > 0:
                eta0, _, c0 = self.st[0]
                a1 = self.dirs[0][0]
                rings = [self._ring(eta0, self.le(eta0) - self.embed * a1, c0, self.dirs[0][1])] + rings
        return P.loft(rings)


def _winglet(wing: _Wing, height, cant, sweep, taper=0.45, t_ratio=(0.12, 0.11)):
    """A winglet rising from the right tip of ``wing`` (the caller mirrors it)."""
    e = wing.tip_eta()
    c_root = wing.chord(e) * 0.9
    root = wing.le(e) + np.array([-0.4 * wing.tmin, 0.0, -0.08 * wing.chord(e)])
    st = _planform(height, [0, 1], [c_root, c_root * taper], sweep)
    return _Wing(root, height, st, t_ratio, wing.tmin, kind="v", cant=cant,
                 embed=0.6 * wing.thickness(e), m=10).mesh()


def _pylon_v(bottom_le, bottom_chord, top_le, top_chord, thick) -> trimesh.Trimesh:
    """Vertical pylon between two horizontal chord lines (thickness along x)."""
    def ring_at(le, c):
        return P.ring(_airfoil(c, thick / c, 10), le, _DOWN_Z, (1.0, 0.0, 0.0))
    return P.loft([ring_at(np.asarray(bottom_le, float), bottom_chord),
                   ring_at(np.asarray(top_le, float), top_chord)])


def _pylon_h(inner_le, outer_le, chord, thick) -> trimesh.Trimesh:
    """Horizontal stub pylon (thickness along y) from ``inner_le`` to ``outer_le``."""
    def ring_at(le):
        return P.ring(_airfoil(chord, thick / chord, 10), le, _DOWN_Z, (0.0, 1.0, 0.0))
    return P.loft([ring_at(np.asarray(inner_le, float)), ring_at(np.asarray(outer_le, float))])


# --------------------------------------------------------------------------------------------
# propellers, wheels, struts


def _propeller(hub, radius, blades, blade_w, tmin, spinner_r, spinner_len, direction=1.0,
               phase_alt=False):
    """Spinner + flat blades in the plane z = hub z (no pitch, so the propeller stays mirror
    symmetric about x = 0). ``direction`` +1: the spinner points to +z (tractor), -1: pusher.
    Blade angles are chosen symmetric about the y axis."""
    hx, hy, hz = (float(v) for v in hub)
    parts = []
    prof = ((-0.45, 1.0), (0.0, 1.0), (0.3, 0.93), (0.55, 0.78), (0.75, 0.58), (0.9, 0.34), (1.0, 0.06))
    zs = [hz + direction * a * spinner_len for a, _ in prof]
    parts.append(_z_tube(zs, [r * spinner_r for _, r in prof], hx, hy, 16))
    phase = 90.0 + (180.0 / blades if phase_alt else 0.0)
    us = np.array([0.0, 0.12, 0.3, 0.5, 0.7, 0.84, 0.92, 0.97, 1.0])
    r0 = 0.35 * spinner_r
    radii = r0 + us * (radius - r0)
    width = blade_w * (0.55 + 0.45 * np.sin(np.clip(us / 0.6, 0, 1) * np.pi / 2))
    width *= np.where(us > 0.8, np.sqrt(np.clip(1 - ((us - 0.8) / 0.2) ** 2, 0.09, 1)), 1.0)
    thick = np.maximum(tmin, 0.22 * width)
    phi = 2 * np.pi * np.arange(12) / 12
    for k in range(blades):
        th = math.radians(phase + 360.0 * k / blades)
        rad = np.array([math.cos(th), math.sin(th), 0.0])
        tan = np.array([-math.sin(th), math.cos(th), 0.0])
        ax = np.array([0.0, 0.0, 1.0])
        rings = []
        for r, w, t in zip(radii, width, thick):
            c = np.array([hx, hy, hz]) + r * rad
            rings.append(c + 0.5 * w * np.cos(phi)[:, None] * tan + 0.5 * t * np.sin(phi)[:, None] * ax)
        parts.append(P.loft(rings))
    return parts


def _wheel(center, radius, width, sections=18) -> trimesh.Trimesh:
    x, y, z = (float(v) for v in center)
    return P.cylinder(radius, (x - width / 2, y, z), (x + width / 2, y, z), sections=sections)


def _strut(p0, p1, radius, sections=8) -> trimesh.Trimesh:
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    return _half_turn(P.tube([p0, p1], radius, sections=sections), p0, p1 - p0, sections)


def _mirrored(parts):
    """``parts`` plus their mirror images across x = 0."""
    return list(parts) + [P.mirror_x(p) for p in parts]


def _fin(z_le, height, c_root, taper, sweep, t_ratio, tmin, *, y_root, embed, fillet=0.0, round_tip=0.0):
    """Centreline vertical fin with its root leading edge at (0, ``y_root``, ``z_le``), the root
    section extended ``embed`` down into the fuselage; ``fillet`` > 0 adds a dorsal fillet that
    long in front of the root."""
    st = _planform(height, [0, 1], [c_root, c_root * taper], sweep, round_tip=round_tip)
    if fillet > 0:
        e = 0.18
        st = [(0.0, -fillet, c_root + fillet), (e, e * height * math.tan(math.radians(sweep)),
                                                 c_root + e * (c_root * taper - c_root))] + \
             [s for s in st if s[0] > e + 1e-3]
    return _Wing((0.0, y_root, z_le), height, st, t_ratio, tmin, kind="v", embed=embed)


# --------------------------------------------------------------------------------------------
# sub-types


def _airliner(p: _Params):
    L = 1.0
    quad = p.choice("engines", [2, 4], p=[0.68, 0.32]) == 4
    fineness = p.uniform("fineness", 8.5, 11.0) if not quad else p.uniform("fineness", 9.5, 12.5)
    R = L / (2 * fineness)
    Rh = R * p.uniform("height_ratio", 0.98, 1.12)
    sn = p.uniform("nose_len", 1.3, 2.1) * 2 * R
    tail_len = p.uniform("tail_len", 2.4, 3.4) * 2 * R
    st = 1 - tail_len
    top_e = Rh * p.uniform("tail_top", 0.3, 0.65)
    r_e = R * p.uniform("tail_end", 0.1, 0.2)
    bot_e = top_e - 2 * r_e
    hump = p.uniform("upper_deck_h", 0.15, 0.35) if quad and p.flag("upper_deck", 0.45) else 0.0
    z0 = L / 2
    tail_keys = [st, st + 0.5 * (1 - st), 1]
    tail_top = [Rh, Rh - (Rh - top_e) * 0.3, top_e]
    tail_bot = [-Rh, -Rh + (bot_e + Rh) * 0.55, bot_e]
    tail_w = [R, R - (R - r_e) * 0.45, r_e]
    if hump:  # 747-like upper deck over the forward fuselage
        s_h = sn + p.uniform("upper_deck_len", 0.12, 0.22)
        keys = [0, sn, s_h, s_h + 0.06] + tail_keys
        top = [Rh * (1 + hump)] * 3 + [Rh] + tail_top
        bot, hw = [-Rh] * 4 + tail_bot, [R] * 4 + tail_w
    else:
        keys = [0, sn] + tail_keys
        top, bot, hw = [Rh] * 2 + tail_top, [-Rh] * 2 + tail_bot, [R] * 2 + tail_w
    body = _Body(z0, L, keys, top, bot, hw, expo=2.0,
                 nose=(sn, p.uniform("nose_k", 1.8, 2.4), -p.uniform("nose_drop", 0.15, 0.45) * Rh, 0.03),
                 samples=44)
    parts = [body.mesh()]

    # wing
    b = p.uniform("semi_span", 0.42, 0.56) if not quad else p.uniform("semi_span", 0.46, 0.58)
    sweep = p.uniform("sweep", 24.0, 37.0)
    cr = p.uniform("root_chord", 0.15, 0.22)
    ct = cr * p.uniform("taper", 0.2, 0.34)
    tmin = _tmin(L, 2 * b)
    z_le = z0 - p.uniform("wing_pos", 0.34, 0.44) * L
    y_w = -p.uniform("wing_low", 0.35, 0.6) * Rh
    tip = p.choice("wing_tip", ["plain", "winglet", "raked"], p=[0.35, 0.45, 0.2])
    tan = math.tan(math.radians(sweep))
    etas, chords = [0, 1], [cr, ct]
    if p.flag("te_kink", 0.75):
        ek = p.uniform("kink_eta", 0.28, 0.38)
        ck = cr - ek * b * tan
        if ck > ct * 1.25:
            c_tip_lin = ct
            etas, chords = [0, ek, 1], [cr, ck, c_tip_lin]
    stations = _planform(b, etas, chords, sweep, rake=(0.08, 0.35, 12.0) if tip == "raked" else None)
    wing = _Wing((0, y_w, z_le), b, stations, (p.uniform("t_root", 0.13, 0.16), 0.105), tmin,
                 dihedral=p.uniform("dihedral", 3.5, 7.0))
    parts.append(wing.mesh())
    side = []
    if tip == "winglet":
        side.append(_winglet(wing, p.uniform("winglet_h", 0.035, 0.06), p.uniform("winglet_cant", 5, 25),
                             p.uniform("winglet_sweep", 35, 50)))
    if p.flag("belly_fairing", 0.6):
        parts.append(_ellipsoid((R * 0.8, Rh * 0.45, cr * 0.75), (0, -Rh * 0.75, z_le - cr * 0.45)))

    # engines
    rn = R * (p.uniform("nacelle_r", 0.5, 0.66) if not quad else p.uniform("nacelle_r", 0.36, 0.46))
    ln = 2 * rn * p.uniform("nacelle_len", 1.6, 2.3)
    fwd = p.uniform("nacelle_fwd", 0.45, 0.7)
    gap = rn * p.uniform("pylon_gap", 0.15, 0.5)
    etas_e = [p.uniform("engine_eta", 0.29, 0.38)] if not quad else \
        [p.uniform("engine_eta", 0.24, 0.3), p.uniform("engine_eta2", 0.52, 0.62)]
    for i, e in enumerate(etas_e):
        r = rn * (1.0 if i == 0 else 0.95)
        le = wing.le(e)
        y_low = wing.point(e, 0.15, -1.0)[1]
        cy = y_low - gap - r
        front = (le[0], cy, le[2] + fwd * ln)
        side.append(_turbofan(front, ln, r))
        side.append(_pylon_v((le[0], cy, front[2] - 0.2 * ln), 0.75 * ln,
                             (le[0], y_low + 0.3 * wing.thickness(e), le[2] + 0.15 * ln), 0.45 * ln + 0.4 * wing.chord(e),
                             max(tmin, 0.35 * r)))
    parts += _mirrored(side)

    # tail
    z_tail = z0 - L
    ch = p.uniform("stab_chord", 0.08, 0.12)
    z_hle = z_tail + p.uniform("stab_aft", 0.03, 0.07) + ch
    bh = p.uniform("stab_span", 0.14, 0.2)
    yh, _, _ = body.at(z_hle - 0.4 * ch)
    stab = _Wing((0, yh, z_hle), bh, _planform(bh, [0, 1], [ch, ch * p.uniform("stab_taper", 0.3, 0.45)],
                                                 p.uniform("stab_sweep", 28, 40)),
                 (0.12, 0.1), tmin, dihedral=p.uniform("stab_dihedral", 2, 8))
    parts.append(stab.mesh())
    cf = p.uniform("fin_chord", 0.14, 0.2)
    hf = p.uniform("fin_height", 0.11, 0.17)
    z_fle = z_tail + p.uniform("fin_aft", 0.01, 0.04) + cf
    fillet = p.uniform("fin_fillet", 0.03, 0.08) if p.flag("dorsal_fillet", 0.4) else 0.0
    y_f = body.min_top(z_fle, z_fle - cf) - 0.004
    fin = _fin(z_fle, hf, cf, p.uniform("fin_taper", 0.3, 0.42), p.uniform("fin_sweep", 33, 45),
               (0.12, 0.11), tmin, fillet=fillet, y_root=y_f, embed=y_f - body.at(z_fle - cf * 0.5)[0])
    parts.append(fin.mesh())
    return parts


def _business_jet(p: _Params):
    L = 1.0
    fineness = p.uniform("fineness", 7.0, 9.5)
    R = L / (2 * fineness)
    Rh = R * p.uniform("height_ratio", 1.0, 1.1)
    sn = p.uniform("nose_len", 2.0, 3.0) * 2 * R
    tail_len = p.uniform("tail_len", 2.6, 3.6) * 2 * R
    st = 1 - tail_len
    top_e = Rh * p.uniform("tail_top", 0.1, 0.45)
    r_e = R * p.uniform("tail_end", 0.12, 0.22)
    bot_e = top_e - 2 * r_e
    z0 = L / 2
    body = _Body(z0, L, [0, sn, st, st + 0.5 * (1 - st), 1],
                 [Rh, Rh, Rh, Rh - (Rh - top_e) * 0.35, top_e],
                 [-Rh, -Rh, -Rh, -Rh + (bot_e + Rh) * 0.5, bot_e],
                 [R, R, R, R - (R - r_e) * 0.45, r_e],
                 nose=(sn, p.uniform("nose_k", 1.35, 1.8), -p.uniform("nose_drop", 0.1, 0.35) * Rh, 0.03),
                 samples=42)
    parts = [body.mesh()]

    b = p.uniform("semi_span", 0.4, 0.54)
    tmin = _tmin(L, 2 * b)
    sweep = p.uniform("sweep", 22.0, 36.0)
    cr = p.uniform("root_chord", 0.17, 0.23)
    ct = cr * p.uniform("taper", 0.3, 0.45)
    z_le = z0 - p.uniform("wing_pos", 0.4, 0.5) * L
    y_w = -p.uniform("wing_low", 0.45, 0.68) * Rh
    wing = _Wing((0, y_w, z_le), b, _planform(b, [0, 1], [cr, ct], sweep),
                 (p.uniform("t_root", 0.12, 0.15), 0.105), tmin, dihedral=p.uniform("dihedral", 2.0, 5.0))
    parts.append(wing.mesh())
    side = []
    if p.flag("winglets", 0.5):
        side.append(_winglet(wing, p.uniform("winglet_h", 0.04, 0.07), p.uniform("winglet_cant", 5, 20),
                             p.uniform("winglet_sweep", 35, 50), taper=0.5))
    if p.flag("belly_fairing", 0.4):
        parts.append(_ellipsoid((R * 0.7, Rh * 0.4, cr * 0.65), (0, -Rh * 0.78, z_le - cr * 0.45)))

    # rear fuselage engines
    rn = R * p.uniform("nacelle_r", 0.45, 0.6)
    ln = 2 * rn * p.uniform("nacelle_len", 2.0, 2.8)
    zc = z0 - p.uniform("engine_pos", 0.66, 0.76) * L
    yc, w, h = body.at(zc)
    cx = w + rn * (1 + p.uniform("engine_gap", 0.2, 0.5))
    cy = yc + p.uniform("engine_high", 0.25, 0.55) * h
    front = (cx, cy, zc + 0.5 * ln)
    side.append(_turbofan(front, ln, rn))
    side.append(_pylon_h((0.4 * w, cy, front[2] - 0.22 * ln), (cx, cy, front[2] - 0.22 * ln), 0.55 * ln,
                         max(tmin, 0.45 * rn)))
    parts += _mirrored(side)

    # T-tail
    z_tail = z0 - L
    cf = p.uniform("fin_chord", 0.15, 0.22)
    hf = p.uniform("fin_height", 0.13, 0.2)
    taper_f = p.uniform("fin_taper", 0.6, 0.85)
    sweep_f = p.uniform("fin_sweep", 38, 55)
    z_fle = z_tail + p.uniform("fin_aft", 0.0, 0.03) + cf
    y_f = body.min_top(z_fle, z_fle - cf) - 0.004
    fin = _fin(z_fle, hf, cf, taper_f, sweep_f, (0.12, 0.11), tmin, y_root=y_f,
               embed=y_f - body.at(z_fle - cf * 0.5)[0])
    parts.append(fin.mesh())
    tip_le = fin.le(1.0)
    c_ft = fin.chord(1.0)
    ch = c_ft * p.uniform("stab_chord", 0.85, 1.15)
    bh = p.uniform("stab_span", 0.12, 0.18)
    t_h = max(tmin, 0.12 * ch)
    z_hle = tip_le[2] + p.uniform("stab_shift", -0.1, 0.15) * c_ft
    stab = _Wing((0, tip_le[1] - 0.25 * t_h, z_hle), bh,
                 _planform(bh, [0, 1], [ch, ch * p.uniform("stab_taper", 0.4, 0.6)], p.uniform("stab_sweep", 25, 35)),
                 (0.12, 0.1), tmin, dihedral=p.uniform("stab_dihedral", -3, 3))
    parts.append(stab.mesh())
    if p.flag("tail_bullet", 0.5):
        r_b = max(t_h * 0.75, 0.012)
        zb = [z_hle + 0.35 * ch, z_hle + 0.2 * ch, z_hle, z_hle - 0.8 * ch, z_hle - 1.15 * ch]
        parts.append(_z_tube(zb, [0.2 * r_b, 0.8 * r_b, r_b, r_b, 0.4 * r_b], 0.0, tip_le[1] - 0.1 * t_h, 12))
    return parts


def _fighter(p: _Params):
    L = 1.0
    z0 = L / 2
    twin_eng = p.flag("twin_engines", 0.55)
    W = p.uniform("body_width", 0.055, 0.085)
    H = p.uniform("body_height", 0.036, 0.054)
    rn = p.uniform("nose_r", 0.03, 0.042)
    sn = p.uniform("nose_len", 0.15, 0.24)
    w_e = p.uniform("tail_width", 0.045, 0.065) if twin_eng else p.uniform("tail_width", 0.028, 0.038)
    h_e = p.uniform("tail_height", 0.025, 0.034)
    spine = p.uniform("spine", 0.95, 1.25)
    s_mid = sn + p.uniform("blend_len", 0.1, 0.2)
    expo_mid = p.uniform("section_box", 2.3, 3.3)
    body = _Body(z0, L, [0, sn, s_mid, 0.8, 1],
                 [rn, rn * 1.05, H * spine, H, h_e],
                 [-rn, -rn * 0.95, -H * 0.95, -H * 0.9, -h_e],
                 [rn, rn * 1.1, W, W * 0.95, w_e],
                 expo=[2.0, 2.1, expo_mid, expo_mid, 2.4],
                 nose=(sn, p.uniform("nose_k", 1.35, 1.8), -p.uniform("nose_droop", 0.0, 0.3) * rn, 0.02),
                 samples=44)
    parts = [body.mesh()]

    # canopy
    lc = p.uniform("canopy_len", 0.07, 0.11)
    zc = z0 - (sn + p.uniform("canopy_pos", -0.01, 0.03)) * L - 0.5 * lc
    yc, w, h = body.at(zc)
    hc = p.uniform("canopy_h", 0.026, 0.036)
    parts.append(_ellipsoid((min(w, rn) * 0.68, hc, lc), (0, yc + h * 0.75, zc)))

    # intakes
    chin = p.flag("chin_intake", 0.22)
    z_if = z0 - (sn + p.uniform("intake_pos", 0.03, 0.1)) * L
    z_ir = z0 - p.uniform("intake_end", 0.6, 0.7) * L
    rake = p.uniform("intake_rake", 0.0, 0.8)
    if chin:
        a, bb = p.uniform("intake_w", 0.028, 0.04), p.uniform("intake_h", 0.018, 0.026)
        yi, _, hi = body.at(z_if)
        cy = yi - hi - bb * 0.55
        parts.append(_superellipse_loft([(0.0, cy, z_if, a, bb, -rake),
                                         (0.0, cy + bb * 0.3, z_if - 0.1, a, bb, 0.0),
                                         (0.0, cy + bb * 1.2, z_ir, a * 0.8, bb * 0.8, 0.0)], n=3.5))
    else:
        a, bb = p.uniform("intake_w", 0.016, 0.026), p.uniform("intake_h", 0.025, 0.038)
        yi, wi, hi = body.at(z_if)
        cx = wi + a * 0.55
        cy = yi - p.uniform("intake_low", 0.0, 0.35) * hi
        _, w_r, _ = body.at(z_ir)
        parts += _mirrored([_superellipse_loft([(cx, cy, z_if, a, bb, rake),
                                                (cx + 0.15 * a, cy, z_if - 0.12, a, bb, 0.0),
                                                (max(w_r - a, 0.0), cy, z_ir, a * 0.8, bb * 0.85, 0.0)], n=4.0)])

    # wing
    delta = p.flag("delta", 0.4)
    if delta:
        sweep = p.uniform("sweep", 48, 62)
        cr = p.uniform("root_chord", 0.42, 0.58)
        b = p.uniform("semi_span", 0.22, 0.32)
        ct = p.uniform("tip_chord", 0.03, 0.08)
        z_le = z0 - p.uniform("wing_te", 0.93, 0.99) * L + cr
    else:
        sweep = p.uniform("sweep", 28, 45)
        cr = p.uniform("root_chord", 0.26, 0.36)
        b = p.uniform("semi_span", 0.25, 0.36)
        ct = cr * p.uniform("taper", 0.18, 0.35)
        z_le = z0 - p.uniform("wing_pos", 0.45, 0.55) * L
    tmin = _tmin(L, 2 * b)
    stations = _planform(b, [0, 1], [cr, ct], sweep)
    if not delta and p.flag("lerx", 0.5):
        lx = p.uniform("lerx_len", 0.12, 0.22)
        eb = min((W + 0.012) / b, 0.4)
        tan = math.tan(math.radians(sweep))
        stations = [(0.0, -lx, cr + lx), (eb, eb * b * tan, float(np.interp(eb, [0, 1], [cr, ct])))] + \
            [s for s in stations if s[0] > eb + 1e-3]
    y_w = body.at(z_le - cr * 0.5)[0] + p.uniform("wing_height", -0.3, 0.45) * H
    wing = _Wing((0, y_w, z_le), b, stations, (0.1, 0.1), tmin, dihedral=p.uniform("dihedral", -5, 1.5))
    parts.append(wing.mesh())
    if p.flag("tip_missiles", 0.35):
        tip = wing.le(1.0)
        rm = max(tmin / 2, p.uniform("missile_r", 0.006, 0.009))
        lm = p.uniform("missile_len", 0.1, 0.15)
        zt = tip[2] + 0.3 * lm
        prof = ((0.0, 0.15), (0.04, 0.7), (0.1, 1.0), (0.95, 1.0), (1.0, 0.8))
        parts += _mirrored([_z_tube([zt - a * lm for a, _ in prof], [r * rm for _, r in prof],
                                    tip[0] + 0.6 * rm, tip[1], 12)])

    z_tail = z0 - L
    if delta and p.flag("canards", 0.55):
        bc = p.uniform("canard_span", 0.1, 0.15)
        cc = p.uniform("canard_chord", 0.07, 0.11)
        z_cle = zc - p.uniform("canard_pos", 0.0, 0.08)
        ycn, _, hcn = body.at(z_cle - cc / 2)
        can = _Wing((0, ycn + 0.3 * hcn, z_cle), bc, _planform(bc, [0, 1], [cc, cc * 0.3], p.uniform("canard_sweep", 40, 55)),
                    (0.1, 0.1), tmin, dihedral=p.uniform("canard_dihedral", -3, 8))
        parts.append(can.mesh())
    if (not delta) or p.flag("delta_stabs", 0.15):
        bh = W + p.uniform("stab_span", 0.1, 0.16)
        ch = p.uniform("stab_chord", 0.14, 0.2)
        z_hle = z_tail + p.uniform("stab_te", -0.03, 0.04) + ch
        yh = body.at(min(z_hle, z_tail + ch))[0]
        stab = _Wing((0, yh, z_hle), bh, _planform(bh, [0, 1], [ch, ch * p.uniform("stab_taper", 0.25, 0.4)],
                                                     p.uniform("stab_sweep", 35, 50)),
                     (0.1, 0.1), tmin, dihedral=p.uniform("stab_dihedral", -6, 0))
        parts.append(stab.mesh())

    twin_fins = p.flag("twin_fins", 0.55 if twin_eng else 0.2)
    if twin_fins:
        hf = p.uniform("fin_height", 0.1, 0.14)
        cf = p.uniform("fin_chord", 0.14, 0.2)
        z_fle = z_tail + p.uniform("fin_aft", 0.02, 0.08) + cf
        yfc, wf, hfb = body.at(z_fle - cf / 2)
        xf = wf * p.uniform("fin_x", 0.5, 0.8)
        fin = _Wing((xf, yfc + hfb * 0.6, z_fle), hf,
                    _planform(hf, [0, 1], [cf, cf * p.uniform("fin_taper", 0.28, 0.42)], p.uniform("fin_sweep", 35, 50)),
                    (0.1, 0.1), tmin, kind="v", cant=p.uniform("fin_cant", 10, 28), embed=hfb * 0.6)
        parts += _mirrored([fin.mesh()])
    else:
        hf = p.uniform("fin_height", 0.13, 0.19)
        cf = p.uniform("fin_chord", 0.16, 0.24)
        z_fle = z_tail + p.uniform("fin_aft", 0.0, 0.04) + cf
        y_f = body.min_top(z_fle, z_fle - cf) - 0.003
        fin = _fin(z_fle, hf, cf, p.uniform("fin_taper", 0.28, 0.4), p.uniform("fin_sweep", 38, 55),
                   (0.1, 0.1), tmin, y_root=y_f, embed=y_f - body.at(z_fle - cf / 2)[0],
                   fillet=p.uniform("fin_fillet", 0.04, 0.1) if p.flag("dorsal_fillet", 0.35) else 0.0)
        parts.append(fin.mesh())

    # nozzles
    ln = p.uniform("nozzle_len", 0.03, 0.06)
    ye = body.at(z_tail)[0]
    if twin_eng:
        r = w_e * 0.45
        parts += _mirrored([P.frustum(r * 1.05, r * 0.9, (w_e * 0.5, ye, z_tail + 0.03), (w_e * 0.5, ye, z_tail - ln), 16)])
    else:
        r = min(w_e, h_e) * 0.9
        parts.append(_z_tube([z_tail + 0.03, z_tail - ln], [r * 1.05, r * 0.85], 0.0, ye, 16))
    return parts


def _light_prop(p: _Params):
    L = 1.0
    z0 = L / 2
    W = p.uniform("cabin_width", 0.048, 0.064)
    top_c = p.uniform("cabin_top", 0.08, 0.105)
    bot_c = -p.uniform("cabin_bottom", 0.045, 0.06)
    top_n = p.uniform("cowl_top", 0.03, 0.045)
    bot_n = -p.uniform("cowl_bottom", 0.035, 0.05)
    w_n = W * p.uniform("cowl_width", 0.7, 0.85)
    tail_top = p.uniform("tail_top", 0.022, 0.04)
    tail_h = p.uniform("tail_h", 0.01, 0.016)
    expo = p.uniform("section_box", 2.4, 4.0)
    s_ws = p.uniform("windshield", 0.22, 0.3)
    body = _Body(z0, L * 0.92, [0, 0.12, s_ws, s_ws + 0.18, 0.7, 1],
                 [top_n, top_n + 0.006, top_c, top_c - 0.006, tail_top + 0.25 * (top_c - tail_top), tail_top],
                 [bot_n, bot_c * 0.95, bot_c, bot_c * 0.9, (bot_c + tail_top - 2 * tail_h) * 0.5, tail_top - 2 * tail_h],
                 [w_n, W * 0.95, W, W * 0.92, W * 0.45, 0.012],
                 expo=[2.2, expo, expo, expo, expo, 2.5],
                 nose=(0.05, 2.2, (top_n + bot_n) / 2, 0.62), samples=40)
    parts = [body.mesh()]
    z_tail = z0 - L * 0.92

    high = p.flag("high_wing", 0.6)
    b = p.uniform("semi_span", 0.55, 0.72)
    tmin = _tmin(L, 2 * b)
    c = p.uniform("chord", 0.14, 0.19)
    plan = p.choice("planform", ["rectangular", "outer_taper", "tapered"], p=[0.45, 0.35, 0.2])
    if plan == "rectangular":
        etas, chords = [0, 1], [c, c]
    elif plan == "outer_taper":
        e_b = p.uniform("taper_start", 0.4, 0.55)
        etas, chords = [0, e_b, 1], [c, c, c * p.uniform("taper", 0.55, 0.75)]
    else:
        etas, chords = [0, 1], [c, c * p.uniform("taper", 0.5, 0.7)]
    round_tip = p.uniform("tip_round", 0.06, 0.12) if p.flag("round_tips", 0.5) else 0.0
    sweep = p.uniform("sweep", -2.0, 2.0) if plan == "rectangular" else p.uniform("sweep", 0.0, 4.0)
    stations = _planform(b, etas, chords, sweep, round_tip=round_tip, center=0.3)
    z_le = z0 - p.uniform("wing_pos", 0.2, 0.3) * L if high else z0 - p.uniform("wing_pos", 0.24, 0.34) * L
    t_r = p.uniform("t_ratio", 0.12, 0.16)
    thick = max(t_r * c, tmin)
    if high:
        y_w = body.top(z_le - 0.4 * c) - 0.3 * thick
        dih = p.uniform("dihedral", 1.0, 2.5)
    else:
        y_w = body.bot(z_le - 0.4 * c) + 0.35 * thick + 0.01
        dih = p.uniform("dihedral", 4.0, 7.0)
    wing = _Wing((0, y_w, z_le), b, stations, (t_r, t_r * 0.9), tmin, dihedral=dih)
    parts.append(wing.mesh())
    side = []
    if high and p.flag("struts", 0.85):
        e_s = p.uniform("strut_eta", 0.5, 0.62)
        zs = z_le - 0.35 * c
        yb, wb, hb = body.at(zs)
        base = (wb * 0.75, yb - 0.55 * hb, zs)
        rs = max(tmin / 2, 0.0065)
        if p.flag("v_strut", 0.35):
            side.append(_strut(base, wing.point(e_s, 0.15, -0.4), rs))
            side.append(_strut(base, wing.point(e_s, 0.7, -0.4), rs))
        else:
            side.append(_strut(base, wing.point(e_s, 0.3, -0.4), rs))

    # tail
    t_tail = p.flag("t_tail", 0.22)
    cf = p.uniform("fin_chord", 0.12, 0.18)
    hf = p.uniform("fin_height", 0.11, 0.16)
    sweep_f = p.uniform("fin_sweep", 12, 40)
    z_fle = z_tail + p.uniform("fin_aft", 0.0, 0.02) + cf
    y_f = body.min_top(z_fle, z_fle - cf) - 0.003
    fin = _fin(z_fle, hf, cf, p.uniform("fin_taper", 0.45, 0.7), sweep_f, (0.12, 0.12), tmin,
               fillet=p.uniform("fin_fillet", 0.05, 0.12) if (not t_tail and p.flag("dorsal_fillet", 0.5)) else 0.0,
               round_tip=0.25 if p.flag("fin_round", 0.3) else 0.0,
               y_root=y_f, embed=y_f - body.at(z_fle - cf / 2)[0])
    parts.append(fin.mesh())
    bh = p.uniform("stab_span", 0.16, 0.22)
    ch = p.uniform("stab_chord", 0.075, 0.105)
    stab_st = _planform(bh, [0, 1], [ch, ch * p.uniform("stab_taper", 0.6, 1.0)], p.uniform("stab_sweep", 0, 8),
                        round_tip=0.15 if round_tip else 0.0)
    if t_tail:
        tip = fin.le(1.0)
        th = max(tmin, 0.12 * ch)
        stab = _Wing((0, tip[1] - 0.25 * th, tip[2] + 0.1 * fin.chord(1.0)), bh, stab_st, (0.12, 0.12), tmin,
                     dihedral=0.0)
    else:
        z_hle = z_tail + p.uniform("stab_aft", 0.0, 0.02) + ch
        stab = _Wing((0, body.at(z_hle - 0.5 * ch)[0], z_hle), bh, stab_st, (0.12, 0.12), tmin,
                     dihedral=p.uniform("stab_dihedral", 0, 3))
    parts.append(stab.mesh())

    # propeller
    yn = (top_n + bot_n) / 2
    rs = min(top_n - bot_n, 2 * w_n) * 0.5 * 0.62 * p.uniform("spinner_r", 0.85, 1.05)
    blades = p.choice("blades", [2, 3], p=[0.65, 0.35])
    parts += _propeller((0, yn, z0 + 0.012), p.uniform("prop_r", 0.09, 0.12), blades,
                        p.uniform("blade_w", 0.016, 0.022), tmin, rs, p.uniform("spinner_len", 0.045, 0.075),
                        phase_alt=p.flag("prop_phase", 0.5))

    # landing gear
    gear = p.choice("gear", ["tricycle", "taildragger", "none"], p=[0.5, 0.3, 0.2])
    if gear != "none":
        rw = p.uniform("wheel_r", 0.022, 0.03)
        ww = max(tmin, 0.4 * rw)
        leg = p.uniform("leg_len", 0.04, 0.07)
        y_g = bot_c - leg  # wheel axle height
        xt = W + p.uniform("track", 0.04, 0.09)
        zm = z_le - (p.uniform("main_pos", 0.55, 0.85) * c if gear == "tricycle" else -0.02)
        pants = p.flag("wheel_pants", 0.45)
        rl = max(tmin / 2, 0.006)
        side.append(_wheel((xt, y_g, zm), rw, ww))
        side.append(_strut((W * 0.6, body.bot(zm) + 0.01, zm), (xt, y_g, zm), rl * 1.2))
        if pants:
            side.append(_ellipsoid((ww * 1.1, rw * 1.15, rw * 1.9), (xt, y_g + 0.2 * rw, zm - 0.3 * rw)))
        if gear == "tricycle":
            zn = z0 - 0.06
            parts.append(_wheel((0, y_g, zn), rw * 0.85, ww))
            parts.append(_strut((0, body.bot(zn) + 0.01, zn + 0.01), (0, y_g, zn), rl * 1.2))
            if pants:
                parts.append(_ellipsoid((ww * 1.1, rw, rw * 1.7), (0, y_g + 0.2 * rw, zn - 0.2 * rw)))
        else:
            zt = z_tail + 0.05
            yt = body.bot(zt)
            parts.append(_wheel((0, yt - 0.025, zt - 0.01), rw * 0.4, ww))
            parts.append(_strut((0, yt + 0.005, zt + 0.02), (0, yt - 0.025, zt - 0.01), rl))
    parts += _mirrored(side)
    return parts


def _glider(p: _Params):
    L = 1.0
    z0 = L / 2
    R = p.uniform("pod_width", 0.038, 0.05)
    H = R * p.uniform("pod_height", 1.1, 1.3)
    rb = p.uniform("boom_r", 0.013, 0.018)
    re = rb * p.uniform("boom_taper", 0.6, 0.8)
    s_pod = p.uniform("pod_end", 0.36, 0.46)
    s_boom = s_pod + p.uniform("pod_transition", 0.1, 0.2)
    yt_b = H * p.uniform("boom_top", 0.55, 0.8)
    yt_e = yt_b * p.uniform("tail_top", 0.8, 1.0)
    body = _Body(z0, L, [0, 0.1, s_pod, s_boom, 1],
                 [H, H, H * 0.95, yt_b, yt_e],
                 [-H, -H, -H * 0.9, yt_b - 2 * rb, yt_e - 2 * re],
                 [R, R, R * 0.95, rb, re],
                 nose=(p.uniform("nose_len", 0.12, 0.18), p.uniform("nose_k", 1.8, 2.3), -0.2 * H, 0.03),
                 samples=44, m=28)
    parts = [body.mesh()]
    zc = z0 - p.uniform("canopy_pos", 0.15, 0.2) * L
    lc = p.uniform("canopy_len", 0.08, 0.11)
    yc, w, h = body.at(zc)
    parts.append(_ellipsoid((w * 0.78, h * 0.62, lc), (0, yc + h * 0.55, zc)))

    b = p.uniform("semi_span", 0.95, 1.35)
    tmin = _tmin(L, 2 * b)
    cr = p.uniform("root_chord", 0.1, 0.14)
    e_m = p.uniform("mid_eta", 0.42, 0.6)
    cm = cr * p.uniform("mid_chord", 0.75, 0.92)
    ct = cr * p.uniform("tip_chord", 0.35, 0.5)
    tip = p.choice("wing_tip", ["plain", "winglet", "round"], p=[0.4, 0.42, 0.18])
    qsweep = p.uniform("sweep_qc", -1.0, 2.0)
    st = _planform(b, [0, e_m, 1], [cr, cm, ct], qsweep, round_tip=0.06 if tip == "round" else 0.0, center=0.25)
    st = [(e, dz + (cr - c) * 0.25, c) for e, dz, c in st]
    z_le = z0 - p.uniform("wing_pos", 0.27, 0.33) * L
    y_w = body.top(z_le - 0.4 * cr) - 0.5 * max(tmin, 0.15 * cr)
    dih = p.uniform("dihedral", 1.5, 4.0)
    poly = p.flag("polyhedral", 0.35)
    wing = _Wing((0, y_w, z_le), b, st, (p.uniform("t_root", 0.13, 0.16), 0.12), tmin, dihedral=dih,
                 dihedral2=dih + p.uniform("polyhedral_extra", 4, 8) if poly else None,
                 break_eta=e_m if poly else None)
    parts.append(wing.mesh())
    if tip == "winglet":
        parts += _mirrored([_winglet(wing, p.uniform("winglet_h", 0.04, 0.06), p.uniform("winglet_cant", 5, 20),
                                     p.uniform("winglet_sweep", 25, 40), taper=0.5)])
    if p.flag("monowheel", 0.5):
        zw = z_le - 0.2 * cr
        rw = p.uniform("wheel_r", 0.02, 0.028)
        parts.append(_wheel((0, body.bot(zw) - 0.3 * rw, zw), rw, max(tmin, 0.5 * rw)))

    z_tail = z0 - L
    t_tail = p.flag("t_tail", 0.65)
    cf = p.uniform("fin_chord", 0.11, 0.15)
    hf = p.uniform("fin_height", 0.12, 0.17)
    z_fle = z_tail + cf + p.uniform("fin_aft", -0.01, 0.01)
    y_f = body.min_top(z_fle, z_fle - cf) - 0.003
    fin = _fin(z_fle, hf, cf, p.uniform("fin_taper", 0.5, 0.72), p.uniform("fin_sweep", 8, 30), (0.13, 0.12), tmin,
               y_root=y_f, embed=y_f - body.at(z_fle - cf / 2)[0] + 0.005,
               round_tip=0.2 if (not t_tail and p.flag("fin_round", 0.4)) else 0.0)
    parts.append(fin.mesh())
    bh = p.uniform("stab_span", 0.1, 0.14)
    ch = p.uniform("stab_chord", 0.05, 0.07)
    stab_st = _planform(bh, [0, 1], [ch, ch * p.uniform("stab_taper", 0.5, 0.7)], p.uniform("stab_sweep", 0, 8))
    if t_tail:
        tip = fin.le(1.0)
        th = max(tmin, 0.12 * ch)
        stab = _Wing((0, tip[1] - 0.25 * th, tip[2] + 0.15 * fin.chord(1.0) - 0.2 * ch), bh, stab_st, (0.12, 0.12), tmin)
    else:
        z_hle = z_tail + ch + p.uniform("stab_aft", 0.0, 0.02)
        stab = _Wing((0, body.at(z_hle - 0.5 * ch)[0], z_hle), bh, stab_st, (0.12, 0.12), tmin,
                     dihedral=p.uniform("stab_dihedral", 0, 4))
    parts.append(stab.mesh())
    return parts


def _biplane(p: _Params):
    L = 1.0
    z0 = L / 2
    Rc = p.uniform("cowl_r", 0.055, 0.08)
    W = p.uniform("body_width", 0.042, 0.058)
    Hf = p.uniform("body_height", 0.05, 0.065)
    tail_top = p.uniform("tail_top", 0.02, 0.035)
    expo = p.uniform("section_box", 3.0, 4.5)
    top_f = max(Hf, Rc * 0.9)
    body = _Body(z0, L * 0.9, [0, 0.09, 0.3, 0.5, 1],
                 [Rc, Rc, top_f, top_f * 0.9, tail_top],
                 [-Rc, -Rc, -Hf, -Hf * 0.85, tail_top - 0.02],
                 [Rc, Rc, W, W * 0.9, 0.01],
                 expo=[2.0, 2.0, expo, expo, 2.6], nose=(0.03, 2.0, 0.0, 0.6), samples=40)
    parts = [body.mesh()]
    z_tail = z0 - L * 0.9

    # engine + propeller
    engine = p.choice("engine", ["cowled", "rotary"], p=[0.5, 0.5])
    if engine == "cowled":
        parts.append(_z_tube([z0 + 0.01, z0 - 0.02, z0 - 0.07], [Rc * 1.02, Rc * 1.07, Rc * 1.03], 0, 0, 20))
        z_hub = z0 + 0.02
    else:
        ncyl = p.choice("cylinders", [5, 7, 9])
        rcyl = max(0.0085, Rc * p.uniform("cylinder_r", 0.18, 0.26))
        zc = z0 + 0.005
        parts.append(_ellipsoid((Rc * 0.45, Rc * 0.45, 0.03), (0, 0, zc)))
        for k in range(ncyl):
            th = math.radians(90 + 360 * k / ncyl)
            d = np.array([math.cos(th), math.sin(th), 0.0])
            parts.append(_strut(d * 0.2 * Rc + (0, 0, zc), d * Rc * 1.08 + (0, 0, zc), rcyl, sections=10))
        z_hub = z0 + 0.035
    b_u = p.uniform("upper_span", 0.42, 0.6)
    tmin = _tmin(L, 2 * b_u)
    blades = p.choice("blades", [2, 4], p=[0.8, 0.2])
    parts += _propeller((0, 0, z_hub), p.uniform("prop_r", 0.12, 0.16), blades, p.uniform("blade_w", 0.02, 0.028), tmin,
                        Rc * p.uniform("spinner_r", 0.3, 0.45), p.uniform("spinner_len", 0.03, 0.05),
                        phase_alt=blades == 4)

    # wings
    c = p.uniform("chord", 0.15, 0.21)
    b_l = b_u * p.uniform("lower_span", 0.8, 1.0)
    gap = c * p.uniform("gap", 0.9, 1.2)
    stagger = c * p.uniform("stagger", 0.0, 0.35)
    round_tip = p.uniform("tip_round", 0.08, 0.14) if p.flag("round_tips", 0.6) else 0.0
    taper = p.uniform("taper", 0.75, 0.95) if p.flag("tapered", 0.3) else 1.0
    t_r = p.uniform("t_ratio", 0.1, 0.13)
    z_l = z0 - p.uniform("wing_pos", 0.17, 0.25) * L
    y_l = body.bot(z_l - 0.4 * c) + 0.5 * max(tmin, t_r * c) + 0.008
    low = _Wing((0, y_l, z_l), b_l, _planform(b_l, [0, 1], [c, c * taper], 0.0, round_tip=round_tip),
                (t_r, t_r), tmin, dihedral=p.uniform("lower_dihedral", 1.5, 4.0))
    y_u = y_l + gap
    up = _Wing((0, y_u, z_l + stagger), b_u,
               _planform(b_u, [0, 1], [c, c * taper], p.uniform("upper_sweep", 0.0, 4.0), round_tip=round_tip),
               (t_r, t_r), tmin, dihedral=p.uniform("upper_dihedral", 0.0, 2.5))
    parts += [low.mesh(), up.mesh()]

    side = []
    rs = max(tmin / 2, 0.006)
    # interplane struts: for each bay a front and a rear strut at the same x on both wings
    bays = p.choice("bays", [1, 2], p=[0.7, 0.3])
    eta_out = p.uniform("strut_eta", 0.62, 0.8)
    for k in range(bays):
        xk = b_l * eta_out * (k + 1) / bays * min(1.0, b_u / b_l)
        el, eu = xk / b_l, xk / b_u
        for frac in (0.18, 0.72):
            side.append(_strut(low.point(el, frac, 0.0), up.point(eu, frac, 0.0), rs))
    # cabane struts from the fuselage top to the upper wing centre
    for frac in (0.15, 0.7):
        pu = up.point(0.6 * W / b_u, frac, 0.0)
        zb = pu[2] - 0.02
        side.append(_strut((W * 0.45, body.top(zb) - 0.01, zb), pu, rs))
    # landing gear
    rw = p.uniform("wheel_r", 0.04, 0.055)
    ww = max(tmin, 0.35 * rw)
    zg = z_l + p.uniform("gear_pos", 0.0, 0.05)
    y_g = body.bot(zg) - p.uniform("gear_len", 0.06, 0.09)
    xt = W + p.uniform("track", 0.02, 0.05)
    side.append(_wheel((xt, y_g, zg), rw, ww))
    side.append(_strut((W * 0.6, body.bot(zg + 0.05) + 0.01, zg + 0.05), (xt - ww, y_g, zg + 0.004), rs))
    side.append(_strut((W * 0.6, body.bot(zg - 0.07) + 0.01, zg - 0.07), (xt - ww, y_g, zg - 0.004), rs))
    parts.append(P.cylinder(rs * 1.5, (-xt, y_g, zg), (xt, y_g, zg), sections=8))
    parts += _mirrored(side)
    zs = z_tail + 0.06
    parts.append(_strut((0, body.bot(zs) + 0.008, zs + 0.01), (0, body.bot(zs) - 0.035, zs - 0.03), rs))

    # tail
    bh = p.uniform("stab_span", 0.13, 0.19)
    ch = p.uniform("stab_chord", 0.08, 0.11)
    z_hle = z_tail + ch + 0.005
    stab = _Wing((0, body.at(z_hle - 0.5 * ch)[0], z_hle), bh,
                 _planform(bh, [0, 1], [ch, ch * 0.8], 0.0, round_tip=0.3 if p.flag("stab_round", 0.6) else 0.0),
                 (0.12, 0.12), tmin)
    parts.append(stab.mesh())
    cf = p.uniform("fin_chord", 0.09, 0.13)
    hf = p.uniform("fin_height", 0.07, 0.11)
    z_fle = z_tail + cf
    y_f = body.min_top(z_fle, z_fle - cf) - 0.003
    fin = _fin(z_fle, hf, cf, p.uniform("fin_taper", 0.55, 0.8), p.uniform("fin_sweep", 10, 35), (0.12, 0.12),
               tmin, round_tip=0.35 if p.flag("fin_round", 0.6) else 0.0, y_root=y_f,
               embed=y_f - body.at(z_fle - cf / 2)[0])
    parts.append(fin.mesh())
    return parts


def _twin_boom(p: _Params):
    L = 1.0
    z0 = L / 2
    z_tail = z0 - L
    prop = p.choice("propulsion", ["pusher", "tractor", "push_pull"], p=[0.4, 0.35, 0.25])
    lp = p.uniform("pod_len", 0.52, 0.66)
    R = p.uniform("pod_width", 0.045, 0.065)
    Hh = R * p.uniform("pod_height", 1.0, 1.25)
    r_end = R * (p.uniform("pod_end", 0.3, 0.45) if prop != "tractor" else p.uniform("pod_end", 0.15, 0.3))
    pod = _Body(z0, lp, [0, 0.15, 0.55, 1],
                [Hh, Hh, Hh * 0.95, r_end * 1.2],
                [-Hh, -Hh, -Hh * 0.9, -r_end * 0.8],
                [R, R, R * 0.95, r_end],
                nose=(p.uniform("nose_len", 0.12, 0.22), p.uniform("nose_k", 1.7, 2.3), -0.15 * Hh, 0.03 if prop != "push_pull" else 0.45),
                samples=36)
    parts = [pod.mesh()]
    zc = z0 - p.uniform("canopy_pos", 0.08, 0.16)
    yc, w, h = pod.at(zc)
    parts.append(_ellipsoid((w * 0.75, h * 0.55, p.uniform("canopy_len", 0.06, 0.1)), (0, yc + h * 0.6, zc)))

    b = p.uniform("semi_span", 0.5, 0.7)
    tmin = _tmin(L, 2 * b)
    c = p.uniform("chord", 0.13, 0.18)
    taper = p.uniform("taper", 0.55, 0.9) if p.flag("tapered", 0.6) else 1.0
    z_le = z0 - lp * p.uniform("wing_pos", 0.35, 0.5)
    high = p.flag("high_wing", 0.6)
    t_r = p.uniform("t_ratio", 0.12, 0.15)
    y_w = pod.top(z_le - 0.4 * c) - 0.4 * max(tmin, t_r * c) if high else pod.at(z_le - 0.4 * c)[0]
    wing = _Wing((0, y_w, z_le), b, _planform(b, [0, 1], [c, c * taper], p.uniform("sweep", 0.0, 5.0),
                                              round_tip=0.08 if p.flag("round_tips", 0.3) else 0.0),
                 (t_r, t_r * 0.9), tmin, dihedral=p.uniform("dihedral", 0.5, 4.0))
    parts.append(wing.mesh())

    # booms
    r_prop = p.uniform("prop_r", 0.08, 0.12)
    rb = p.uniform("boom_r", 0.018, 0.026)
    xb_min = r_prop + rb + 0.02 if prop != "tractor" else R + 0.06
    xb = max(b * p.uniform("boom_x", 0.25, 0.4), xb_min)
    e_b = xb / b
    yb = wing.point(e_b, 0.4, 0.0)[1]
    side = []
    z_bf = wing.le(e_b)[2] + p.uniform("boom_fwd", 0.05, 0.18)
    rn = 0.0
    if prop == "tractor":
        rn = p.uniform("nacelle_r", 0.034, 0.045)
        z_bf = min(wing.le(e_b)[2] + p.uniform("nacelle_fwd", 0.12, 0.2), z0 - 0.08)
        zs = [z_bf, z_bf - 0.03, z_bf - 0.12, wing.le(e_b)[2] - c, wing.le(e_b)[2] - 1.4 * c, z_tail + 0.02]
        radii = [rn * 0.75, rn, rn, rn * 0.8, rb, rb * 0.7]
    else:
        zs = [z_bf, z_bf - 0.04, z_bf - 0.12, z_tail + 0.02]
        radii = [rb * 0.3, rb * 0.85, rb, rb * 0.7]
    side.append(_z_tube(zs, radii, xb, yb, 14))
    if prop == "tractor":
        side += _propeller((xb, yb, z_bf + 0.005), r_prop, p.choice("blades", [2, 3], p=[0.4, 0.6]),
                           p.uniform("blade_w", 0.016, 0.022), tmin, rn * 0.6, 0.05,
                           phase_alt=p.flag("prop_phase", 0.5))
    else:
        z_pe = z0 - lp
        parts += _propeller((0, pod.at(z_pe)[0], z_pe - 0.012), r_prop, p.choice("blades", [2, 3], p=[0.45, 0.55]),
                            p.uniform("blade_w", 0.016, 0.022), tmin, r_end * 0.9, 0.05, direction=-1.0,
                            phase_alt=p.flag("prop_phase", 0.5))
        if prop == "push_pull":
            yn = pod.at(z0)[0]
            parts += _propeller((0, yn, z0 + 0.005), r_prop * p.uniform("front_prop", 0.9, 1.05), 2,
                                p.uniform("front_blade_w", 0.016, 0.022), tmin, 0.45 * min(R, Hh), 0.05)

    # tail: fins on the booms, stabilizer between them
    cf = p.uniform("fin_chord", 0.1, 0.15)
    hf = p.uniform("fin_height", 0.09, 0.15)
    z_fle = z_tail + cf
    round_f = 0.3 if p.flag("fin_round", 0.4) else 0.0
    fin = _Wing((xb, yb, z_fle), hf, _planform(hf, [0, 1], [cf, cf * p.uniform("fin_taper", 0.5, 0.8)],
                                               p.uniform("fin_sweep", 5, 35), round_tip=round_f),
                (0.12, 0.12), tmin, kind="v", embed=0.6 * rb)
    side.append(fin.mesh())
    if p.flag("ventral_fins", 0.3):
        hv = hf * p.uniform("ventral", 0.3, 0.45)
        side.append(_Wing((xb, yb, z_fle - 0.1 * cf), hv, _planform(hv, [0, 1], [cf * 0.8, cf * 0.6], 10.0),
                          (0.12, 0.12), tmin, kind="v", cant=180.0, embed=0.6 * rb).mesh())
    stab_high = p.flag("stab_on_fins", 0.35)
    ch = p.uniform("stab_chord", 0.08, 0.12)
    over = p.uniform("stab_overhang", 0.0, 0.04)
    bs = xb + over
    if stab_high:
        tip = fin.le(1.0) if not round_f else fin.le(1.0 - round_f)
        ys = tip[1] - 0.25 * max(tmin, 0.12 * ch)
        z_s = tip[2] + 0.1 * fin.chord(1.0)
    else:
        ys = yb
        z_s = z_tail + ch + 0.01
    stab = _Wing((0, ys, z_s), bs, _planform(bs, [0, 1], [ch, ch], 0.0), (0.12, 0.12), tmin)
    parts.append(stab.mesh())
    parts += _mirrored(side)
    return parts


_BUILDERS = {
    "airliner": _airliner,
    "business_jet": _business_jet,
    "fighter": _fighter,
    "light_prop": _light_prop,
    "glider": _glider,
    "biplane": _biplane,
    "twin_boom": _twin_boom,
}
