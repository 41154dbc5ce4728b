"""Session files: record every modeling step, save it, load it back, and replay it headlessly.

A *session file* is a folder (or a ``.zip`` archive of the same folder) that holds JSON, PNG and
mesh files only -- never a pickle, never a tensor. The engine's state is deterministic given the
same weights and the same inputs, so the recording stores the *inputs* of every step (the 256^2
sketch and mask images, the view, the scale) and its *result* (the mesh, for checking), and the
state is rebuilt by replaying the steps::

    SESSION/session.json            the document (below)
    SESSION/steps/0003_sketch.png   the sketch the engine got at step 3: 8-bit grey, 255 = stroke
    SESSION/steps/0003_mask.png     its editing mask (255 = masked), masked edits only
    SESSION/steps/0003_base.png     the canvas's raster base layer under the strokes (the reference
                                    sketch or a loaded image), when there was one
    SESSION/steps/0003_mesh.ply     the mesh after the step (binary PLY); a step whose mesh is
                                    byte-identical to an earlier one (undo, redo) points at that file
    SESSION/steps/0004_points.npy   the point cloud a ``points`` step set (a plain float32 (N, 3)
                                    ``.npy`` array, read with ``allow_pickle=False``)
    SESSION/steps/0005_input.ply    the mesh a ``mesh`` step opened (watertight, normalized: what
                                    ``Session.open_mesh`` got)
    SESSION/canvas/<hash>.png       raster bases of the canvas histories and drafts (content-named)

``session.json`` (``FORMAT_VERSION`` 1)::

    {"kind": "ga-sketching-session", "format": 1, "app_version": "0.1.0",
     "id": "20250301T101500Z-3f9a1c", "created": "2025-03-01T10:15:00.123Z", "modified": "...",
     "category": "chair",                         # the category at the start
     "weights": {"chair": {"kind": "bundle", "file": "chair.pt", "sha256": "9c1e...", "path": "..."}},
     "engine": {"resolution": 128, "history": 32, "margin": 0, "final_margin": 0, "base_resolution": 16,
                "band": [0.45, 0.3, 0.15], "band_gap": [0, 0, 1], "bf16": true, "grid": 64, "clip_to_sphere": true},
                                                  # no "band": made with extract.LEGACY_RULE
     "steps": [{"index": 0, "kind": "generate", "result": "first", "category": "chair",
                "view": [30.0, 15.0], "scale": 1.0, "n_views": 1,
                "started": "2025-03-01T10:15:20.480Z", "t": 20.36, "seconds": 0.84,
                "sketch": "steps/0000_sketch.png", "mask": null, "base": null,
                "mesh": "steps/0000_mesh.ply", "faces": 18220, "vertices": 9112,
                "strokes": {"ink": [{"tool": "pen", "width": 0.0117,
                                     "points": [[0.31, 0.42], [0.33, 0.44]]}],
                            "mask": [], "base_kind": ""},
                "can_undo": true, "can_redo": false, "bf16": true}, ...],
     "events": [{"t": 12.5, "kind": "stroke", "tool": "pen", "points": 41, "seconds": 1.2,
                 "view": [30, 15]}, ...],        # the interaction log (below)
     "canvas": {...} | null}                      # the app's canvas histories and drafts

A stroke's ``tool`` is one of the app's tools (``app.sketch.Tool``: pen, line, bar, eraser, mask,
unmask, mask_area, unmask_area: a lasso's region added to or removed from the mask, its points the
outline); ``bar``, ``mask_area`` and ``unmask_area`` came after format 1 without changing it, and an
older version refuses a canvas with one as a corrupt stroke. A step's ``sketch`` is the image the engine got (``Sketch.engine_image``),
which a replay feeds as it is.

``events`` is the interaction log of a user study (``Recorder.log``; it came after format 1 without
changing it, and files without it read as before): what the user did on the canvas between the
steps, each with ``t`` (seconds since ``created``) and ``kind``: ``stroke`` (``tool``, ``points``,
``seconds`` the stroke took, ``view``), ``undo_stroke`` / ``redo_stroke``, ``clear``, ``clear_mask``,
``invert_mask``, ``selection`` (``op``: move, duplicate, delete, flip, scale), ``view`` (the canvas
view after a rotation; consecutive ones are one event), ``load_sketch``. A replay does not use it.

Step kinds: ``generate`` (first sketch), ``refine``, ``edit`` (masked), ``scale`` (with
``target_scale`` and, optionally, the zoomed sketch and its view), ``undo``, ``redo``,
``reset``, ``category`` (a switch: ``category`` and its ``weights`` identity), ``points`` (the
point cloud that conditions the later steps, ``Session.set_points``: ``"points"`` names its
``.npy`` file, null clears it; ``n_points``). A session with a cloud may hold blank sketches
(cloud-only completion). ``points`` steps came after format 1 without changing it (files without
them read as before); an older version refuses a file that has one ("no valid kind"). ``mirror``
(``Session.set_mirror``: mirror symmetry about x = 0 turned on, ``"mirror": "mean"``, or off, null;
with the current shape extracted again, when there was one) came after format 1 the same way, and
so did ``mesh`` (File > Open mesh, ``Session.open_mesh``: ``"input"`` names the opened mesh's PLY,
``"fit_views"`` [[az, el], ...] and ``"fit_steps"`` the fit's settings, ``"source"`` the file's name,
``"up"`` the up axis it was read with, ``"y"`` or ``"z"``, absent in older files; a ``points`` step
read from a file has ``"source"`` and ``"up"`` too) and
every step's ``"mirror"``, the setting after the step (a replay runs each sketch and scale step
with it; files without it, and ``engine.mirror``'s absence, mean off). ``result`` is the
engine's own name of the step (``StepResult.kind``), which a replay checks. ``t`` is seconds
since ``created``; ``seconds`` the engine's time for the step. ``weights`` maps each category used
to the identity of its weights: a bundle's file name and sha256, or ``{"kind": "demo"}`` /
``{"kind": "random"}`` for development models that cannot be re-created. A step's ``bf16`` says whether
it ran under bf16 autocast (files from before it have only ``engine.bf16``, for every step); a replay
runs each step so where the CPU or GPU can, and in fp32 where not (and says so: ``replay``).

Writing is atomic: a folder is written into a temporary sibling and renamed into place (the old
folder, if any, is renamed away first and deleted afterwards); a ``.zip`` is written to a temporary
file and renamed. ``AutosaveStore`` keeps an app instance's autosave: step files are immutable
(written once, each atomically) and ``session.json`` -- the commit point -- is replaced last by
an atomic rename, so an interrupted autosave leaves the previous one loadable.

A file that is not valid JSON, misses a referenced file, holds an image of the wrong size or has a
newer format raises ``SessionFileError`` (a ``ValueError``) with a message for the user, before
anything is changed. Nothing here imports Qt; torch is imported only by ``replay``.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import logging
import math
import os
import re
import shutil
import socket
import threading
import time
import uuid
import zipfile
import zlib
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

import numpy as np

from .data.store import atomic_write_bytes, missing_folder, refuse_overwriting

log = logging.getLogger(__name__)

KIND = "ga-sketching-session"
FORMAT_VERSION = 1
SESSION_JSON = "session.json"
STEP_KINDS = ("generate", "refine", "edit", "scale", "undo", "redo", "reset", "category", "points", "mirror", "mesh")
SKETCH_KINDS = ("generate", "refine", "edit")
"""Steps that send a sketch to the engine at a view (``scale`` may, too)."""
RESULT_KIND = {"first": "generate"}
MAX_EVENTS = 100_000
"""The interaction log keeps at most this many events (the newest)."""
MERGED_EVENTS = ("view",)
"""Events of these kinds right after one of the same kind replace it."""
"""``StepResult.kind`` -> step kind where they differ."""
FILE_FIELDS = ("sketch", "mask", "base", "mesh", "points", "input")
"""Step fields that name a file of the session folder."""
IMAGE_SIZE = 256
PHOTO_MAX_SIDE = 1024
"""The longest side of a canvas reference photo (``canvas["underlays"]``: shown under the strokes,
never given to the model), the one kind of image in a session file that is not 256x256."""
IOU_OK = 0.99
"""A replayed mesh matches the recorded one when their IoU is at least this."""
IOU_OK_ACROSS_PRECISION = 0.95
"""The same, where the steps were recorded under bf16 autocast (a CPU with AMX or AVX512-BF16, or a
GPU) and the replay runs in fp32 (a CPU without native bf16, where emulated bf16 would take minutes
a step): rounding alone moves the meshes by a few percent (three two-step chair sessions, bundled
weights: IoU 0.978-0.988, mean 0.983, ``scripts/replay_precision.py``; docs/user_study.md)."""
_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,80}$")
_SLOT_RE = re.compile(r"^\d{8}T\d{6}-\d+-[0-9a-f]{6}$")
"""The name of an autosave slot (``AutosaveStore``: its start time, process ID and a random tag). Nothing else under
the autosave folder is listed, restored or removed: ``$GA_SKETCHING_AUTOSAVE_DIR`` may name a folder that holds the
user's own files too."""


