"""Headless commands of the inference engine: ``reconstruct`` and ``bench``.

``add_commands(subparsers)`` registers both on an argparse sub-parser set (``model/cli.py`` calls
it); ``python -m model.engine_cli ...`` runs them stand-alone.

reconstruct::

    reconstruct --category chair --sketch A.png --view 30,15 [--sketch B.png --view 120,15
                [--mask M.png]] ... -o OUT.{obj,ply,stl,glb} [--weights PATH] [--device D]
                [--points CLOUD.{ply,xyz,txt,npy}] [--mesh START.{obj,off,ply,stl} [--up z] [--fit-steps N]]

``--mesh`` starts from an existing mesh (``Session.open_mesh``, the app's File > Open mesh: made
watertight, the features fitted to it); the sketches after it refine it or, with a mask (the first
one too), edit it; with no sketch the fitted shape itself is written.

Each ``--sketch`` starts a step; the ``--view`` (required, "AZ,EL" in degrees, elevation in the
canvas range -15..45) and ``--mask`` (optional) after it belong to it. A mask makes the step a
masked edit (not allowed on the first step). The steps run through the same ``Session`` the app
uses, and the final mesh is written atomically; on any error (unreadable or empty image, bad view,
mismatched options, missing weights) the command prints ``error: ...``, exits with status 2 and
writes nothing.

Sketch images (``read_sketch``): PNG (or anything OpenCV reads), grey or colour, 8 or 16 bits. If
the image is one colour on transparency, the opaque pixels are the strokes; other transparency is
composited over white (as the app's File > Load sketch does; ``model.images``). Then the polarity is
detected: the background is the level of the image border (a 2-pixel frame) when at least 75 % of
it agrees, else the majority level of the whole image; on a light background the strokes are the
dark pixels (a drawing), on a dark background the light ones (the model's own convention, white
strokes on black). Images of another size are padded to a square with background and resized to
256x256 (a notice is printed); a pixel is a stroke when at least a third of it is covered.
Mask images (``read_mask``): white pixels (or the opaque ones, of one colour on transparency; other
transparency is read over black) mark the edit region;
resized like sketches, a pixel is marked when at least half of it is covered.
``--points`` (sketch-guided point-cloud completion; needs completion weights, e.g. ``--weights``
of a model trained with ``lift_extra_channels = 1``): a partial point cloud in the shapes' frame
(``model.pointcloud.read_points``: PLY, XYZ/TXT columns or an (N, 3) NPY; points outside the unit
cube are dropped with a notice; ``--up z`` turns a Z-up cloud, as it does the ``--mesh``) that
conditions every step (``Session.set_points``).

bench::

    bench --json OUT.json [--repeats 5] [--category chair] [--weights PATH] [--threads auto|N]
          [--stress] [--limit-malloc]

``--threads auto`` (the default of both commands) uses ``session.auto_threads()``: the CPUs not
already kept busy by other processes. On a CPU shared with busy processes, torch's default of
one OpenMP thread per core is 10x slower than one thread (BENCHMARKS.md).

Medians of ``--repeats`` runs of the first generate, a next-view generate, a masked edit, a
reference sketch and a scale step, the coarse-to-fine vs dense 128^3 occupancy evaluation of the
same state (time ratio and occupancy IoU), that extraction with the point decoder called on 2048 to
65536 points at a time (``decode_chunk_sweep``: time, and the largest difference from the default chunk), the peak RSS and the RSS growth per step while the
undo history fills; a table is printed and the figures are written as JSON. ``--stress`` adds
the coarse-to-fine IoU on exact (binary) occupancy of procedural shapes, the worst case. Without trained weights (``weights.weights_path(category)`` missing and no
``--weights``) it uses ``session.fit_demo_model``: seeded random networks with a point decoder
fitted for a few seconds to a procedural shape, so that the field has a real surface.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import logging
import math
import os
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from .cameras import IMG, UI_ELEVATION_RANGE, View
from .extract import MIRRORS
from .shapes import CATEGORIES

log = logging.getLogger(__name__)

BENCH_KEYS = ("generate_first_s", "generate_next_s", "edit_s", "reference_sketch_s", "scale_s", "dense_128_s",
              "speedup_vs_dense", "iou_vs_dense", "peak_rss_mb")
TARGETS = {"generate_first_s": "<= 1.0", "generate_next_s": "<= 1.0", "edit_s": "<= 1.2",
           "reference_sketch_s": "<= 0.05", "speedup_vs_dense": ">= 20", "iou_vs_dense": ">= 0.995",
           "peak_rss_mb": "<= 2048"}


class CliError(ValueError):
    """A bad command line or input file: printed as ``error: ...``, exit status 2."""


# ----------------------------------------------------------------------------------------------
# images and views
# ----------------------------------------------------------------------------------------------


def _read_image(path) -> np.ndarray:
    """The image file as OpenCV reads it unchanged (grey, BGR or BGRA, 8 or 16 bits), or a ``CliError``
    naming it and why it cannot be used."""
    from .images import TooLarge, decode

    p = Path(path)
    if not p.is_file():
        raise CliError(f"cannot read the image {p}: {'it is a folder' if p.is_dir() else 'no such file'}")
    try:
        data = p.read_bytes()
    except OSError as e:
        raise CliError(f"cannot read the image {p}: {e.strerror or e}") from e
    try:
        img = decode(data)
    except TooLarge as e:
        raise CliError(f"cannot read the image {p}: {e}") from None
    if img is None:
        raise CliError(f"cannot read the image {p}: not an image OpenCV can decode")
    return img


def _grey(img: np.ndarray, background: float) -> np.ndarray:
    """(H, W) float32 grey in [0, 1], transparency over ``background`` (0 black, 1 white)."""
    from .images import flatten

    return flatten(img, 255.0 * background) / 255.0


def _fit_square(a: np.ndarray, fill: float) -> tuple[np.ndarray, str | None]:
    """Pad to a square with ``fill`` and resize to IMG x IMG (area for shrinking)."""
    import cv2

    h, w = a.shape
    if (h, w) == (IMG, IMG):
        return a, None
    n = max(h, w)
    sq = np.full((n, n), fill, np.float32)
    sq[(n - h) // 2:(n - h) // 2 + h, (n - w) // 2:(n - w) // 2 + w] = a
    interp = cv2.INTER_AREA if n > IMG else cv2.INTER_LINEAR
    return cv2.resize(sq, (IMG, IMG), interpolation=interp), f"resized {w}x{h} to {IMG}x{IMG}"


def read_sketch(path) -> tuple[np.ndarray, list[str]]:
    """A (256, 256) float32 sketch, strokes 1.0 on 0.0, from an image file, and notes on what was
    done (polarity, resizing). See the module docstring for the rules."""
    from .images import alpha_ink
    from .session import check_sketch

    img = _read_image(path)
    notes = []
    a = alpha_ink(img)
    if a is not None:
        s = a
        notes.append("strokes from the alpha channel")
    else:
        g = _grey(img, 1.0)
        border = np.concatenate([g[:2].ravel(), g[-2:].ravel(), g[:, :2].ravel(), g[:, -2:].ravel()])
        light = float((border > 0.5).mean())
        if light >= 0.75:
            light_bg = True
        elif light <= 0.25:
            light_bg = False
        else:
            light_bg = float(np.median(g)) > 0.5
        s = 1.0 - g if light_bg else g
        notes.append("dark strokes on a light background" if light_bg else "light strokes on a dark background")
    s, resized = _fit_square(s, 0.0)
    if resized:
        notes.append(resized)
    s = (s >= 1.0 / 3.0).astype(np.float32)
    try:
        return check_sketch(s), notes
    except ValueError as e:
        raise CliError(f"{path}: {e}") from e


def read_mask(path, notes: list | None = None) -> np.ndarray:
    """A (256, 256) bool edit mask from an image file (white / opaque = edit); what was done to fit
    it (padded, resized) is appended to ``notes`` when given."""
    from .images import alpha_ink
    from .session import check_mask

    img = _read_image(path)
    a = alpha_ink(img)
    m = a if a is not None else _grey(img, 0.0)
    m, resized = _fit_square(m, 0.0)
    if notes is not None and resized:
        notes.append(resized)
    try:
        return check_mask(m >= 0.5)
    except ValueError as e:
        raise CliError(f"{path}: {e}") from e


def int_at_least(lo: int, hi: int | None = None, unit: str = ""):
    """An argparse type: a whole number of at least ``lo`` (and at most ``hi``, if given; ``unit``,
    e.g. ``"pixels"``, said after the range)."""

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            n = lo - 1
        if n < lo or (hi is not None and n > hi):
            what = f"of at least {lo}" if hi is None else f"from {lo} to {hi}"
            raise argparse.ArgumentTypeError(f"must be a whole number {what}{' ' + unit if unit else ''}, not {text!r}")
        return n

    return parse


def float_in(lo: float, hi: float = math.inf, above: bool = False):
    """An argparse type: a finite number from ``lo`` (or above it, with ``above``) to ``hi``."""

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            x = math.nan
        if not (math.isfinite(x) and (x > lo if above else x >= lo) and x <= hi):
            what = f"{lo:g} to {hi:g}" if math.isfinite(hi) else f"{'above' if above else 'at least'} {lo:g}"
            raise argparse.ArgumentTypeError(f"must be a number {what}, not {text!r}")
        return x

    return parse


def _nearest_existing(p: Path) -> Path:
    p = Path(os.path.abspath(p))
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def check_output_file(path, what: str = "the output") -> Path:
    """``path`` as a ``Path`` if a file can be written there (its folder made if need be), checked
    before a command's work: else a ``CliError`` naming it and why (a folder, a file where a folder
    should be, an unwritable folder)."""
    p = Path(path)
    if p.is_dir():
        raise CliError(f"cannot write {what} {p}: it is a folder")
    parent = _nearest_existing(p.parent)
    if not parent.is_dir():
        raise CliError(f"cannot write {what} {p}: {parent} is a file, not a folder")
    if not os.access(parent, os.W_OK):
        raise CliError(f"cannot write {what} {p}: the folder {parent} is not writable")
    return p


def check_output_folder(path, what: str = "the output") -> Path:
    """``path`` as a ``Path`` if it is a folder or one can be made there, checked before a
    command's work: else a ``CliError`` naming it and why."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise CliError(f"cannot write {what} to {p}: {p} is a file, not a folder")
    if not p.exists():
        parent = _nearest_existing(p)
        if not parent.is_dir():
            raise CliError(f"cannot write {what} to {p}: {parent} is a file, not a folder")
        if not os.access(parent, os.W_OK):
            raise CliError(f"cannot write {what} to {p}: the folder {parent} is not writable")
    return p


