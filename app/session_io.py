"""The canvas part of a session file, and where the app autosaves.

``canvas_snapshot(key, history, drafts)`` turns the canvas state -- the current view's
``SketchHistory`` and every kept draft -- into a JSON-able document plus the raster bases it uses
(``{"canvas/<hash>.png": (256, 256) array}``, written as PNGs by ``model.recording``), and
``canvas_restore`` turns them back into the same objects. Strokes are stored once each, in a
table, and every state of a history refers to them by index, so the undo stacks come back exact::

    {"format": 1, "view": [30, 15],
     "strokes": [{"tool": "pen", "width": 0.0117, "points": [[0.31, 0.42], ...]}, ...],
     "bases": ["canvas/5be1c0d2a9f3e817.png", ...],
     "current": {"states": [{"ink": [0, 1], "mask": [], "base": null, "base_kind": ""}, ...],
                 "index": 2, "clean": 1, "limit": 200},
     "drafts": [{"view": [120, 15], "history": {...}}],
     "underlays": [{"view": [0, 0], "image": "canvas/photo-3f9a0c1de2b47a66.png", "name": "chair.jpg",
                    "opacity": 0.4, "center": [0.5, 0.5], "scale": 1.0}]}

``clean`` is the state the shape was last generated from; ``seen`` (optional) a second one it has seen, the canvas
before a masked edit used its mask up (``SketchHistory.seen``).

``underlays`` are the reference photos (``app.underlay``), one per view at most, and are optional
(``underlays_restore``).

``sketch_strokes`` is the per-step record of the strokes a sketch was drawn with. The autosave
folder is ``$GA_SKETCHING_AUTOSAVE_DIR`` when set, else ``autosave`` under Qt's
``AppDataLocation`` (e.g. ``~/.local/share/GA-Sketching/autosave`` on Linux).
"""

from __future__ import annotations

import hashlib
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from .sketch import Drafts, Sketch, SketchHistory, Stroke, Tool
from .underlay import Underlay

AUTOSAVE_ENV = "GA_SKETCHING_AUTOSAVE_DIR"
CANVAS_FORMAT = 1


def autosave_root() -> Path:
    env = os.environ.get(AUTOSAVE_ENV, "").strip()
    if env:
        return Path(env).expanduser()
    from PySide6 import QtCore

    base = QtCore.QStandardPaths.writableLocation(QtCore.QStandardPaths.StandardLocation.AppDataLocation)
    return Path(base or Path.home() / ".ga-sketching") / "autosave"


def stroke_json(s: Stroke) -> dict:
    return {"tool": s.tool.value, "width": float(s.width), "points": [[float(x), float(y)] for x, y in s.points]}


def stroke_from_json(d) -> Stroke:
    try:
        return Stroke(Tool(d["tool"]), tuple((float(x), float(y)) for x, y in d["points"]), float(d["width"]))
    except (KeyError, TypeError, ValueError) as e:
        raise ValueError(f"a stroke of the canvas is corrupt ({e})") from e


def sketch_strokes(sk: Sketch) -> dict:
    """The vector strokes of one sketch state (the per-step record)."""
    return {"ink": [stroke_json(s) for s in sk.ink], "mask": [stroke_json(s) for s in sk.mask],
            "base_kind": sk.base_kind}


def _all_drafts(drafts: Drafts) -> list[tuple[tuple[int, int], SketchHistory]]:
    out = []
    for k in drafts.keys():
        h = drafts.take(k)
        drafts.keep(k, h)
        out.append((k, h))
    return out