class SessionFileError(ValueError):
    """A session file that cannot be read: corrupt, incomplete, of a newer format, or not one."""


# ----------------------------------------------------------------------------------------------
# small helpers
# ----------------------------------------------------------------------------------------------


def app_version() -> str:
    try:
        from importlib.metadata import version

        return version("ga-sketching")
    except Exception:  # pragma: no cover - not installed
        return "unknown"


def utc_now() -> str:
    """ISO 8601 UTC time with milliseconds, e.g. ``2025-03-01T10:15:00.123Z``."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds").replace("+00:00", "Z")


def new_id() -> str:
    return datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ") + "-" + uuid.uuid4().hex[:6]


def _write_bytes(path: Path, data: bytes) -> None:
    """Every file this module writes goes through here (atomic; tests inject failures)."""
    atomic_write_bytes(Path(path), data)


_SHA_CACHE: dict[tuple[str, int, int, int, int], str] = {}


def file_sha256(path) -> str:
    """sha256 hex digest of a file (cached by path, size, modification time, inode and status change time: a
    file put in its place with the same size and modification time, ``cp -p`` or a rename over it, is hashed
    again)."""
    p = Path(path).resolve()
    st = p.stat()
    key = (str(p), st.st_size, st.st_mtime_ns, st.st_ino, st.st_ctime_ns)
    if key not in _SHA_CACHE:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _SHA_CACHE[key] = h.hexdigest()
    return _SHA_CACHE[key]


def weights_identity(path=None, kind: str | None = None) -> dict:
    """The identity of a model's weights: a bundle file's name, sha256 and path, or
    ``{"kind": "demo"}`` / ``{"kind": "random"}`` for development models (``kind``)."""
    if path is None:
        return {"kind": kind or "demo", "file": None, "sha256": None}
    p = Path(path)
    return {"kind": "bundle", "file": p.name, "sha256": file_sha256(p), "path": str(p.resolve())}


def describe_weights(ident: dict | None) -> str:
    if not ident:
        return "unknown weights"
    if ident.get("kind") != "bundle":
        return f"{ident.get('kind', 'unknown')} weights (development model)"
    return f"{ident.get('file')} (sha256 {str(ident.get('sha256'))[:12]}\u2026)"


RULE_KEYS = ("margin", "final_margin", "base_resolution", "band", "band_gap")
"""The engine settings of the extraction rule (``extract.Rule``)."""


def engine_settings(session) -> dict:
    """The ``Session`` settings that shape its meshes (recorded so a replay uses the same)."""
    return {
        "resolution": int(session.resolution),
        "history": int(session.history),
        **session.rule.settings(),
        "bf16": bool(session.bf16),
        "grid": int(session.grid),
        "clip_to_sphere": bool(getattr(session, "clip_to_sphere", True)),
        "later_depth": str(getattr(session, "later_depth", "reference")),
        "mirror": getattr(session, "mirror", None),
    }


def encode_png(img: np.ndarray) -> bytes:
    """A (H, W) image as an 8-bit grey PNG: bool -> 0/255, float in [0, 1] -> round(255 x)."""
    import cv2

    a = np.asarray(img)
    if a.dtype == bool:
        a = a.astype(np.uint8) * 255
    elif a.dtype != np.uint8:
        a = np.round(np.clip(a.astype(np.float32), 0.0, 1.0) * 255.0).astype(np.uint8)
    ok, buf = cv2.imencode(".png", a)
    if not ok:  # pragma: no cover
        raise ValueError("could not encode a PNG")
    return buf.tobytes()


def decode_png(data: bytes, name: str = "image", background: float = 0.0) -> np.ndarray:
    """An 8-bit grey image from PNG bytes, or a ``SessionFileError`` naming ``name``. A PNG edited
    elsewhere may be colour, 16-bit or have transparency (``images.flatten``): its transparency is
    composited over ``background``, the stored images' own: black (0) for sketches, masks and canvas
    bases (white ink on black), white (255) for reference photos (as Load reference photo reads them)."""
    from .images import MAX_PIXELS, TooLarge, decode, grey8

    if not data.startswith(b"\x89PNG\r\n\x1a\n"):
        raise SessionFileError(f"{name} is not a PNG image")
    try:
        img = decode(data)
    except TooLarge as e:
        raise SessionFileError(f"{name} is too large to decode (its header claims over {MAX_PIXELS:,} pixels) "
                               "or is damaged") from e
    if img is None:
        raise SessionFileError(f"{name} is a corrupt PNG image")
    return grey8(img, background)


def _up_axes() -> tuple[str, ...]:
    from .shapes.importer import UP_AXES

    return UP_AXES


def _file_fields(source: str | None, up: str | None) -> dict:
    """The optional fields of a step that read a file: ``source`` (its name) and ``up`` (the up axis it
    was read with, one of ``shapes.importer.UP_AXES``), each only when given."""
    out = {} if source is None else {"source": str(source)}
    if up is not None:
        if up not in _up_axes():
            raise ValueError(f"unknown up axis {up!r}: use one of {', '.join(_up_axes())}")
        out["up"] = up
    return out


def _mesh_bytes(mesh) -> bytes | None:
    if mesh is None or not len(mesh.faces):
        return None
    data = mesh.export(file_type="ply")
    return data.encode() if isinstance(data, str) else bytes(data)


def _read_mesh(data: bytes, file_type: str):
    import trimesh

    return trimesh.load(io.BytesIO(data), file_type=file_type, process=False, force="mesh")


def _json_bytes(doc: dict) -> bytes:
    return json.dumps(doc, indent=1, allow_nan=False).encode()


def _safe_rel(rel: str) -> bool:
    p = Path(rel)
    return bool(rel) and not p.is_absolute() and ".." not in p.parts and "\\" not in rel


def _finite(x) -> bool:
    """A JSON number (not a bool) that is finite as a float (a huge integer is not)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x)
    except OverflowError:  # an integer too large for a float
        return False


def _finite_pair(v) -> bool:
    return isinstance(v, (list, tuple)) and len(v) == 2 and all(_finite(x) for x in v)


# ----------------------------------------------------------------------------------------------
# the recorder
# ----------------------------------------------------------------------------------------------