def parse_view(text: str, elevation_range=UI_ELEVATION_RANGE) -> View:
    """'AZ,EL' in degrees -> View; the elevation must lie in the canvas range (-15..45)."""
    parts = str(text).replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        az, el = float(parts[0]), float(parts[1])
    except ValueError:
        raise CliError(f"a view is 'AZIMUTH,ELEVATION' in degrees (e.g. 30,15), got {text!r}") from None
    if not (math.isfinite(az) and math.isfinite(el)):
        raise CliError(f"the view {text!r} is not finite")
    lo, hi = elevation_range
    if not lo <= el <= hi:
        raise CliError(f"the elevation {el:g} of view {text!r} is outside the canvas range {lo:g}..{hi:g}")
    return View(az, el)


# ----------------------------------------------------------------------------------------------
# reconstruct
# ----------------------------------------------------------------------------------------------


class _StepAction(argparse.Action):
    """Collects --sketch / --view / --mask in command-line order into ``namespace.steps``."""

    def __call__(self, parser, namespace, values, option_string=None):
        items = list(getattr(namespace, "steps", None) or [])
        items.append((self.metavar_kind, values))
        namespace.steps = items

    def __init__(self, option_strings, dest, kind=None, **kw):
        super().__init__(option_strings, "steps", **kw)
        self.metavar_kind = kind


