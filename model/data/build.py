"""Dataset building: procedural shapes (``data build``) and real meshes (``data import``).

Both go through ``process_mesh``: 120 training views (front depth, normals, sketch lines) and
occupancy-labelled query points, written in the format of ``model.data.store``. The work is
spread over processes, shown with a progress bar, deterministic (a shape's content depends only
on its id and the base seed, never on scheduling) and resumable: finished shapes (those with an
``info.json``) are skipped, so an interrupted build carries on where it stopped.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import re
import shutil
import time
import unicodedata
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import store

log = logging.getLogger(__name__)

N_QUERY_POINTS = 100_000
MAX_ID_LENGTH = 255  # of an imported shape (its folder name; file systems allow 255 bytes): a longer one is cut, with a hash of the file name


@dataclass(frozen=True)
class Job:
    """One shape to make: a procedural seed or a mesh file to import."""

    shape_id: str
    category: str
    seed: int
    source: str | None = None  # mesh file for imports
    up: str = "y"
    outliers: str = "refuse"  # imports: a few vertices far outside the rest (importer.far_outliers) fail the file, or
    # "warn" (kept), or "drop" (left out)


def split_of(shape_id: str, fractions=(0.8, 0.1, 0.1)) -> str:
    """Deterministic split from the id alone (stable when a dataset grows)."""
    h = (zlib.crc32(shape_id.encode()) % 10_000) / 10_000
    if h < fractions[0]:
        return "train"
    return "val" if h < fractions[0] + fractions[1] else "test"


def process_mesh(mesh, seed: int):
    """Render the 120 training views and label query points for one normalized watertight mesh.
    Returns ``(points, occ, sketches, depths, normals)``."""
    from ..cameras import training_views
    from ..lines import sketch_of
    from ..render import Renderer
    from .occupancy import inside, sample_queries

    r = Renderer(mesh)
    sk, dp, nm = [], [], []
    for v in training_views():
        m = r.render(v, back=False)
        sk.append(sketch_of(m))
        dp.append(m.depth)
        nm.append(m.normal)
    rng = np.random.default_rng(seed)
    pts = sample_queries(mesh, N_QUERY_POINTS, rng)
    occ = inside(mesh, pts, isect=r._isect)
    return pts, occ, np.stack(sk), np.stack(dp), np.stack(nm)


def printable(text: str) -> str:
    """``text`` with the undecodable bytes of a file name that is not UTF-8 (Python's lone
    surrogates, which a strict UTF-8 stdout refuses to print) as ``\\xNN``."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _run_job(job: Job):
    """Worker: make one shape. Returns ``(shape_id, None)`` or ``(shape_id, reason)``."""
    try:
        if job.source is None:
            from ..shapes import generate

            mesh, info = generate(job.category, job.seed)
        else:
            from ..shapes.importer import import_mesh

            mesh, info = import_mesh(job.source, up=job.up, outliers=job.outliers)
            info = dict(info, category=job.category)
        pts, occ, sk, dp, nm = process_mesh(mesh, job.seed)
        if occ.sum() == 0:
            raise ValueError("no query point is inside the shape (degenerate or open mesh)")
        root = Path(_OUT)
        store.write_shape(root, job.shape_id, mesh, pts, occ, sk, dp, nm, info)
        return job.shape_id, None
    except Exception as e:  # reported per file; the rest goes on
        return job.shape_id, printable(f"{type(e).__name__}: {e}")


_OUT: str = ""


def _init_worker(out: str):
    global _OUT
    _OUT = out
    import torch

    torch.set_num_threads(1)