class Recorder:
    """Records the steps of one modeling session (and runs them on a ``Session``).

    Use its step methods instead of the session's (``rec.generate(session, sketch, view)``): they
    run the step, and on success record its inputs and result; a step that raises is not
    recorded. ``strokes`` (a JSON-able dict: ``{"ink": [...], "mask": [...], "base_kind": ...}``
    with strokes ``{"tool", "width", "points"}``) and ``base`` (the canvas's raster base) describe
    the canvas the sketch came from. Not thread-safe: use it from the thread that owns the session.
    """

    def __init__(self, category: str, weights: dict | None = None, engine: dict | None = None, *,
                 recording_id: str | None = None, created: str | None = None):
        self.id = recording_id or new_id()
        self.category = category
        self.start_category = category
        self.weights: dict[str, dict] = {category: dict(weights or {"kind": "demo"})}
        self.engine = dict(engine or {})
        self.created = created or utc_now()
        self.modified = self.created
        self._t0 = time.time()
        self._steps: list[dict] = []
        self._files: dict[str, bytes] = {}
        self._by_hash: dict[str, str] = {}
        self._events: list[dict] = []
        self._events_lock = threading.Lock()  # events come from the GUI thread, steps from the worker

    # -- state ----------------------------------------------------------------------------------

    @property
    def steps(self) -> list[dict]:
        """The recorded steps (copies)."""
        return [dict(s) for s in self._steps]

    def __len__(self) -> int:
        return len(self._steps)

    @property
    def events(self) -> list[dict]:
        """The interaction log (copies): what the user did on the canvas between the steps."""
        with self._events_lock:
            return [dict(e) for e in self._events]

    def log(self, kind: str, **data) -> None:
        """Add ``{"t": seconds since created, "kind": kind, **data}`` to the interaction log (JSON
        values only; at most ``MAX_EVENTS``, then the oldest go). Safe from any thread."""
        if not isinstance(kind, str) or not kind:
            raise ValueError("an event needs a kind")
        e = {"t": round(time.time() - self._t0, 3), "kind": kind, **data}
        json.dumps(e)  # JSON values only: fails here, not when saving
        with self._events_lock:
            if kind in MERGED_EVENTS and self._events and self._events[-1]["kind"] == kind:
                self._events[-1] = e  # a drag's views are one event: where it ended
                return
            self._events.append(e)
            if len(self._events) > MAX_EVENTS:
                del self._events[: len(self._events) - MAX_EVENTS]

    def __bool__(self) -> bool:  # a recorder without steps is still a recorder
        return True

    def _add_file(self, rel: str, data: bytes) -> str:
        """Store ``data`` as ``rel`` unless the same bytes are stored already (then that name)."""
        h = hashlib.sha1(data).hexdigest()
        if h in self._by_hash:
            return self._by_hash[h]
        self._files[rel] = data
        self._by_hash[h] = rel
        return rel

    # -- recording ------------------------------------------------------------------------------

    def record(self, kind: str, *, result=None, session=None, view=None, sketch=None, mask=None,
               base=None, strokes=None, started: float | None = None, seconds: float | None = None,
               **extra) -> dict:
        """Append one step (low level; the step methods call it). ``result`` is the
        ``StepResult`` (its mesh, scale and view count are recorded), ``session`` the session
        after the step (for the undo/redo flags)."""
        if kind not in STEP_KINDS:
            raise ValueError(f"unknown step kind {kind!r}")
        i = len(self._steps)
        started = time.time() if started is None else started
        step = {"index": i, "kind": kind, "category": self.category,
                "started": datetime.fromtimestamp(started, timezone.utc).isoformat(timespec="milliseconds")
                .replace("+00:00", "Z"),
                "t": round(started - self._t0, 3),
                "seconds": round(float(seconds if seconds is not None else getattr(result, "seconds", 0.0)), 4)}
        if view is not None:
            step["view"] = [float(view[0]), float(view[1])] if isinstance(view, (list, tuple)) else \
                [float(view.azimuth), float(view.elevation)]
        for name, img in (("sketch", sketch), ("mask", mask), ("base", base)):
            step[name] = None if img is None else self._add_file(f"steps/{i:04d}_{name}.png", encode_png(img))
        if strokes is not None:
            step["strokes"] = strokes
        if result is not None:
            step["result"] = str(result.kind)
            step["scale"] = float(result.scale)
            step["n_views"] = int(result.n_views)
            data = _mesh_bytes(result.mesh)
            step["mesh"] = None if data is None else self._add_file(f"steps/{i:04d}_mesh.ply", data)
            step["faces"] = 0 if result.mesh is None else int(len(result.mesh.faces))
            step["vertices"] = 0 if result.mesh is None else int(len(result.mesh.vertices))
        if session is not None:
            step["can_undo"] = bool(session.can_undo)
            step["can_redo"] = bool(session.can_redo)
            if hasattr(session, "bf16"):
                step["bf16"] = bool(session.bf16)  # the precision this step ran in (a replay reproduces it)
            if hasattr(session, "mirror"):
                step["mirror"] = session.mirror  # the symmetry setting after the step
        step.update(extra)
        self._steps.append(step)
        self.modified = utc_now()
        return step

    def _run(self, kind_of, fn, session, **rec):
        started = time.time()
        res = fn()
        kind = kind_of(res)
        self.record(kind, result=res, session=session, started=started, **rec)
        return res

    def generate(self, session, sketch, view, mask=None, strokes=None, base=None):
        """``session.generate`` (first sketch, refinement or masked edit), recorded."""
        from .session import check_mask, check_sketch, check_view

        s = check_sketch(sketch, allow_empty=getattr(session, "points", None) is not None)
        v = check_view(view)
        m = None if mask is None else check_mask(mask)
        return self._run(lambda r: RESULT_KIND.get(r.kind, r.kind), lambda: session.generate(s, v, m), session,
                         view=v, sketch=s, mask=m, base=base, strokes=strokes)

    def set_scale(self, session, total: float, sketch=None, view=None, strokes=None, base=None):
        """``session.set_scale`` (with an optional sketch applied in the same step), recorded."""
        from .session import check_sketch, check_view

        s = None if sketch is None else check_sketch(sketch, allow_empty=getattr(session, "points", None) is not None)
        v = None if view is None else check_view(view)
        return self._run(lambda r: "scale", lambda: session.set_scale(total, s, v), session,
                         view=v, sketch=s, base=base, strokes=strokes, target_scale=float(total))

    def set_points(self, session, points, source: str | None = None, up: str | None = None) -> list[str]:
        """``session.set_points`` (a point cloud, or None to clear it), recorded with the cloud the
        session kept (after ``pointcloud.check_points``) as ``steps/NNNN_points.npy``; ``source`` (the
        file's name) and ``up`` (the up axis it was read with) are recorded when given. Returns the
        session's notes."""
        from .pointcloud import npy_bytes

        fields = _file_fields(source, up)  # a bad up axis fails before the session changes
        started = time.time()
        notes = session.set_points(points)
        kept = session.points
        rel = None if kept is None else self._add_file(f"steps/{len(self._steps):04d}_points.npy", npy_bytes(kept))
        self.record("points", session=session, started=started, seconds=time.time() - started, points=rel,
                    n_points=0 if kept is None else int(len(kept)), **fields)
        return notes

    def set_mirror(self, session, mode):
        """``session.set_mirror`` (mirror symmetry on or off; the current shape extracted again),
        recorded as a ``mirror`` step, with its mesh when the shape changed. Returns the
        ``StepResult`` or None."""
        started = time.time()
        res = session.set_mirror(mode)
        self.record("mirror", result=res, session=session, started=started, seconds=time.time() - started,
                    **({} if res is not None else {"scale": float(session.scale), "n_views": int(session.n_views)}))
        return res

    def open_mesh(self, session, mesh, views=None, steps=None, source: str | None = None, up: str | None = None,
                  **kwargs):
        """``session.open_mesh`` (an existing mesh to edit), recorded as a ``mesh`` step with the mesh
        as ``steps/NNNN_input.ply``. The session fits the mesh as that file holds it, so a replay
        reads back exactly what it got; ``source`` (the file's name) and ``up`` (the up axis the file
        was read with, ``"y"`` or ``"z"``) are recorded for whoever reads the session.
        ``kwargs``: ``progress``, ``should_stop``."""
        from . import mesh_fit as mf

        mf.check_fit_mesh(mesh)
        fields = _file_fields(None, up)
        views = mf.check_fit_views(views)
        steps = mf.check_fit_steps(mf.FIT_STEPS if steps is None else steps)
        data = _mesh_bytes(mesh)
        stored = _read_mesh(data, "ply")
        started = time.time()
        res = session.open_mesh(stored, views, steps, **kwargs)
        rel = self._add_file(f"steps/{len(self._steps):04d}_input.ply", data)
        self.record("mesh", result=res, session=session, started=started, input=rel,
                    fit_views=[[float(v.azimuth), float(v.elevation)] for v in views], fit_steps=steps,
                    source=None if source is None else str(source), **fields)
        return res

    def undo(self, session):
        return self._run(lambda r: "undo", session.undo, session)

    def redo(self, session):
        return self._run(lambda r: "redo", session.redo, session)

    def reset(self, session) -> None:
        started = time.time()
        session.reset()
        self.record("reset", session=session, started=started, seconds=time.time() - started,
                    scale=1.0, n_views=0)

    def switch_category(self, category: str, weights: dict | None = None, engine: dict | None = None) -> None:
        """The app switched to ``category`` (a fresh session of that category: the caller makes
        it; ``engine``: its ``engine_settings``, whose ``mirror`` the switch records as the setting
        after it). A recorder without steps just starts over in the new category."""
        if not self._steps:
            self.category = self.start_category = category
            self.weights = {category: dict(weights or {"kind": "demo"})}
            if engine:
                self.engine = dict(engine)
            return
        self.category = category
        if weights:
            self.weights[category] = dict(weights)
        # the new session's mirror setting (every step records the setting after it: ``mirror_at``)
        mirror = {"mirror": engine["mirror"]} if engine and "mirror" in engine else {}
        self.record("category", seconds=0.0, scale=1.0, n_views=0,
                    weights=dict(weights or self.weights.get(category) or {"kind": "demo"}), **mirror)

    # -- documents and files --------------------------------------------------------------------

    def document(self, canvas: dict | None = None) -> dict:
        return {
            "kind": KIND,
            "format": FORMAT_VERSION,
            "app_version": app_version(),
            "id": self.id,
            "created": self.created,
            "modified": self.modified,
            "category": self.start_category,
            "final_category": self.category,
            "weights": {k: dict(v) for k, v in self.weights.items()},
            "engine": dict(self.engine),
            "steps": self.steps,
            "events": self.events,
            "canvas": canvas,
        }

    def snapshot(self, canvas: dict | None = None, canvas_images: dict | None = None) -> tuple[dict, dict]:
        """``(files {relative path: bytes}, session.json document)``. ``canvas_images`` maps the
        names ``canvas`` refers to (e.g. ``"canvas/ab12.png"``) to (256, 256) arrays (reference photos:
        (H, W) uint8, at most ``PHOTO_MAX_SIDE`` a side)."""
        files = dict(self._files)
        for rel, img in (canvas_images or {}).items():
            if not _safe_rel(rel):
                raise ValueError(f"bad file name {rel!r}")
            files[rel] = encode_png(img)
        return files, self.document(canvas)

    def save(self, path, canvas: dict | None = None, canvas_images: dict | None = None) -> Path:
        """Write the session to ``path``: a folder, or a single ``.zip`` archive when the name
        ends in ``.zip``. Atomic (see the module docstring); an existing folder is replaced only
        if it is a session folder (or empty)."""
        files, doc = self.snapshot(canvas, canvas_images)
        return write_session(path, files, doc)

    @classmethod
    def from_session(cls, sf: SessionFile) -> Recorder:
        """A recorder that continues a loaded session (its steps and files, a new id)."""
        d = sf.doc
        r = cls(d["category"], None, d.get("engine") or {}, created=d.get("created"))
        r.weights = {k: dict(v) for k, v in (d.get("weights") or {}).items()}
        r.category = d.get("final_category") or _category_at(d, len(d["steps"]))
        r._steps = [dict(s) for s in d["steps"]]
        r._events = [dict(e) for e in d.get("events") or []]
        r.modified = d.get("modified") or r.created
        for rel, data in sf.files.items():
            if rel.startswith("steps/"):
                r._files[rel] = data
                r._by_hash.setdefault(hashlib.sha1(data).hexdigest(), rel)
        try:
            r._t0 = datetime.fromisoformat(str(d.get("created")).replace("Z", "+00:00")).timestamp()
        except ValueError:
            pass
        return r