def group_steps(items, start_shape: bool = False) -> list[dict]:
    """[(kind, value)] in command-line order -> [{"sketch", "view", "mask"}], or a CliError.
    ``start_shape``: the session starts with a shape (``--mesh``), so no sketch is needed and the
    first may have a mask."""
    steps: list[dict] = []
    for kind, value in items or []:
        if kind == "sketch":
            steps.append({"sketch": value, "view": None, "mask": None})
            continue
        if not steps:
            raise CliError(f"--{kind} {value} comes before any --sketch; give --sketch first, then its --view")
        if steps[-1][kind] is not None:
            raise CliError(f"sketch {steps[-1]['sketch']} has more than one --{kind}")
        steps[-1][kind] = value
    n_s = len(steps)
    n_v = sum(s["view"] is not None for s in steps)
    if n_s == 0 and not start_shape:
        raise CliError("give at least one --sketch PNG --view AZ,EL (or a --mesh to start from)")
    if n_v != n_s:
        missing = [s["sketch"] for s in steps if s["view"] is None]
        raise CliError(f"{n_s} --sketch but {n_v} --view: every sketch needs its own --view "
                       f"(missing for {', '.join(missing)})")
    if steps and steps[0]["mask"] is not None and not start_shape:
        raise CliError("the first sketch cannot have a --mask: an edit needs an existing shape (or a --mesh)")
    return steps


def _check_output(out) -> Path:
    from .session import EXPORT_FORMATS

    p = Path(out)
    if p.suffix.lower() not in EXPORT_FORMATS:
        raise CliError(f"cannot write {p}: unknown format {p.suffix!r} (use one of {', '.join(EXPORT_FORMATS)})")
    if not p.parent.is_dir():
        from .data.store import missing_folder

        raise CliError(f"cannot write {p}: {missing_folder(p.parent)}")
    return check_output_file(p, "the mesh")


def other_category_notice(weights, description: dict, category: str) -> None:
    """Print a notice when the ``description`` of ``weights`` says they were trained on another category."""
    trained_on = (description or {}).get("category")
    if trained_on and trained_on != category:
        print(f"notice: {weights} was trained on {trained_on} shapes, not {category}: expect a poor "
              f"{category} (--category {trained_on} matches it)")