def run_jobs(jobs: list[Job], out: Path, workers: int, splits: dict[str, str], meta: dict) -> dict:
    """Make every job not yet complete in ``out``; write splits, meta and failures. Returns a
    summary with the throughput. A folder holding another category's dataset, or meshes imported
    with another up axis (``meta["up"]``), is refused before anything is written."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    old_meta = out / "meta.json"
    if old_meta.exists():
        prev = store.read_json(old_meta)
        if prev.get("category") != meta["category"]:
            raise ValueError(f"{out} holds a {prev.get('category')} dataset, not {meta['category']}")
        if "up" in meta and prev.get("up", meta["up"]) != meta["up"]:  # its shapes' pose would be mixed, its meta wrong
            raise ValueError(f"{out} holds meshes imported with --up {prev['up']}, not --up {meta['up']}: rerun with "
                             f"--up {prev['up']}, or import these meshes into another folder (train --data takes "
                             f"several)")
    store.write_json(old_meta, dict(meta, format=store.FORMAT_VERSION))
    pending = [j for j in jobs if not store.is_complete(out, j.shape_id)]
    skipped = len(jobs) - len(pending)
    failures: dict[str, str] = {}
    t0 = time.time()
    done = 0
    if pending:
        global _OUT
        _OUT = str(out)
        it_args = pending
        if workers > 1:
            ctx = mp.get_context("spawn")
            pool = ctx.Pool(workers, initializer=_init_worker, initargs=(str(out),))
            results = pool.imap_unordered(_run_job, it_args)
        else:
            pool = None
            _init_worker(str(out))
            results = map(_run_job, it_args)
        try:
            for sid, err in tqdm(results, total=len(pending), desc=f"{meta['category']} shapes", unit="shape"):
                if err:
                    failures[sid] = err
                    log.warning("%s: %s", sid, err)
                else:
                    done += 1
        except BaseException:  # Ctrl-C or an error: stop the workers (close + join would make every queued shape first)
            if pool is not None:
                pool.terminate()
            raise
        finally:
            if pool is not None:
                pool.close()
                pool.join()
    elapsed = time.time() - t0
    complete = [j.shape_id for j in jobs if store.is_complete(out, j.shape_id)]
    by_split = {s: [i for i in complete if splits[i] == s] for s in store.SPLITS}
    # keep ids from earlier builds into the same folder that this job list does not name
    for s in store.SPLITS:
        extra = [i for i in store.read_split(out, s) if i not in splits and store.is_complete(out, i)]
        by_split[s] = sorted(set(by_split[s]) | set(extra))
    store.write_splits(out, by_split)
    fail_path = out / "failures.json"
    old_fail = store.read_json(fail_path) if fail_path.exists() else {}
    old_fail = {k: v for k, v in old_fail.items() if not store.is_complete(out, k)}
    old_fail.update(failures)
    store.write_json(fail_path, old_fail)
    rate = done / elapsed * 60 if done and elapsed > 0 else 0.0
    return {"made": done, "skipped": skipped, "failed": len(failures), "failures": failures,
            "seconds": round(elapsed, 1), "shapes_per_minute": round(rate, 2),
            "splits": {k: len(v) for k, v in by_split.items()}}


def build_jobs(category: str, count: int, seed: int = 0) -> list[Job]:
    """Procedural jobs: shape i of base seed S has id ``{category}_s{S}_{i:05d}``."""
    return [Job(f"{category}_s{seed}_{i:05d}", category, seed * 1_000_003 + i) for i in range(count)]


def build(category: str, count: int, out: Path, seed: int = 0, workers: int = 2, split: str = "auto") -> dict:
    jobs = build_jobs(category, count, seed)
    splits = {j.shape_id: (split_of(j.shape_id) if split == "auto" else split) for j in jobs}
    meta = {"category": category, "source": "procedural", "seed": seed, "views": 120, "img": 256,
            "query_points": N_QUERY_POINTS}
    return run_jobs(jobs, out, workers, splits, meta)


#: files beside the meshes that are no shape of their own: an OBJ's materials and textures
COMPANIONS = (".mtl", ".png", ".jpg", ".jpeg", ".tga", ".bmp", ".tif", ".tiff", ".gif", ".dds", ".exr", ".hdr",
              ".webp")


def id_text(name: str) -> str:
    """``name`` (a mesh's path in the mesh folder, without its suffix) in the characters of a shape
    id, ``A-Z a-z 0-9 _ . -``, every other character as ``_``. A name that is not ASCII is first
    transliterated (Unicode NFKD without the accents: ``stühl`` -> ``stuhl``, the same in NFC and in
    macOS's NFD); if that still leaves characters outside ASCII (``стул``, a byte that is not UTF-8),
    ``_`` and a CRC-32 of the name's bytes (8 hex digits) are appended, so such names keep distinct
    ids, the same on every run (``стул`` -> ``_____33a0b0eb``). ASCII names are as they were."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name)
    if name.isascii():
        return safe
    plain = "".join(c for c in unicodedata.normalize("NFKD", name) if not unicodedata.combining(c))
    text = re.sub(r"[^A-Za-z0-9_.-]", "_", plain)
    return text if plain.isascii() else f"{text}_{zlib.crc32(os.fsencode(name)):08x}"


def import_jobs(category: str, meshes: Path, up: str = "y", exclude: Path | None = None,
                keep_outliers: bool = False, drop_outliers: bool = False) -> tuple[list[Job], dict[str, str]]:
    """Jobs for every file in ``meshes`` and its subfolders (but not in ``exclude``, the output
    dataset); returns also the files that cannot even be tried, by their path in ``meshes``. Hidden
    files and folders and ``COMPANIONS`` (materials, textures) are passed over without a word. A
    file's shape id is ``{category}_`` and its path in ``meshes`` without the suffix, ``/`` as ``_``
    (``id_text``: other characters too; a name that is not ASCII transliterated, or with a hash).
    A mesh with a few vertices far outside the rest (``importer.far_outliers``: a stray triangle, a
    broken coordinate) fails with the reason, unless ``keep_outliers`` (then it is imported as it
    is, the warning in its ``info.json``) or ``drop_outliers`` (imported without them, as
    ``import_mesh(outliers="drop")``; that said in its ``info.json``)."""
    if keep_outliers and drop_outliers:
        raise ValueError("keep the far outliers or drop them, not both")
    from ..shapes.importer import SUPPORTED

    meshes = Path(meshes)
    if not meshes.is_dir():  # the wording of export, Save session and reconstruct -o (store.missing_folder)
        why = f"cannot read the meshes: {store.missing_folder(meshes)}"
        if meshes.exists():
            raise NotADirectoryError(f"{why}; data import reads a folder of mesh files (put the file in a folder "
                                     "of its own)")
        raise FileNotFoundError(why)
    skip = Path(exclude).resolve() if exclude is not None else None
    files = []
    for folder, subs, names in os.walk(meshes):
        subs[:] = [d for d in subs if not d.startswith(".") and Path(folder, d).resolve() != skip]
        files += [Path(folder, n) for n in names if Path(folder, n).is_file()]
    files.sort(key=lambda p: p.relative_to(meshes).parts)
    jobs, rejected, named = [], {}, {}
    for p in files:
        if p.name.startswith(".") or p.suffix.lower() in COMPANIONS:  # .DS_Store, ._x.obj; an OBJ's material
            continue
        rel = p.relative_to(meshes)
        name = printable(rel.as_posix())
        if p.suffix.lower() not in SUPPORTED:
            rejected[name] = f"unsupported file type {p.suffix!r} (supported: {', '.join(SUPPORTED)})"
            continue
        sid = f"{category}_" + id_text(rel.with_suffix("").as_posix())
        if len(sid) > MAX_ID_LENGTH:  # (sid is ASCII: one byte a character)
            sid = f"{sid[:MAX_ID_LENGTH - 9]}_{zlib.crc32(os.fsencode(name)):08x}"
        if sid in named:  # one shape folder per id: a second file would overwrite (or mix with) the first
            rejected[name] = f"same shape id {sid} as {named[sid]} (rename one of them)"
            continue
        named[sid] = name
        jobs.append(Job(sid, category, zlib.crc32(sid.encode()), str(p.resolve()), up,
                        "drop" if drop_outliers else "warn" if keep_outliers else "refuse"))
    if not jobs:
        raise ValueError(f"{meshes} holds no mesh files ({', '.join(SUPPORTED)})")
    return jobs, rejected


def import_meshes(category: str, meshes: Path, out: Path, up: str = "y", split: str = "test",
                  workers: int = 2, keep_outliers: bool = False, drop_outliers: bool = False) -> dict:
    jobs, rejected = import_jobs(category, meshes, up, exclude=out, keep_outliers=keep_outliers,
                                 drop_outliers=drop_outliers)
    splits = {j.shape_id: (split_of(j.shape_id) if split == "auto" else split) for j in jobs}
    meta = {"category": category, "source": "import", "meshes": str(Path(meshes).resolve()), "up": up,
            "views": 120, "img": 256, "query_points": N_QUERY_POINTS}
    summary = run_jobs(jobs, out, workers, splits, meta)
    summary["failures"].update(rejected)
    summary["failed"] += len(rejected)
    return summary


def _link_or_copy(src: Path, dst: Path) -> None:
    """A hard link to ``src`` at ``dst`` (no second copy of the renders), a copy across file systems."""
    if dst.exists():
        dst.unlink()
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def resample(src: Path, out: Path, tight_frac: float, tight_sigma: float | None = None) -> dict:
    """Relabel dataset ``src``'s occupancy samples into ``out`` with ``tight_frac`` of the near
    points at sigma ``tight_sigma`` (``occupancy.sample_queries``): each shape's mesh and 120
    views are hard-linked (copied across file systems), its query points drawn again from the
    shape's own seed and labelled. The splits are ``src``'s; ``meta.json`` records the sampling.
    Resumable: shapes already in ``out`` are skipped. Returns a ``run_jobs``-style summary."""
    from .occupancy import TIGHT_SIGMA, inside, sample_queries

    src, out = Path(src), Path(out)
    tight_sigma = TIGHT_SIGMA if tight_sigma is None else float(tight_sigma)
    if not (src / "meta.json").exists():
        raise FileNotFoundError(f"{src} is not a dataset (no meta.json)")
    if src.resolve() == out.resolve():
        raise ValueError("resample writes a new dataset: --out must differ from --data")
    meta = store.read_json(src / "meta.json")
    sampling = {"tight_frac": float(tight_frac), "tight_sigma": tight_sigma}
    if (out / "meta.json").exists():
        prev = store.read_json(out / "meta.json")
        if prev.get("sampling") != sampling or prev.get("resampled_from") != str(src.resolve()):
            raise ValueError(f"{out} was resampled from {prev.get('resampled_from')} with "
                             f"{prev.get('sampling')}, not from {src.resolve()} with {sampling}")
    out.mkdir(parents=True, exist_ok=True)
    store.write_json(out / "meta.json", dict(meta, sampling=sampling, resampled_from=str(src.resolve())))
    splits = {name: store.read_split(src, name) for name in store.SPLITS}
    # each shape once, though a hand-edited split file may list it in two splits (kept there as it is)
    ids = list(dict.fromkeys(sid for name in store.SPLITS for sid in splits[name] if store.is_complete(src, sid)))
    t0, made, failures = time.time(), 0, {}
    for sid in ids:
        if store.is_complete(out, sid):
            continue
        try:
            info = store.read_json(store.shape_dir(src, sid) / "info.json")
            mesh = store.load_mesh(src, sid)
            rng = np.random.default_rng(int(info.get("seed", zlib.crc32(sid.encode()))))
            pts = sample_queries(mesh, N_QUERY_POINTS, rng, tight_frac, tight_sigma)
            occ = inside(mesh, pts)
            d = store.shape_dir(out, sid)
            d.mkdir(parents=True, exist_ok=True)
            for name in ("mesh.ply", "views.npz"):
                _link_or_copy(store.shape_dir(src, sid) / name, d / name)
            store.write_samples(out, sid, pts, occ)
            store.write_json(d / "info.json", dict(info, sampling=sampling))   # last: the completion marker
            made += 1
        except Exception as e:  # reported per shape; the rest goes on
            failures[sid] = f"{type(e).__name__}: {e}"
    store.write_splits(out, {name: [s for s in splits[name] if store.is_complete(out, s)] for name in store.SPLITS})
    elapsed = time.time() - t0
    return {"made": made, "skipped": len(ids) - made - len(failures), "failed": len(failures), "failures": failures,
            "seconds": round(elapsed, 1), "shapes_per_minute": round(made / elapsed * 60, 2) if made and elapsed > 0 else 0.0,
            "splits": {k: len(store.read_split(out, k)) for k in store.SPLITS}}