def write_session(path, files: dict[str, bytes], doc: dict) -> Path:
    """Write ``files`` plus ``session.json`` (last) to a folder or a ``.zip``, atomically. A path named
    ``session.json`` is the folder it is in, as ``load_session`` reads it (a save dialog, which goes into a
    folder typed as the name, saves over a session folder only by picking its ``session.json``)."""
    path = Path(path)
    if path.name == SESSION_JSON:
        path = path.parent
    data = _json_bytes(doc)
    if path.suffix.lower() == ".zip":
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for rel, b in sorted(files.items()):
                z.writestr(rel, b)
            z.writestr(SESSION_JSON, data)
        if not path.parent.is_dir():
            raise FileNotFoundError(f"cannot save to {path}: {missing_folder(path.parent)}")
        _write_bytes(path, buf.getvalue())
        return path
    if path.exists() and not path.is_dir():
        raise ValueError(f"cannot save the session to {path}: a file of that name exists")
    if path.is_dir() and any(path.iterdir()) and not (path / SESSION_JSON).exists():
        raise ValueError(f"will not overwrite {path}: it is a folder that is not a session (no {SESSION_JSON})")
    if not path.parent.is_dir():
        raise FileNotFoundError(f"cannot save to {path}: {missing_folder(path.parent)}")
    tag = uuid.uuid4().hex[:8]
    tmp = path.parent / f".{path.name}.tmp-{tag}"
    old = path.parent / f".{path.name}.old-{tag}"
    try:
        tmp.mkdir()
        for rel, b in files.items():
            _write_bytes(tmp / rel, b)
        _write_bytes(tmp / SESSION_JSON, data)
        if path.exists():
            os.replace(path, old)
        os.replace(tmp, path)
    except BaseException as e:
        if old.exists() and not path.exists():
            os.replace(old, path)  # put the previous session back
        shutil.rmtree(tmp, ignore_errors=True)
        if isinstance(e, OSError):  # said of the session folder, not of the temporary one beside it
            raise type(e)(f"cannot save the session to {path}: {e.strerror or e}") from e
        raise
    shutil.rmtree(old, ignore_errors=True)
    return path


# ----------------------------------------------------------------------------------------------
# loading
# ----------------------------------------------------------------------------------------------


@dataclass
class SessionFile:
    """A loaded, validated session file: the document and every file it refers to (bytes)."""

    path: Path
    doc: dict
    files: dict[str, bytes] = field(default_factory=dict)

    @property
    def steps(self) -> list[dict]:
        return self.doc["steps"]

    @property
    def canvas(self) -> dict | None:
        return self.doc.get("canvas")

    def image(self, rel: str) -> np.ndarray:
        """(256, 256) uint8 image of a referenced PNG ((H, W) for a reference photo); transparency, in one
        edited elsewhere, over black, or over white for a reference photo (``decode_png``)."""
        return decode_png(self.files[rel], rel, PHOTO_BACKGROUND if rel in canvas_photos(self.canvas) else 0.0)

    def sketch(self, rel: str) -> np.ndarray:
        """(256, 256) float32 sketch, 1 = stroke (grey level / 255: binary sketches are exact)."""
        return self.image(rel).astype(np.float32) / 255.0

    def mask(self, rel: str) -> np.ndarray:
        return self.image(rel) >= 128

    def points(self, rel: str) -> np.ndarray:
        """(N, 3) float32 point cloud of a referenced ``.npy`` file."""
        from .pointcloud import points_from_npy

        return points_from_npy(self.files[rel], rel)[0]

    def mesh(self, rel: str | None):
        """The trimesh of a referenced mesh file (an empty mesh for None)."""
        import trimesh

        if rel is None:
            return trimesh.Trimesh()
        try:
            return _read_mesh(self.files[rel], Path(rel).suffix.lstrip(".").lower())
        except Exception as e:
            raise SessionFileError(f"{self.path}: {rel} is not a readable mesh: {e}") from e

    def recorder(self) -> Recorder:
        return Recorder.from_session(self)


class _Reader:
    def __init__(self, path: Path):
        self.path = path
        self.prefix = ""
        self.zip = None
        if path.is_dir():
            return
        try:
            self.zip = zipfile.ZipFile(path)
        except (zipfile.BadZipFile, OSError) as e:
            raise SessionFileError(f"{path} is not a session folder or a .zip session archive ({e})") from e
        names = set(self.zip.namelist())
        if SESSION_JSON not in names:
            tops = [n for n in names if n.endswith("/" + SESSION_JSON) and n.count("/") == 1]
            if len(tops) != 1:
                raise SessionFileError(f"{path} is a .zip archive without a {SESSION_JSON}: not a GA-Sketching session")
            self.prefix = tops[0][: -len(SESSION_JSON)]

    def read(self, rel: str) -> bytes | None:
        if self.zip is not None:
            try:
                return self.zip.read(self.prefix + rel)
            except KeyError:
                return None
            except (zipfile.BadZipFile, OSError, EOFError, zlib.error, NotImplementedError, RuntimeError) as e:
                # zlib.error: damaged deflate data; NotImplementedError: an unknown compression; RuntimeError: encrypted
                raise SessionFileError(f"{self.path}: {rel} cannot be read from the archive ({e})") from e
        p = self.path / rel
        try:
            return p.read_bytes()
        except FileNotFoundError:
            return None
        except OSError as e:
            raise SessionFileError(f"{p} cannot be read: {e.strerror or e}") from e


def _category_at(doc: dict, index: int) -> str:
    """The category in force before step ``index``."""
    cat = doc["category"]
    for s in doc["steps"][:index]:
        if s.get("kind") == "category":
            cat = s.get("category", cat)
    return cat