def _load_session(category, weights, device, resolution, threads, history=32):
    from .session import Session
    from .weights import WeightsError, load_model

    try:
        if weights:
            model, description = load_model(weights, device)
            other_category_notice(weights, description, category)
            return Session(category, model=model, resolution=resolution, threads=threads, history=history)
        return Session(category, device=device, resolution=resolution, threads=threads, history=history)
    except WeightsError as e:
        hint = "" if weights else "; pass --weights PATH to use a weights file"
        raise CliError(f"{e}{hint}") from e


def _mirror_arg(value: str | None, category: str) -> str | None:
    """``--mirror``: a mode of ``extract.MIRRORS``, "off", or None for the category's default (the app's)."""
    from .extract import MIRROR_DEFAULT

    if value is None:
        return MIRROR_DEFAULT.get(category)
    return None if value == "off" else value


def _height_arg(text: str) -> tuple[float, str]:
    """'90cm' -> (90.0, 'cm')."""
    from .session import UNITS

    t = text.strip().lower().replace(" ", "")
    for unit in sorted(UNITS, key=len, reverse=True):
        if t.endswith(unit):
            try:
                v = float(t[: -len(unit)])
            except ValueError:
                break
            if math.isfinite(v) and v > 0:
                return v, unit
            break
    raise argparse.ArgumentTypeError(f"a height is a positive length with its unit ({', '.join(UNITS)}), "
                                     f"e.g. 90cm, not {text!r}")


def _export_options(args):
    from .session import ExportOptions

    h = getattr(args, "height", None)
    return ExportOptions(resolution=getattr(args, "export_resolution", None), smooth=getattr(args, "smooth", 0),
                         height=h[0] if h else None, unit=h[1] if h else "cm",
                         ground=bool(getattr(args, "ground", False)), z_up=bool(getattr(args, "z_up", False)),
                         min_part=float(getattr(args, "min_part", 0.0) or 0.0)).check()