def canvas_snapshot(key, history: SketchHistory, drafts: Drafts,
                    underlays=()) -> tuple[dict, dict[str, np.ndarray]]:
    """(canvas document, {file name: image}) of the canvas state and its reference photos
    (``underlays``: an iterable of ``Underlay``; see the module docstring)."""
    strokes: list[dict] = []
    stroke_ids: dict[int, int] = {}
    bases: list[str] = []
    base_ids: dict[int, int] = {}
    images: dict[str, np.ndarray] = {}

    def sid(s: Stroke) -> int:
        if id(s) not in stroke_ids:
            stroke_ids[id(s)] = len(strokes)
            strokes.append(stroke_json(s))
        return stroke_ids[id(s)]

    def bid(b: np.ndarray | None):
        if b is None:
            return None
        if id(b) not in base_ids:
            name = f"canvas/{hashlib.sha1(np.ascontiguousarray(b).tobytes()).hexdigest()[:16]}.png"
            if name in images:
                base_ids[id(b)] = bases.index(name)
            else:
                base_ids[id(b)] = len(bases)
                bases.append(name)
                images[name] = np.asarray(b, np.float32)
        return base_ids[id(b)]

    def hist(h: SketchHistory) -> dict:
        states = [{"ink": [sid(s) for s in st.ink], "mask": [sid(s) for s in st.mask], "base": bid(st.base),
                   "base_kind": st.base_kind} for st in h.states]
        clean = next((i for i, st in enumerate(h.states) if st is h.clean), None)
        seen = next((i for i, st in enumerate(h.states) if st is h.seen), None)
        return {"states": states, "index": h.index, "clean": clean, "limit": h.limit,
                **({"seen": seen} if seen is not None else {})}

    doc = {"format": CANVAS_FORMAT, "view": [int(key[0]), int(key[1])], "current": hist(history),
           "drafts": [{"view": [int(k[0]), int(k[1])], "history": hist(h)} for k, h in _all_drafts(drafts)]}
    doc["strokes"] = strokes
    doc["bases"] = bases
    photos = []
    for u in underlays:
        name = f"canvas/photo-{hashlib.sha1(np.ascontiguousarray(u.image).tobytes()).hexdigest()[:16]}.png"
        images[name] = u.image
        photos.append({**u.placement(), "image": name})
    if photos:
        doc["underlays"] = photos
    return doc, images


def underlays_restore(doc: dict | None, image: Callable[[str], np.ndarray]) -> dict[tuple[int, int], Underlay]:
    """The reference photos of a canvas document by view key (none for documents without them);
    ``image(name)`` reads a photo as (H, W) uint8. Raises ``ValueError`` when an entry is corrupt."""
    out: dict[tuple[int, int], Underlay] = {}
    if not isinstance(doc, dict):
        return out
    entries = doc.get("underlays") or []
    if not isinstance(entries, list):
        raise ValueError("the canvas's reference photos are corrupt (not a list)")
    for d in entries:
        if not isinstance(d, dict) or not isinstance(d.get("image"), str):
            raise ValueError("a reference photo of the canvas is corrupt (no image)")
        u = Underlay.from_placement(image(d["image"]), d)
        out[u.view] = u
    return out


def canvas_restore(doc: dict, image: Callable[[str], np.ndarray | None], generated: bool = True):
    """``(view key, history, drafts)`` from a canvas document; ``image(name)`` reads a base as a
    (256, 256) uint8 image (None: the file is damaged, and the states it was the base of come back
    without it, their strokes kept). ``generated=False``: no state counts as generated (the shape it
    was generated from was left out). Raises ``ValueError`` when the document is corrupt."""
    try:
        if doc.get("format") != CANVAS_FORMAT:
            raise ValueError(f"canvas format {doc.get('format')!r}, this version reads {CANVAS_FORMAT}")
        strokes = [stroke_from_json(s) for s in doc["strokes"]]
        bases = []
        for b in doc["bases"]:
            img = image(b)
            bases.append(None if img is None else np.asarray(img, np.float32) / 255.0)

        def hist(d) -> SketchHistory:
            states = []
            for st in d["states"]:
                base = None if st["base"] is None else bases[st["base"]]
                states.append(Sketch(base=base, ink=tuple(strokes[i] for i in st["ink"]),
                                     mask=tuple(strokes[i] for i in st["mask"]),
                                     base_kind=str(st.get("base_kind", "")) if base is not None else ""))
            if not states:
                raise ValueError("a canvas history has no states")
            index = int(d["index"])
            if not 0 <= index < len(states):
                raise ValueError(f"history index {index} out of range")
            clean = d.get("clean") if generated else None
            clean_state = states[int(clean)] if clean is not None else Sketch()
            seen = d.get("seen") if generated else None
            seen_state = states[int(seen)] if seen is not None and 0 <= int(seen) < len(states) else None
            return SketchHistory(states=states, index=index, clean=clean_state, limit=int(d.get("limit", 200)),
                                 seen=seen_state)

        key = (int(doc["view"][0]) % 360, int(doc["view"][1]))
        history = hist(doc["current"])
        drafts = Drafts()
        for dr in doc.get("drafts") or []:
            drafts.keep((int(dr["view"][0]) % 360, int(dr["view"][1])), hist(dr["history"]))
    except (KeyError, IndexError, TypeError, ValueError) as e:
        raise ValueError(f"the canvas part of the session is corrupt ({e})") from e
    return key, history, drafts