def _validate(doc, where: str) -> None:
    if not isinstance(doc, dict) or doc.get("kind") != KIND:
        raise SessionFileError(f"{where} is not a GA-Sketching session (its {SESSION_JSON} has no "
                               f"\"kind\": \"{KIND}\")")
    fmt = doc.get("format")
    if not isinstance(fmt, int) or isinstance(fmt, bool) or fmt < 1:
        raise SessionFileError(f"{where} has an invalid session format {fmt!r}")
    if fmt > FORMAT_VERSION:
        raise SessionFileError(
            f"{where} was written by a newer GA-Sketching (session format {fmt}, app version "
            f"{doc.get('app_version', '?')}); this version ({app_version()}) reads session format "
            f"{FORMAT_VERSION} and older. Update the app to open it.")
    for key, typ in (("category", str), ("steps", list), ("weights", dict)):
        if not isinstance(doc.get(key), typ):
            raise SessionFileError(f"{where} is corrupt: \"{key}\" is missing or not a {typ.__name__}")
    if doc.get("engine") is not None and not isinstance(doc["engine"], dict):
        raise SessionFileError(f"{where} is corrupt: \"engine\" is not an object")
    for cat, ident in doc["weights"].items():
        if not isinstance(ident, dict):
            raise SessionFileError(f"{where} is corrupt: the weights of \"{cat}\" are not an object")
    if doc.get("canvas") is not None and not isinstance(doc["canvas"], dict):
        raise SessionFileError(f"{where} is corrupt: \"canvas\" is not an object")
    events = doc.get("events")
    if events is not None and not (isinstance(events, list) and all(
            isinstance(e, dict) and isinstance(e.get("kind"), str) and isinstance(e.get("t"), (int, float))
            for e in events)):
        raise SessionFileError(f"{where} is corrupt: \"events\" is not a list of {{\"t\", \"kind\", ...}} objects")
    for i, s in enumerate(doc["steps"]):
        what = f"{where} is corrupt: step {i}"
        if not isinstance(s, dict) or s.get("kind") not in STEP_KINDS:
            raise SessionFileError(f"{what} has no valid kind (one of {', '.join(STEP_KINDS)})")
        k = s["kind"]
        n = s.get("index")  # names the step's files in a replay's output; duplicates are tolerated
        if isinstance(n, bool) or not isinstance(n, int) or not 0 <= n < len(doc["steps"]):
            raise SessionFileError(f"{what} has no valid index (an integer from 0 to {len(doc['steps']) - 1}): "
                                   f"{n!r}")
        if k in SKETCH_KINDS:
            if not _finite_pair(s.get("view")) or not isinstance(s.get("sketch"), str):
                raise SessionFileError(f"{what} ({k}) needs a view [az, el] and a sketch image")
            if k == "edit" and not isinstance(s.get("mask"), str):
                raise SessionFileError(f"{what} (edit) needs a mask image")
        if k == "scale":
            t = s.get("target_scale")
            if not _finite(t):
                raise SessionFileError(f"{what} (scale) needs a target_scale")
            if s.get("sketch") is not None and not _finite_pair(s.get("view")):
                raise SessionFileError(f"{what} (scale) has a sketch but no view")
        if k == "category" and not isinstance(s.get("category"), str):
            raise SessionFileError(f"{what} (category) needs a category")
        if k == "points" and s.get("points") is not None and not str(s.get("points")).lower().endswith(".npy"):
            raise SessionFileError(f"{what} (points) needs a .npy point cloud file or null")
        if k == "mesh":
            fv, fs = s.get("fit_views"), s.get("fit_steps")
            if (not isinstance(s.get("input"), str) or not s["input"].lower().endswith(".ply")
                    or not isinstance(fv, list) or not fv or not all(_finite_pair(v) for v in fv)
                    or not isinstance(fs, int) or isinstance(fs, bool) or fs < 0):
                raise SessionFileError(f"{what} (mesh) needs an input .ply mesh, fit_views [[az, el], ...] and "
                                       "fit_steps")
        if k in ("mesh", "points") and "up" in s and s["up"] not in _up_axes():
            raise SessionFileError(f"{what} ({k}) has an unknown up axis {s['up']!r} (known: {', '.join(_up_axes())})")
        if "mirror" in s and s["mirror"] is not None and s["mirror"] not in _mirrors():
            raise SessionFileError(f"{what} has an unknown mirror setting {s['mirror']!r} (known: "
                                   f"{', '.join(_mirrors())} or null)")
        for name in FILE_FIELDS:
            rel = s.get(name)
            if rel is not None and (not isinstance(rel, str) or not _safe_rel(rel)):
                raise SessionFileError(f"{what} refers to a bad file name {rel!r}")


def _mirrors() -> tuple:
    from .extract import MIRRORS

    return MIRRORS


def _referenced(doc: dict) -> list[tuple[str, str]]:
    """(relative path, what) of every file the document refers to."""
    out = []
    for s in doc["steps"]:
        for name in FILE_FIELDS:
            if s.get(name):
                out.append((s[name], f"step {s.get('index', '?')}'s {name}"))
    photos = set(canvas_photos(doc.get("canvas")))
    for rel in canvas_files(doc.get("canvas")):
        out.append((rel, PHOTO_WHAT if rel in photos else "a canvas image"))
    return out


PHOTO_WHAT = "a reference photo"
PHOTO_BACKGROUND = 255.0
"""The level a reference photo's transparency is read over (white, as ``app.underlay`` loads one)."""


def canvas_photos(canvas) -> list[str]:
    """The reference photos a canvas document refers to (``image`` of each of ``underlays``)."""
    if not isinstance(canvas, dict) or not isinstance(canvas.get("underlays"), list):
        return []
    return [u["image"] for u in canvas["underlays"] if isinstance(u, dict) and isinstance(u.get("image"), str)]


def canvas_files(canvas) -> list[str]:
    """The image files a canvas document refers to (``"canvas/..."`` strings in ``bases``, and its
    reference photos)."""
    if not isinstance(canvas, dict):
        return []
    bases = canvas.get("bases")
    bases = bases if isinstance(bases, list) else []
    return [b for b in bases if isinstance(b, str)] + canvas_photos(canvas)


def _no_constant(name: str):
    raise ValueError(f"{name} is not a number a session file holds")


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise ValueError(f"{text} is out of range")
    return x


def _png_size(data: bytes) -> tuple[int, int] | None:
    """(width, height) from a PNG's IHDR chunk, or None when it has none where it should."""
    if len(data) < 24 or data[12:16] != b"IHDR":
        return None
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


def _check_image_size(p: Path, rel: str, what: str, w: int, h: int) -> None:
    if what == PHOTO_WHAT:
        if max(w, h) > PHOTO_MAX_SIDE:
            raise SessionFileError(f"{p}: {rel} ({what}) is {w}x{h}, larger than {PHOTO_MAX_SIDE} px a side")
    elif (h, w) != (IMAGE_SIZE, IMAGE_SIZE):
        raise SessionFileError(f"{p}: {rel} ({what}) is {w}x{h}, expected {IMAGE_SIZE}x{IMAGE_SIZE}")


def load_session(path, damaged: list | None = None) -> SessionFile:
    """Read and validate a session folder, ``session.json`` or ``.zip``: the document and every
    file it refers to (PNG sizes checked). Raises ``SessionFileError`` with a clear message.

    ``damaged``: a list to collect the referenced files that are unreadable (a truncated or garbage PNG,
    an image of the wrong size, a damaged point cloud) instead of raising, as ``(relative path, what,
    message)``; such a file's bytes stay in ``files`` as they are (so that saving the session again writes
    them back unchanged), and ``SessionFile.image`` of it raises. A missing file and a damaged
    ``session.json`` still raise."""
    p = Path(path)
    if p.is_file() and p.name == SESSION_JSON:
        p = p.parent
    if not p.exists():
        left = sorted(p.parent.glob(f".{p.name}.old-*")) if p.parent.is_dir() else []
        if left:  # write_session was stopped between moving the old session aside and the new one in
            raise SessionFileError(f"{p} does not exist: a save of it was cut off, and the session saved before "
                                   f"is in {left[-1]} (rename it to {p.name} to open it)")
        raise SessionFileError(f"{p} does not exist")
    reader = _Reader(p)
    raw = reader.read(SESSION_JSON)
    if raw is None:
        raise SessionFileError(f"{p} has no {SESSION_JSON}: not a GA-Sketching session")
    try:  # the writer never writes NaN or Infinity (allow_nan=False): they are damage, as is 1e999
        doc = json.loads(raw.decode("utf-8"), parse_constant=_no_constant, parse_float=_finite_float)
    except (ValueError, RecursionError) as e:  # JSONDecodeError, UnicodeDecodeError, Python's int-digits limit
        raise SessionFileError(f"{p}: {SESSION_JSON} is corrupt (not valid JSON: {e})") from e
    _validate(doc, str(p))
    files: dict[str, bytes] = {}
    for rel, what in _referenced(doc):
        if not _safe_rel(rel):
            raise SessionFileError(f"{p} is corrupt: {what} has a bad file name {rel!r}")
        if rel in files or (damaged is not None and any(d[0] == rel for d in damaged)):
            continue
        if not rel.lower().endswith((".png", ".npy", ".ply", ".obj")):
            raise SessionFileError(f"{p}: {rel} ({what}) is neither a PNG, a PLY/OBJ mesh nor an NPY point cloud")
        data = reader.read(rel)
        if data is None:
            raise SessionFileError(f"{p} is incomplete: {rel} ({what}) is missing")
        try:
            _check_file(p, rel, what, data)
        except SessionFileError as e:
            if damaged is None:
                raise
            damaged.append((rel, what, str(e)))
        files[rel] = data
    return SessionFile(p, doc, files)