def reconstruct(args) -> int:
    """The ``reconstruct`` command (returns the exit status)."""
    from .data.store import refuse_overwriting

    try:
        out = _check_output(args.out)
        options = _export_options(args)
        start_mesh = getattr(args, "mesh", None)
        steps = group_steps(args.steps, start_shape=bool(start_mesh))
        try:
            refuse_overwriting(out, [start_mesh, getattr(args, "points", None), args.weights]
                               + [f for st in steps for f in (st["sketch"], st["mask"])], "the mesh")
        except ValueError as e:
            raise CliError(str(e)) from e
        if start_mesh:
            from .shapes.importer import import_mesh

            mesh_in, info = import_mesh(start_mesh, up=args.up, outliers="drop")  # as File > Open mesh
            for w in info.get("warnings") or []:  # e.g. the few vertices far outside the rest left out
                print(f"warning: {w}")
        inputs = []
        for st in steps:
            sketch, notes = read_sketch(st["sketch"])
            view = parse_view(st["view"])
            mask_notes: list[str] = []
            mask = read_mask(st["mask"], mask_notes) if st["mask"] else None
            for name, ns in ((st["sketch"], notes), (st["mask"], mask_notes)):
                for n in ns:
                    if n.startswith("resized"):
                        print(f"notice: {name}: {n}")
            log.info("%s: %s", st["sketch"], ", ".join(notes))
            inputs.append((st, sketch, view, mask))
        points = None
        if getattr(args, "points", None):
            from .pointcloud import read_points

            points, notes = read_points(args.points, up=args.up)
            for n in notes:
                print(f"notice: {args.points}: {n}")
        session = _load_session(args.category, args.weights, args.device, args.resolution, args.threads,
                                history=0)
        session.mirror = _mirror_arg(getattr(args, "mirror", None), args.category)
        if options.resolution is not None:
            session.check_export_resolution(options.resolution)  # before the work, not after it
        if points is not None:
            session.set_points(points)
            print(f"point cloud: {len(session.points)} points from {args.points} condition every step")
        if start_mesh:
            from .mesh_fit import keeps_mirror
            from .recording import mesh_iou

            keep, sym = keeps_mirror(mesh_in)
            if session.mirror is not None and getattr(args, "mirror", None) is None and not keep:
                session.mirror = None  # as the app opens it: the mesh's asymmetry kept
                print(f"notice: {start_mesh} is not its own mirror image (volume IoU {sym:.3f}): Mirror off "
                      "(--mirror mean keeps it)")
            res = session.open_mesh(mesh_in, steps=args.fit_steps)
            print(f"step 0: opened {start_mesh} (made watertight in {info['seconds']:.1f} s), fitted in "
                  f"{res.timings.get('fit', 0.0):.1f} s: volume IoU {mesh_iou(res.mesh, mesh_in):.3f} with the mesh, "
                  f"{len(res.mesh.faces)} faces")
        for i, (st, sketch, view, mask) in enumerate(inputs, 1):
            res = session.generate(sketch, view, mask)
            print(f"step {i}: {res.kind} from {st['sketch']} at az {view.azimuth:g}, el {view.elevation:g}"
                  f"{' with mask ' + st['mask'] if mask is not None else ''}: {res.seconds:.2f} s, "
                  f"{len(res.mesh.vertices)} vertices, {len(res.mesh.faces)} faces")
        if session.mesh is None or not len(session.mesh.faces):
            raise CliError("the reconstruction is empty (the occupancy field has no surface); nothing written")
        from .session import write_mesh

        glb = out.suffix.lower() == ".glb"
        written = session.export_mesh(options, glb=glb)
        write_mesh(written, out)
        print(f"wrote {out} ({len(written.vertices)} vertices, {len(written.faces)} faces; "
              f"{options.describe(glb=glb)})")
        return 0
    except (ValueError, OSError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


# ----------------------------------------------------------------------------------------------
# bench
# ----------------------------------------------------------------------------------------------


def _current_rss_mb() -> float:
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:  # pragma: no cover - not Linux
        return float("nan")


def _threads_arg(value: str):
    if value == "auto":
        return value
    try:
        n = int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--threads takes a number >= 1 or 'auto', got {value!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"--threads takes a number >= 1 or 'auto', got {value!r}")
    return n


def _peak_rss_mb() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return r / 1024.0 if sys.platform != "darwin" else r / 2**20


def _median_time(fn, repeats: int, before=None) -> tuple[float, list[float]]:
    ts = []
    for _ in range(repeats):
        if before is not None:
            before()
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return float(statistics.median(ts)), ts


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    u = np.logical_or(a, b).sum()
    return float(np.logical_and(a, b).sum() / u) if u else 1.0


def _stress(say) -> dict:
    """c2f vs dense IoU on the exact (binary) occupancy of procedural shapes: the worst case for
    coarse-to-fine evaluation (no smooth field to warn of thin parts)."""
    from .data.occupancy import inside
    from .extract import DEFAULT_RULE, LEGACY_RULE, Extractor
    from .render import intersector
    from .shapes import generate

    out = {}
    for cat, seed in (("chair", 3), ("airplane", 3)):
        mesh, info = generate(cat, seed)
        isect = intersector(mesh)
        e = Extractor(lambda p, m=mesh, i=isect: inside(m, p, i).astype(np.float32))
        dense = e.dense(128)
        for name, rule in (("default", DEFAULT_RULE), ("legacy", LEGACY_RULE),
                           ("legacy_margin11", dataclasses.replace(LEGACY_RULE, final_margin=1))):
            c = e.extract(128, rule)
            key = f"{cat}_{info.get('subtype')}_{name}"
            out[key] = {"iou": round(_iou(dense.values > 0.5, c.values > 0.5), 4), "points": c.evaluated,
                        "point_ratio": round(dense.evaluated / c.evaluated, 1)}
            say(f"stress {key}: IoU {out[key]['iou']}, {c.evaluated} points ({out[key]['point_ratio']}x fewer)")
    return out


def run_bench(category: str = "chair", repeats: int = 5, weights=None, device=None, threads=None,
              fit_steps: int = 150, dense_repeats: int = 1, resolution: int = 128, stress: bool = False,
              history_steps: int = 12, limit_malloc: bool = False, say=print) -> dict:
    """Run the benchmark and return its figures (see the module docstring)."""
    import torch

    from . import weights as W
    from .extract import LEGACY_RULE
    from .lines import sketch_of
    from .render import Renderer
    from .session import Session, auto_threads, fit_demo_model, limit_malloc_fragmentation
    from .shapes import generate

    if repeats < 1:
        raise CliError("--repeats must be at least 1")
    if threads is not None:
        torch.set_num_threads(auto_threads() if threads == "auto" else max(1, int(threads)))
    malloc_limited = limit_malloc_fragmentation() if limit_malloc else False
    load0 = os.getloadavg()
    t_all = time.perf_counter()
    shape = None
    if weights:
        model, _ = W.load_model(weights, device)
        wdesc = f"weights file {weights}"
    elif W.weights_path(category).exists():
        model, _ = W.load_model(category, device)
        wdesc = f"bundled weights {W.weights_path(category).name}"
    else:
        from .nets import NetConfig

        t = time.perf_counter()
        dm = fit_demo_model(NetConfig(), category, steps=fit_steps, device=device)
        model, shape, wdesc = dm.model, dm.shape, dm.description + f" (fitted in {time.perf_counter() - t:.1f} s)"
    say(f"weights: {wdesc}")
    if shape is None:
        shape, _ = generate(category, 3)
    v0, v1 = View(30.0, 15.0), View(120.0, 15.0)
    r = Renderer(shape)
    m0, m1 = r.render(v0), r.render(v1)
    s0, s1 = sketch_of(m0), sketch_of(m1)
    # the edit: erase the lower third of the first view's drawing inside a mask over it
    rows = np.where(m0.mask.any(1))[0]
    cut = int(rows[0] + 2 * (rows[-1] - rows[0]) / 3)
    mask = np.zeros((IMG, IMG), bool)
    mask[cut:, :] = True
    s_edit = s0.copy()
    s_edit[cut + 4:] = 0.0
    if not (s_edit >= 0.5).any():
        s_edit = s0

    session = Session(category, model=model, resolution=resolution, device=device)
    say(f"threads {torch.get_num_threads()}, bf16 autocast {'on' if session.bf16 else 'off'}, "
        f"load average {load0[0]:.1f} on {os.cpu_count()} CPUs")
    # warm-up (one untimed pass of every step)
    session.generate(s0, v0)
    session.generate(s1, v1)
    session.generate(s_edit, v0, mask)
    session.reference_sketch(v1)
    session.set_scale(1.2)
    session.reset()

    res = {}
    first_runs = []
    res["generate_first_s"], _ = _median_time(lambda: first_runs.append(session.generate(s0, v0)), repeats,
                                              before=session.reset)
    next_runs = []
    res["generate_next_s"], _ = _median_time(lambda: next_runs.append(session.generate(s1, v1)), repeats,
                                             before=lambda: session.undo() if session.n_views > 1 else None)
    edit_runs = []
    res["edit_s"], _ = _median_time(lambda: edit_runs.append(session.generate(s_edit, v0, mask)), repeats,
                                    before=lambda: session.undo() if session.n_views > 2 else None)
    # the same edit with mirror symmetry on (the app's default): the edit is
    # made a second time as seen in the mirror, and the extraction is symmetric
    session.undo()

    def mirrored_two_view_state():
        if session.n_views > 2:
            session.undo()  # the two-view state, extracted plain: the undo brings back mirror None
        session.mirror = "mean"

    mirror_runs = []
    mirror_edit_s, _ = _median_time(lambda: mirror_runs.append(session.generate(s_edit, v0, mask)), repeats,
                                    before=mirrored_two_view_state)
    session.undo()  # back to the two-view state (extracted plain: the undo restores mirror None)
    session.mirror = None
    views = iter([View(15.0 + 47.0 * i, 20.0 + 5.0 * (i % 3)) for i in range(repeats)])
    res["reference_sketch_s"], _ = _median_time(lambda: session.reference_sketch(next(views)), repeats)
    res["scale_s"], _ = _median_time(lambda: session.set_scale(1.2), repeats,
                                     before=lambda: session.undo() if session.scale != 1.0 else None)
    session.undo()
    res["scale_with_sketch_s"], _ = _median_time(lambda: session.set_scale(1.2, s1, v1), repeats,
                                                 before=lambda: session.undo() if session.scale != 1.0 else None)
    session.undo()
    # coarse-to-fine vs dense occupancy of the two-view state
    c2f_s, _ = _median_time(lambda: session.extraction(), repeats)
    c2f = session.extraction()
    dense_times = []
    dense = None
    for _ in range(max(1, dense_repeats)):
        t = time.perf_counter()
        dense = session.extraction(dense=True, resolution=128)
        dense_times.append(time.perf_counter() - t)
    res["dense_128_s"] = float(statistics.median(dense_times))
    # the same extraction with other point-decoder chunk sizes (the default is the baseline, same run)
    default_chunk, sweep = session.decode_chunk, {}
    for chunk in sorted({2048, 4096, 8192, 16384, 32768, 65536, default_chunk}):
        session.decode_chunk = chunk
        t_chunk, _ = _median_time(lambda: session.extraction(), repeats)
        diff = float(np.abs(session.extraction().values - c2f.values).max())
        sweep[str(chunk)] = {"extract_s": t_chunk, "max_abs_diff": diff}
        say(f"decode chunk {chunk}: extraction {t_chunk:.3f} s, largest difference from chunk {default_chunk}: {diff:.2g}")
    session.decode_chunk = default_chunk
    res["speedup_vs_dense"] = res["dense_128_s"] / c2f_s
    res["iou_vs_dense"] = _iou(dense.values > 0.5, c2f.values > 0.5)
    # mirror symmetry (the app's default) against the plain extraction, same run
    session.mirror = "mean"
    mirror_s, _ = _median_time(lambda: session.extraction(), repeats)
    mirror_points = session.extraction().evaluated
    session.mirror = None
    # the baseline in the same run: the extraction rule before the near-miss cells (32^3 base)
    rule, session.rule = session.rule, LEGACY_RULE
    legacy_s, _ = _median_time(lambda: session.extraction(), repeats)
    legacy = session.extraction()
    session.rule = rule
    # memory of a long session: RSS growth per step while the history fills
    rss0 = _current_rss_mb()
    for i in range(history_steps):
        session.generate(s1 if i % 2 else s0, v1 if i % 2 else v0)
    rss_step = (_current_rss_mb() - rss0) / max(1, history_steps)
    res["peak_rss_mb"] = _peak_rss_mb()

    def med_timings(runs):
        keys = sorted({k for r_ in runs for k in r_.timings})
        return {k: round(statistics.median(r_.timings.get(k, 0.0) for r_ in runs), 4) for k in keys}

    res.update({
        "weights": wdesc,
        "category": category,
        "repeats": repeats,
        "threads": torch.get_num_threads(),
        "bf16": session.bf16,
        "cpu_count": os.cpu_count(),
        "load_average_start": round(load0[0], 2),
        "load_average_end": round(os.getloadavg()[0], 2),
        "malloc_limited": malloc_limited,
        "history_rss_per_step_mb": round(rss_step, 1),
        "history_steps": history_steps,
        "c2f_extract_s": c2f_s,
        "decode_chunk": default_chunk,
        "decode_chunk_sweep": sweep,
        "c2f_points": c2f.evaluated,
        "mirror_extraction": {"extract_s": mirror_s, "points": mirror_points, "edit_s": mirror_edit_s,
                              "edit_cells": min(int(r_.edit_mask.sum()) for r_ in mirror_runs),
                              "phases_edit": med_timings(mirror_runs)},
        "dense_points": dense.evaluated,
        "extraction": session.rule.settings(),
        "legacy_extraction": {"settings": LEGACY_RULE.settings(), "extract_s": legacy_s, "points": legacy.evaluated,
                              "speedup_vs_dense": res["dense_128_s"] / legacy_s,
                              "iou_vs_dense": _iou(dense.values > 0.5, legacy.values > 0.5)},
        "faces_first": len(first_runs[-1].mesh.faces),
        "faces_next": len(next_runs[-1].mesh.faces),
        "edit_cells": int(edit_runs[-1].edit_mask.sum()),
        "phases_first": med_timings(first_runs),
        "phases_next": med_timings(next_runs),
        "phases_edit": med_timings(edit_runs),
        "views": {"first": v0.as_tuple(), "next": v1.as_tuple(), "edit": v0.as_tuple()},
    })
    if stress:
        res["stress_binary_fields"] = _stress(say)
    res["total_s"] = time.perf_counter() - t_all
    _print_table(res, say)
    return res


def _print_table(res: dict, say=print) -> None:
    say(f"{'metric':<22}{'median':>12}  target")
    for k in BENCH_KEYS:
        v = res[k]
        unit = " MB" if k == "peak_rss_mb" else (" s" if k.endswith("_s") else "")
        say(f"{k:<22}{v:>10.4g}{unit:<3} {TARGETS.get(k, '')}")
    say(f"{'scale_with_sketch_s':<22}{res['scale_with_sketch_s']:>10.4g} s")
    say(f"coarse-to-fine: {res['c2f_points']} of {res['dense_points']} points, {res['c2f_extract_s']:.3f} s; "
        f"legacy rule (32^3 base, no near misses): {res['legacy_extraction']['points']} points, "
        f"speedup {res['legacy_extraction']['speedup_vs_dense']:.1f}, IoU {res['legacy_extraction']['iou_vs_dense']:.4f}")
    m = res["mirror_extraction"]
    say(f"mirror symmetry (the app's default): extraction {m['points']} points, "
        f"{m['extract_s']:.3f} s (plain {res['c2f_points']} points, {res['c2f_extract_s']:.3f} s, same run); "
        f"masked edit {m['edit_s']:.3f} s (plain {res['edit_s']:.3f} s)")
    say(f"RSS growth while the history fills: {res['history_rss_per_step_mb']} MB per step "
        f"({res['history_steps']} steps; malloc mmap threshold {'4 MB' if res['malloc_limited'] else 'glibc default'})")
    say(f"weights: {res['weights']}; threads {res['threads']}, bf16 {res['bf16']}, load average "
        f"{res['load_average_start']} -> {res['load_average_end']} on {res['cpu_count']} CPUs")


def bench(args) -> int:
    """The ``bench`` command (returns the exit status)."""
    from .data.store import atomic_write_bytes

    try:
        out = Path(args.json)
        if not out.parent.is_dir():
            raise CliError(f"cannot write {out}: the folder {out.parent} does not exist")
        res = run_bench(args.category, args.repeats, args.weights, args.device, args.threads, args.fit_steps,
                        args.dense_repeats, stress=args.stress, history_steps=args.history_steps,
                        limit_malloc=args.limit_malloc)
        atomic_write_bytes(out, (json.dumps(res, indent=1) + "\n").encode())
        print(f"wrote {out}")
        return 0
    except (ValueError, OSError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


# ----------------------------------------------------------------------------------------------
# registration
# ----------------------------------------------------------------------------------------------


def add_commands(subparsers) -> None:
    """Register ``reconstruct`` and ``bench`` on ``subparsers`` (from ``add_subparsers()``); each
    sets ``func`` to a callable taking the parsed namespace and returning the exit status."""
    r = subparsers.add_parser(
        "reconstruct", help="sketch images -> 3D mesh through the modeling session",
        description="Reconstruct a shape from one or more sketches (each --sketch followed by its --view and "
                    "an optional --mask) and write it as OBJ, PLY, STL or GLB.")
    r.add_argument("--category", choices=CATEGORIES, required=True)
    r.add_argument("--sketch", action=_StepAction, kind="sketch", metavar="PNG",
                   help="a sketch image (dark strokes on white or white on black; other sizes are resized)")
    r.add_argument("--view", action=_StepAction, kind="view", metavar="AZ,EL",
                   help="the view of the preceding sketch, degrees; elevation -15..45")
    r.add_argument("--mask", action=_StepAction, kind="mask", metavar="PNG",
                   help="edit mask of the preceding sketch (white = edit region): a masked edit")
    r.add_argument("-o", "--out", required=True, help="output mesh: .obj, .ply, .stl or .glb")
    r.add_argument("--weights", help="a weights file instead of the category's bundled weights")
    r.add_argument("--points", metavar="FILE", help="a partial point cloud (.ply, .xyz/.txt/.csv, .npy) in the "
                   "shapes' frame that conditions every step (needs completion weights)")
    r.add_argument("--mesh", metavar="FILE", help="start from this mesh (.obj, .off, .ply, .stl; made watertight "
                   "and fitted, as the app's File > Open mesh); the sketches then refine or, with a --mask, edit it")
    r.add_argument("--up", choices=("y", "z"), default="y", help="the up axis of the --mesh and --points files (default y)")
    r.add_argument("--fit-steps", type=int_at_least(0), default=None, metavar="N",
                   help="Adam steps fitting the shape to --mesh (default model.mesh_fit.FIT_STEPS; 0: its sketches only)")
    r.add_argument("--device", help="cpu (default), cuda, cuda:N or auto")
    r.add_argument("--resolution", type=int, default=128, help="marching-cubes resolution (default 128)")
    r.add_argument("--mirror", choices=MIRRORS + ("off",), default=None,
                   help="mirror symmetry about x = 0, as the app's Mirror button (default: as the app starts the "
                        "category, extract.MIRROR_DEFAULT: on; off: the networks' field as it is)")
    r.add_argument("--threads", type=_threads_arg, default="auto",
                   help="torch threads, or 'auto': the CPUs other processes leave idle (default)")
    x = r.add_argument_group("export (as the app's File > Export options)")
    x.add_argument("--export-resolution", type=int, default=None, metavar="N",
                   help="extract the written mesh again at N cells per side (e.g. 256; default: --resolution)")
    x.add_argument("--smooth", type=int, default=0, metavar="K", help="Taubin smoothing iterations (0-100)")
    x.add_argument("--height", type=_height_arg, default=None, metavar="LENGTH",
                   help="the shape's height with its unit, e.g. 90cm, 900mm, 0.9m (a .glb is written in metres, "
                        "other formats in that unit)")
    x.add_argument("--ground", action="store_true", help="lowest point at 0: the shape stands on the ground")
    x.add_argument("--z-up", action="store_true", help="+Z up (3D printing, CAD, Blender) instead of +Y")
    x.add_argument("--min-part", type=float, default=0.0, metavar="F",
                   help="drop separate pieces whose area is under F of the largest piece's (0-0.5, e.g. 0.05)")
    r.set_defaults(func=reconstruct, steps=None)

    b = subparsers.add_parser("bench", help="time the modeling session's steps",
                              description="Median timings of the engine's steps, coarse-to-fine vs dense "
                                          "occupancy and peak memory, as a table and JSON.")
    b.add_argument("--json", required=True, metavar="OUT", help="where to write the figures")
    b.add_argument("--repeats", type=int, default=5, help="runs per measurement (median; default 5)")
    b.add_argument("--category", choices=CATEGORIES, default="chair")
    b.add_argument("--weights", help="a weights file (default: bundled weights, else a fitted demo model)")
    b.add_argument("--device", help="cpu (default), cuda, cuda:N or auto")
    b.add_argument("--threads", type=_threads_arg, default="auto",
                   help="torch threads, or 'auto': the CPUs other processes leave idle (default)")
    b.add_argument("--fit-steps", type=int, default=150, help="decoder fitting steps of the demo model")
    b.add_argument("--dense-repeats", type=int, default=1, help="runs of the dense 128^3 evaluation (slow)")
    b.add_argument("--stress", action="store_true",
                   help="also check coarse-to-fine on exact binary occupancy of procedural shapes")
    b.add_argument("--history-steps", type=int, default=12,
                   help="extra steps to measure the RSS growth per step while the history fills")
    b.add_argument("--limit-malloc", action="store_true",
                   help="serve allocations >= 4 MB by mmap (session.limit_malloc_fragmentation)")
    b.set_defaults(func=bench)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m model.engine_cli", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true")
    add_commands(p.add_subparsers(dest="command", required=True))
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