REPLAY_FIELDS = ("sketch", "mask", "input", "points")
"""The files of a step that replaying it reads (a step's ``base`` and ``mesh`` are a record only)."""


@dataclass
class Salvage:
    """What of a session with damaged files can be opened (``salvage``)."""

    session: object
    """The ``SessionFile`` to replay: the steps before the first one whose input is damaged."""
    canvas: tuple | None
    """``canvas_restore``'s ``(key, history, drafts)``, damaged bases left out (None: no canvas)."""
    photos: dict
    """The reference photos whose files are readable."""
    left_out: list[str]
    """What was left out, each naming its file, for the user."""


def salvage(sf, damaged: list[tuple[str, str, str]], start: int) -> Salvage:
    """The part of ``sf`` (a ``SessionFile`` loaded with ``load_session(path, damaged)``) that opens despite its
    ``damaged`` files: the steps up to the first one from ``start`` (``resume_start``) that reads a damaged file,
    the canvas without its damaged images (their strokes kept), the readable reference photos; none of the canvas
    when its part of ``session.json`` is corrupt."""
    from dataclasses import replace

    bad = {rel: what for rel, what, _ in damaged}
    left: list[str] = []
    steps = sf.steps
    cut = next((i for i in range(start, len(steps)) if any(steps[i].get(f) in bad for f in REPLAY_FIELDS)), None)
    if cut is not None:
        rel = next(steps[cut][f] for f in REPLAY_FIELDS if steps[cut].get(f) in bad)
        n = len(steps) - cut
        left.append(f"the last {n} shape step{'s' if n != 1 else ''} (from step {cut + 1} of {len(steps)}, whose "
                    f"{rel} is damaged)")
        doc = {k: v for k, v in sf.doc.items() if k != "final_category"}  # (worked out again from the steps kept)
        doc["steps"] = steps[:cut]
        sf = replace(sf, doc=doc)
    used = {s.get(f) for s in sf.steps[start:] for f in REPLAY_FIELDS}
    for rel, what in bad.items():
        if rel.startswith("canvas/"):
            left.append(f"{rel} ({what})")
        elif rel not in used and (cut is None or all(rel != steps[cut].get(f) for f in REPLAY_FIELDS)):
            left.append(f"{rel} ({what}; not needed to open the session)")
    canvas_doc = sf.canvas
    canvas, photos = None, {}
    try:
        if canvas_doc:
            canvas = canvas_restore(canvas_doc, lambda name: None if name in bad else sf.image(name),
                                    generated=cut is None)
            if isinstance(canvas_doc.get("underlays"), list):
                canvas_doc = {**canvas_doc, "underlays": [u for u in canvas_doc["underlays"]
                                                          if not (isinstance(u, dict) and u.get("image") in bad)]}
        photos = underlays_restore(canvas_doc, sf.image)
    except ValueError as e:  # the canvas part of session.json is corrupt: the shape's steps open all the same
        canvas, photos = None, {}
        left.append(f"the canvas (its strokes not generated yet, kept drafts and reference photos: {e})")
    return Salvage(sf, canvas, photos, left)