def _check_file(p: Path, rel: str, what: str, data: bytes) -> None:
    """Raise ``SessionFileError`` when ``data`` is not a usable ``rel`` of session ``p``."""
    if rel.lower().endswith(".png"):
        size = _png_size(data)
        if data.startswith(b"\x89PNG\r\n\x1a\n") and size is not None:
            _check_image_size(p, rel, what, *size)  # from the header: a huge image is not decoded
        img = decode_png(data, f"{p}: {rel} ({what})", PHOTO_BACKGROUND if what == PHOTO_WHAT else 0.0)
        _check_image_size(p, rel, what, img.shape[1], img.shape[0])
    elif rel.lower().endswith(".npy"):
        from .pointcloud import PointCloudError, points_from_npy

        try:
            points_from_npy(data, f"{p}: {rel} ({what})")
        except PointCloudError as e:
            raise SessionFileError(str(e)) from e
        except MemoryError as e:  # a damaged header claiming a huge array
            raise SessionFileError(f"{p}: {rel} ({what}) is corrupt: its header claims an array too large "
                                   f"to read ({e})") from e


# ----------------------------------------------------------------------------------------------
# replaying
# ----------------------------------------------------------------------------------------------


def resume_start(doc: dict) -> int:
    """Index of the first step a resume must replay: the state after a ``reset`` or a
    ``category`` switch does not depend on the steps before it (the history is emptied)."""
    start = 0
    for i, s in enumerate(doc["steps"]):
        if s["kind"] in ("reset", "category"):
            start = i + 1
    return start


def run_step(session, step: dict, sf: SessionFile):
    """Run one recorded shape step on ``session`` (not ``category``); returns the
    ``StepResult`` (None for ``reset``). Raises ``SessionFileError`` when the engine's answer
    has another kind than the recorded one (the state diverged)."""
    from .cameras import View

    k = step["kind"]
    view = View(*map(float, step["view"])) if step.get("view") is not None else None
    if k in SKETCH_KINDS:
        mask = sf.mask(step["mask"]) if step.get("mask") else None
        res = session.generate(sf.sketch(step["sketch"]), view, mask)
    elif k == "scale":
        sk = sf.sketch(step["sketch"]) if step.get("sketch") else None
        res = session.set_scale(float(step["target_scale"]), sk, view if sk is not None else None)
    elif k == "mesh":
        res = session.open_mesh(sf.mesh(step["input"]), [View(*map(float, v)) for v in step["fit_views"]],
                                int(step["fit_steps"]))
    elif k == "undo":
        res = session.undo()
    elif k == "redo":
        res = session.redo()
    elif k == "reset":
        session.reset()
        return None
    elif k == "points":
        session.set_points(sf.points(step["points"]) if step.get("points") else None)
        return None
    elif k == "mirror":
        res = session.set_mirror(step.get("mirror"))
        if res is None:
            if step.get("result") is not None:
                raise SessionFileError(f"step {step.get('index')} (mirror) changed no shape in the replay, but did "
                                       "when recorded: the replay diverged from the recording")
            return None
    else:
        raise ValueError(f"run_step does not run {k!r} steps")
    want = step.get("result")
    if want is not None and res.kind != want:
        raise SessionFileError(f"step {step.get('index')} ({k}) replayed as {res.kind!r}, recorded as "
                               f"{want!r}: the replay diverged from the recording")
    return res


def recorded_bf16(sf: SessionFile, step: dict) -> bool:
    """Whether ``step`` ran under bf16 autocast when it was recorded (its own ``bf16``, or for a
    file from before steps recorded it, the session's ``engine.bf16``); False for a ``category``
    switch, which runs no network."""
    if step["kind"] == "category":
        return False
    if "bf16" in step:
        return bool(step["bf16"])
    return bool((sf.doc.get("engine") or {}).get("bf16", False))


def _precision(session) -> bool | None:
    """``session.bf16`` where the session can change it per step (``use_bf16``), else None."""
    return bool(session.bf16) if hasattr(session, "use_bf16") else None


def mirror_at(sf: SessionFile, index: int):
    """The ``Session.mirror`` setting in effect before step ``index``: that of the last earlier step
    that recorded one, else ``engine.mirror`` (None, off, for files from before the setting)."""
    for st in reversed(sf.steps[:index]):
        if "mirror" in st:
            return st["mirror"]
    return (sf.doc.get("engine") or {}).get("mirror")


def _set_mirror_setting(session, mode) -> None:
    if hasattr(session, "mirror"):
        session.mirror = mode


def replay_steps(sf: SessionFile, session_for: Callable[[str], object], start: int = 0,
                 on_step: Callable | None = None):
    """Replay ``sf``'s steps from ``start`` into sessions from ``session_for(category)`` (which
    must return an empty session of that category: a fresh one, or one just reset). Returns
    ``(session, last StepResult or None)``. ``on_step(step, result, session)`` after each step
    (``session.bf16`` then says the precision the step ran in). Each step runs in the precision it
    was recorded in where the session can (``Session.use_bf16``: fp32 where it has no native
    bf16); afterwards the returned session runs in its own default precision again. Every session
    starts with the mirror setting the recording had at that point (``mirror_at``), and each sketch
    and scale step runs with its own recorded one."""
    steps = sf.steps
    cat = _category_at(sf.doc, start)
    try:
        session = session_for(cat)
    except SessionFileError:
        raise
    except Exception as e:  # e.g. the recorded engine settings or category cannot be used
        raise SessionFileError(f"{sf.path}: replaying failed: cannot start the {cat} session: {e}") from e
    _set_mirror_setting(session, mirror_at(sf, start))
    default = _precision(session)
    last = None
    try:
        for i, step in enumerate(steps[start:], start):
            try:
                if step["kind"] == "category":
                    session = session_for(step["category"])
                    _set_mirror_setting(session, mirror_at(sf, i + 1))  # the switch's own, if it recorded one
                    default = _precision(session)
                    res = None
                else:
                    if default is not None:
                        session.use_bf16(recorded_bf16(sf, step))
                    if "mirror" in step and step["kind"] in SKETCH_KINDS + ("scale", "mesh"):
                        _set_mirror_setting(session, step["mirror"])  # the setting the step ran with
                    res = run_step(session, step, sf)
            except SessionFileError:
                raise
            except Exception as e:
                raise SessionFileError(f"{sf.path}: replaying step {step.get('index')} ({step['kind']}) failed: "
                                       f"{e}") from e
            last = res
            if on_step is not None:
                on_step(step, res, session)
    finally:
        if default is not None:
            session.use_bf16(default)
    return session, last


def mesh_iou(a, b, n: int = 100_000, seed: int = 0) -> float:
    """Occupancy IoU of two (watertight) meshes on ``n`` uniform points in the unit cube
    (``model.data.occupancy.inside``); two empty meshes agree (1.0), one empty mesh scores 0."""
    from .data.occupancy import inside, iou, uniform_points

    ea = a is None or not len(a.faces)
    eb = b is None or not len(b.faces)
    if ea or eb:
        return 1.0 if ea and eb else 0.0
    pts = uniform_points(n, np.random.default_rng(seed))
    return iou(inside(a, pts), inside(b, pts))


class WeightsMismatch(ValueError):
    """The weights at hand are not those a session was recorded with."""


def resolve_weights(ident: dict | None, category: str, override=None) -> tuple[Path, str]:
    """The weights bundle to replay a ``category`` segment with, and a note for the user.

    With ``override`` (``--weights``): that file, noting whether it matches the recording.
    Otherwise the recorded bundle, found at its recorded path or as the bundled weights of the
    category, and only if its sha256 matches; else ``WeightsMismatch`` saying so."""
    from . import weights as W

    ident = ident or {}
    if override is not None:
        p = Path(override)
        if not p.exists():
            raise FileNotFoundError(f"weights file {p} does not exist")
        sha = file_sha256(p)
        if ident.get("sha256") == sha:
            return p, f"{category}: replaying with {p.name}, the recorded weights (sha256 matches)"
        return p, (f"{category}: replaying with {p.name} (sha256 {sha[:12]}\u2026) instead of the recorded "
                   f"{describe_weights(ident)}: the meshes may differ from the recorded ones")
    if ident.get("kind") != "bundle" or not ident.get("sha256"):
        raise WeightsMismatch(
            f"the {category} steps were recorded with {describe_weights(ident)}, which cannot be re-created; "
            "pass --weights PATH to replay them with a weights bundle (the meshes will differ)")
    candidates = []
    if isinstance(ident.get("path"), str) and ident["path"]:
        candidates.append(Path(ident["path"]))
    try:
        candidates.append(W.weights_path(category))
    except W.WeightsError:
        pass
    seen = []
    for c in candidates:
        if c.is_file():
            sha = file_sha256(c)
            if sha == ident["sha256"]:
                return c, f"{category}: replaying with {c} (sha256 matches the recording)"
            seen.append(f"{c} has sha256 {sha[:12]}\u2026")
    found = "; ".join(seen) if seen else "no such file exists here"
    raise WeightsMismatch(
        f"the {category} steps were recorded with {describe_weights(ident)}, but {found}. "
        "Pass --weights PATH to replay with other weights (the meshes may then differ).")


_REPLAY_FILE = re.compile(r"^\d{4,}_(mesh\.ply|sketch\.png|mask\.png)$")
"""The files a replay writes under ``OUT/steps`` (an earlier replay's are removed first)."""


@dataclass
class ReplayReport:
    steps: list[dict]
    """Per step: index, kind, view, faces (replayed / recorded), iou (None without a mesh)."""
    notes: list[str]
    min_iou: float | None
    ok: bool
    """Every replayed mesh matches its recorded one (IoU >= its row's ``threshold``)."""
    seconds: float
    threshold: float = IOU_OK
    """``IOU_OK``, or ``IOU_OK_ACROSS_PRECISION`` where bf16-recorded steps replayed in fp32 (each
    row's ``threshold`` says which one judged that step)."""

    def as_dict(self) -> dict:
        return {"steps": self.steps, "notes": self.notes, "min_iou": self.min_iou, "ok": self.ok,
                "threshold": self.threshold, "seconds": round(self.seconds, 3)}


def replay(path, out=None, weights=None, model_for: Callable[[str], object] | None = None,
           n_points: int = 100_000, device=None, progress: Callable[[str], None] | None = None) -> ReplayReport:
    """Re-run every step of a session file headlessly and compare each mesh with the recorded one.

    The models come from ``model_for(category)`` (tests), or from ``weights`` (a bundle used for
    every category), or from the recorded weights (``resolve_weights``: an error when their
    sha256 differs). The sessions use the recorded engine settings. With ``out``, each step's
    mesh (``steps/0003_mesh.ply``), its input sketch (and mask) and ``replay.json`` (the report)
    are written there (an earlier replay's files there are removed first; another session's folder is
    refused). The session file is read and validated before anything is written."""
    from .extract import DEFAULT_RULE, LEGACY_RULE, Rule
    from .nets.common import bf16_available
    from .session import Session, check_later_depth
    from .weights import load_model

    t0 = time.perf_counter()
    sf = load_session(path)
    if not sf.steps:  # as the app's Play back and the storyboard say (was "0 steps ... all match", exit 0)
        raise SessionFileError(f"{sf.path} has no steps to replay (it was saved before the first shape step)")
    if out is not None:
        refuse_overwriting(out, [sf.path], "the replay")  # it would replace the recorded meshes
        if (Path(out) / SESSION_JSON).exists():  # another session's: its steps/ files have the replay's names
            raise ValueError(f"will not write the replay to {out}: it is a session folder (its recorded sketches "
                             "and meshes would be replaced); choose another place")
    eng = dict(sf.doc.get("engine") or {})
    notes: list[str] = []
    models: dict[str, object] = {}
    other_precision: list[str] = []  # categories whose bf16-recorded steps run in fp32 here

    def model(cat: str):
        if cat not in models:
            if model_for is not None:
                models[cat] = model_for(cat)
            else:
                p, note = resolve_weights(sf.doc["weights"].get(cat), cat, weights)
                notes.append(note)
                models[cat] = load_model(p, device)[0]
        return models[cat]

    # resolve every category's weights before running (a mismatch fails fast, writes nothing)
    cats = [sf.doc["category"]] + [s["category"] for s in sf.steps if s["kind"] == "category"]
    for c in dict.fromkeys(cats):
        model(c)

    def session_for(cat: str):
        kw = {k: eng[k] for k in ("resolution", "history", "bf16") if k in eng}
        # a recording made before the near-miss extraction has no "band": it was made with the legacy rule
        rule = LEGACY_RULE.settings() if "band" not in eng else DEFAULT_RULE.settings()
        rule.update({k: eng[k] for k in RULE_KEYS if k in eng})
        kw["rule"] = Rule(**rule)
        s = Session(cat, model=model(cat), device=device, **kw)
        if "clip_to_sphere" in eng:
            s.clip_to_sphere = bool(eng["clip_to_sphere"])
        s.later_depth = check_later_depth(eng.get("later_depth", "reference"))
        return s

    out = Path(out) if out is not None else None
    made: list[Path] = []  # the folders this replay makes, taken away again if it fails before writing in them
    if out is not None:
        made = [d for d in (*reversed(out.absolute().parents), out, out / "steps") if not d.exists()]
        (out / "steps").mkdir(parents=True, exist_ok=True)
        earlier = [f for f in (out / "steps").iterdir() if _REPLAY_FILE.match(f.name) and f.is_file()]
        if earlier or (out / "replay.json").is_file():  # its files would read as this replay's
            for f in earlier + [out / "replay.json"]:
                f.unlink(missing_ok=True)
            notes.append(f"replaced the earlier replay in {out}")
    rows: list[dict] = []

    def on_step(step, res, session):
        i = len(rows)  # the step's position names its output files (== its index, unless the file repeats one)
        row = {"index": step["index"], "kind": step["kind"], "view": step.get("view"), "iou": None,
               "faces": None, "recorded_faces": step.get("faces"), "threshold": IOU_OK}
        cat = session.category
        if recorded_bf16(sf, step) and not session.bf16:
            row["threshold"] = IOU_OK_ACROSS_PRECISION  # the step ran in fp32 here, in bf16 when recorded
            if cat not in other_precision:
                other_precision.append(cat)
                where = "this CPU" if session.device.type == "cpu" else str(session.device)
                why = (f"{where} has no native bf16" if not bf16_available(session.device)
                       else "these weights run in fp32")
                notes.append(f"{cat}: steps recorded under bf16 autocast are replayed in fp32 ({why}): "
                             f"rounding moves their meshes a little, so each of them is judged against IoU >= "
                             f"{IOU_OK_ACROSS_PRECISION} instead of {IOU_OK}")
        if res is not None:
            mesh = res.mesh
            row["faces"] = int(len(mesh.faces))
            row["iou"] = round(mesh_iou(mesh, sf.mesh(step.get("mesh")), n_points), 6)
            if out is not None and len(mesh.faces):
                _write_bytes(out / "steps" / f"{i:04d}_mesh.ply", _mesh_bytes(mesh))
        if out is not None:
            for name in ("sketch", "mask"):
                if step.get(name):
                    _write_bytes(out / "steps" / f"{i:04d}_{name}.png", sf.files[step[name]])
        rows.append(row)
        if progress is not None:
            progress(format_row(row))

    try:
        replay_steps(sf, session_for, 0, on_step)
    except BaseException:
        for d in reversed(made):  # the steps written before the failure stay, for a look at where it went wrong
            with contextlib.suppress(OSError):
                d.rmdir()
        raise
    ious = [r["iou"] for r in rows if r["iou"] is not None]
    mn = min(ious) if ious else None
    threshold = IOU_OK_ACROSS_PRECISION if other_precision else IOU_OK
    ok = all(r["iou"] is None or r["iou"] >= r["threshold"] for r in rows)
    rep = ReplayReport(rows, notes, mn, ok, time.perf_counter() - t0, threshold)
    if out is not None:
        _write_bytes(out / "replay.json", _json_bytes(dict(rep.as_dict(), session=str(sf.path))))
    return rep


def format_row(row: dict) -> str:
    v = row.get("view")
    view = f"az {v[0]:g} el {v[1]:g}" if v else "-"
    iou = "-" if row.get("iou") is None else f"{row['iou']:.4f}"
    faces = "-" if row.get("faces") is None else f"{row['faces']} (recorded {row.get('recorded_faces')})"
    return f"step {row['index']:4d}  {row['kind']:8s}  {view:16s}  faces {faces:24s}  IoU {iou}"


# ----------------------------------------------------------------------------------------------
# autosave
# ----------------------------------------------------------------------------------------------


def pid_alive(pid: int) -> bool:
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):  # OverflowError: no pid is that large
        return False
    except PermissionError:
        return True
    except OSError:  # pragma: no cover
        return False
    return True


def process_started(pid: int) -> float | None:
    """When process ``pid`` started, in seconds since the epoch, where the system says (Linux's /proc), else None."""
    try:
        fields = Path(f"/proc/{int(pid)}/stat").read_text().rsplit(")", 1)[1].split()
        ticks = int(fields[19])  # field 22, starttime (clock ticks after boot); the fields after the name start at 3
        btime = next(int(line.split()[1]) for line in Path("/proc/stat").read_text().splitlines()
                     if line.startswith("btime "))
        return btime + ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError, StopIteration, OverflowError):
        return None


def lock_alive(lock: dict) -> bool:
    """Whether the process that wrote ``lock`` (an autosave's ``{"pid", "started"}``) still runs: its process ID
    is alive, and, where the system says when that process started, it started before the lock was written. (After
    a reboot, a power cut say, another process may have the crashed app's ID: by the ID alone its autosave was
    never offered, nor found by File > Recover autosave.)"""
    pid = _pid(lock)
    if not pid_alive(pid):
        return False
    try:
        written = datetime.fromisoformat(str(lock.get("started")).replace("Z", "+00:00")).timestamp()
    except (ValueError, OverflowError, OSError):
        return True
    began = process_started(pid)
    # a minute's slack: boot time is in whole seconds, and a clock set forward meanwhile must not make a running
    # instance's lock look stale (the crashed app ran, and the machine restarted, between the lock and the new ID)
    return began is None or began <= written + 60.0


def _pid(lock: dict) -> int:
    try:
        return int(lock.get("pid", -1))
    except (TypeError, ValueError, OverflowError):  # OverflowError: Infinity
        return -1


@dataclass
class Crashed:
    """An autosave slot whose app instance ended without a clean exit."""

    slot: Path
    pid: int
    started: str
    session: Path
    """The newest loadable recording in the slot."""
    steps: int
    modified: str
    category: str = ""
    """The category the autosave ended in."""
    mtime: float = 0.0
    """When its ``session.json`` was written (seconds since the epoch)."""


class AutosaveStore:
    """The autosave of one app instance, under ``root`` (see the module docstring)::

        ROOT/<slot>/lock.json          {"pid", "host", "started"}: the crash marker, written by
                                       ``acquire`` at start and removed by ``release`` on clean exit
        ROOT/<slot>/<recording id>/    a complete session folder, updated after every step

    ``crashed()`` lists other slots whose lock names a process of this host that is gone."""

    LOCK = "lock.json"

    def __init__(self, root, keep: int = 5):
        self.root = Path(root)
        self.keep = keep
        self.slot = self.root / f"{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}-{uuid.uuid4().hex[:6]}"
        self.host = socket.gethostname()
        self._acquired = False  # between acquire and release: the lock is kept there

    # -- the lock -------------------------------------------------------------------------------

    def acquire(self) -> Path:
        self._acquired = True
        self.slot.mkdir(parents=True, exist_ok=True)
        _write_bytes(self.slot / self.LOCK, _json_bytes({"pid": os.getpid(), "host": self.host,
                                                         "started": utc_now()}))
        return self.slot

    def release(self) -> None:
        """A clean exit: remove the lock (the autosave stays, for File > Recover); an empty slot
        goes altogether."""
        self._acquired = False
        try:
            (self.slot / self.LOCK).unlink()
        except FileNotFoundError:
            pass
        if self.slot.is_dir() and not any(p.is_dir() for p in self.slot.iterdir()):
            shutil.rmtree(self.slot, ignore_errors=True)

    # -- saving ---------------------------------------------------------------------------------

    def save(self, recorder: Recorder, canvas: dict | None = None, canvas_images: dict | None = None) -> Path:
        """Autosave ``recorder`` into ``SLOT/<recording id>/``: new files first (each atomic;
        step and canvas files never change once written), then ``session.json`` by an atomic
        rename -- the commit point. Then other recordings of this slot and canvas files the new
        document does not use are removed."""
        d = self.slot / recorder.id
        if self._acquired and not (self.slot / self.LOCK).exists():
            # the slot was removed while the app ran (the autosave folder cleared by hand): without its lock this
            # instance's autosave read as a closed run's, which another one would list, restore and then delete
            self.acquire()
        files, doc = recorder.snapshot(canvas, canvas_images)
        for rel, data in files.items():
            p = d / rel
            if not p.exists():
                _write_bytes(p, data)
        _write_bytes(d / SESSION_JSON, _json_bytes(doc))
        keep = set(canvas_files(canvas))
        cdir = d / "canvas"
        if cdir.is_dir():
            for f in cdir.iterdir():
                if f"canvas/{f.name}" not in keep:
                    f.unlink(missing_ok=True)
        for other in self.slot.iterdir():
            if other.is_dir() and other.name != recorder.id:
                shutil.rmtree(other, ignore_errors=True)
        return d

    # -- finding autosaves ----------------------------------------------------------------------

    @staticmethod
    def latest(slot: Path) -> Path | None:
        """The newest recording folder in ``slot`` whose ``session.json`` parses as a session."""
        best, best_t = None, -1.0
        if not Path(slot).is_dir():
            return None
        for d in Path(slot).iterdir():
            j = d / SESSION_JSON
            if d.is_dir() and j.is_file():
                try:
                    doc = json.loads(j.read_text())
                    if not isinstance(doc, dict) or doc.get("kind") != KIND:
                        continue
                except (OSError, ValueError):
                    continue
                t = j.stat().st_mtime
                if t > best_t:
                    best, best_t = d, t
        return best

    def _slots(self) -> list[Path]:
        if not self.root.is_dir():
            return []
        return [p for p in self.root.iterdir() if p.is_dir() and p != self.slot and _SLOT_RE.match(p.name)]

    def _lock(self, slot: Path) -> dict | None:
        torn = {"pid": -1, "host": self.host, "started": "?"}  # a torn lock: its writer is gone
        try:
            lock = json.loads((slot / self.LOCK).read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError):
            return torn
        return lock if isinstance(lock, dict) else torn

    def crashed(self) -> list[Crashed]:
        """Other slots whose instance died (lock of a dead process on this host) and that hold a
        loadable autosave, newest first."""
        out = []
        for slot in self._slots():
            lock = self._lock(slot)
            if lock is None or lock.get("host", self.host) != self.host:
                continue
            if lock_alive(lock):
                continue
            entry = self._entry(slot, lock)
            if entry is not None:
                out.append(entry)
        return self._newest_first(out)

    def _entry(self, slot: Path, lock: dict | None) -> Crashed | None:
        """``slot``'s newest loadable autosave as a ``Crashed`` (None when it has none)."""
        rec = self.latest(slot)
        if rec is None:
            return None
        try:
            doc = json.loads((rec / SESSION_JSON).read_text())
            t = (rec / SESSION_JSON).stat().st_mtime
        except (OSError, ValueError):
            return None
        steps = doc.get("steps") if isinstance(doc, dict) else None
        cat = doc.get("final_category") or doc.get("category") if isinstance(doc, dict) else None
        return Crashed(slot, _pid(lock or {}), str((lock or {}).get("started", "?")), rec,
                        len(steps) if isinstance(steps, list) else 0, str(doc.get("modified", "?")),
                        cat if isinstance(cat, str) else "", t)

    @staticmethod
    def _newest_first(entries: list[Crashed]) -> list[Crashed]:
        return sorted(entries, key=lambda c: c.mtime, reverse=True)

    def recoverable(self) -> list[Crashed]:
        """The autosaves of other instances that are not running (crashed or closed), newest first."""
        out = []
        for slot in self._slots():
            lock = self._lock(slot)
            if lock is not None and lock.get("host", self.host) == self.host and lock_alive(lock):
                continue
            entry = self._entry(slot, lock)
            if entry is not None:
                out.append(entry)
        return self._newest_first(out)

    def previous(self) -> Path | None:
        """The newest autosave of another instance that is not running (crashed or closed)."""
        found = self.recoverable()
        return found[0].session if found else None

    def slot_of(self, path) -> Path | None:
        """The slot of this store's root that ``path`` (a session in it, opened by hand) lies in, or None."""
        try:
            rel = Path(path).resolve().relative_to(self.root.resolve())
        except (ValueError, OSError):
            return None
        return self.root / rel.parts[0] if rel.parts and _SLOT_RE.match(rel.parts[0]) else None

    def running(self, slot: Path) -> bool:
        """Whether ``slot`` is this instance's or that of an instance running on this host."""
        if Path(slot).resolve() == self.slot.resolve():
            return True
        lock = self._lock(Path(slot))
        return lock is not None and lock.get("host", self.host) == self.host and lock_alive(lock)

    def forget(self, slot: Path) -> None:
        """Stop offering ``slot`` as a crash to restore (its lock goes; the data stays)."""
        (Path(slot) / self.LOCK).unlink(missing_ok=True)

    def discard(self, slot: Path) -> None:
        shutil.rmtree(slot, ignore_errors=True)

    def prune(self) -> None:
        """Keep the ``keep`` newest unlocked slots; remove older ones and empty ones."""
        unlocked = []
        for slot in self._slots():
            if self._lock(slot) is not None:
                continue
            rec = self.latest(slot)
            if rec is None:
                shutil.rmtree(slot, ignore_errors=True)
            else:
                unlocked.append(((rec / SESSION_JSON).stat().st_mtime, slot))
        for _, slot in sorted(unlocked, reverse=True)[self.keep:]:
            shutil.rmtree(slot, ignore_errors=True)
