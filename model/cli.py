"""The headless command line: ``ga-sketching <command> ...``.

The console script ``ga-sketching`` (``app.cli``) adds the ``app`` command, which starts the
desktop window, and hands every other command to ``main`` here, so the headless tools never
import Qt.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import os
import re
import sys
from pathlib import Path

from .engine_cli import (
    CliError,
    check_output_file,
    check_output_folder,
    float_in,
    int_at_least,
    other_category_notice,
)
from .extract import MIRRORS
from .shapes import CATEGORIES


def _view_counts(text: str) -> str:
    """argparse type: view counts like ``1,2,3`` (kept as the text the commands split)."""
    if not re.fullmatch(r"[1-9]\d*(,[1-9]\d*)*", text.strip()):
        raise argparse.ArgumentTypeError(f"must be view counts like 1 or 1,2,3, not {text!r}")
    return text.strip()


def _step_counts(text: str) -> str:
    """argparse type: optimizer steps per stage like ``3000,1500`` (kept as text)."""
    if not re.fullmatch(r"[1-9]\d*(,[1-9]\d*)*", text.strip()):
        raise argparse.ArgumentTypeError(f"must be step counts of at least 1 like 3000 or 3000,1500, not {text!r}")
    return text.strip()


def _json_object(text: str) -> dict:
    """argparse type: a JSON object (``--net`` overrides)."""
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as e:
        raise argparse.ArgumentTypeError(f"not valid JSON ({e}): {text!r}") from None
    if not isinstance(obj, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object like '{{\"grid\": 32}}', not {text!r}")
    return obj


def _check_dataset(path, category: str | None = None, option: str = "--data") -> Path:
    """``path`` if it is a dataset folder whose ``meta.json`` reads (and names ``category``, where it
    names one), checked before a command's work: else a ``CliError`` naming the file and what is wrong. Split
    files that list a shape in two splits get a warning (``store.split_overlap``)."""
    from .data import store

    p = Path(path)
    meta = p / "meta.json"
    if not meta.is_file():
        raise CliError(f"{option} {p} is not a dataset (no {meta}; data build or data import makes one)")
    try:
        m = json.loads(meta.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise CliError(f"{option} {p}: {meta} is not valid JSON ({e})") from e
    if not isinstance(m, dict):
        raise CliError(f"{option} {p}: {meta} is not a dataset description (not a JSON object)")
    if category and m.get("category") not in (None, category):
        raise CliError(f"{option} {p} holds {m['category']!r} shapes, not {category!r}")
    try:
        overlap = store.split_overlap(p)
    except ValueError as e:
        raise CliError(f"{option} {e}") from e
    if overlap:
        print(f"warning: {option} {overlap}", file=sys.stderr)
    return p


def _weights_notice(weights, category: str) -> None:
    """As reconstruct does: a notice when ``weights`` were trained on another category's shapes."""
    from .weights import WeightsError, load_bundle

    if not weights:
        return
    try:
        description = load_bundle(weights).get("description")
    except WeightsError:
        return  # the command itself names what is wrong with the file
    other_category_notice(weights, description, category)


def _az_el(text: str) -> str:
    """argparse type: a view ``AZ,EL`` in degrees (kept as text)."""
    try:
        az, el = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a view AZ,EL in degrees, like 30,15, not {text!r}") from None
    if not (math.isfinite(az) and math.isfinite(el) and -90.0 <= el <= 90.0):
        raise argparse.ArgumentTypeError(f"must be a view AZ,EL with finite degrees, elevation -90..90, not {text!r}")
    return text


def _data_build(a) -> int:
    from .data.build import build

    check_output_folder(a.out, "the dataset")
    s = build(a.category, a.count, Path(a.out), seed=a.seed, workers=a.workers, split=a.split)
    _print_summary(s)
    return 0 if s["made"] + s["skipped"] > 0 else 1


def _data_import(a) -> int:
    from .data.build import import_meshes

    check_output_folder(a.out, "the dataset")
    s = import_meshes(a.category, Path(a.meshes), Path(a.out), up=a.up, split=a.split, workers=a.workers,
                      keep_outliers=a.keep_outliers, drop_outliers=a.drop_outliers)
    _print_summary(s)
    return 0 if s["made"] + s["skipped"] > 0 else 1


def _data_resample(a) -> int:
    from .data.build import resample

    check_output_folder(a.out, "the dataset")
    try:
        _check_dataset(a.data)
        s = resample(Path(a.data), Path(a.out), a.tight_frac, a.tight_sigma)
    except (ValueError, FileNotFoundError) as e:
        raise SystemExit(f"data resample: {e}") from e
    _print_summary(s)
    return 0 if s["made"] + s["skipped"] > 0 else 1


def _data_check_import(a) -> int:
    from .shapes.importer import main as check

    return check(a.files + ["--up", a.up])


def _print_summary(s: dict) -> None:
    for sid, why in sorted(s["failures"].items()):
        print(f"FAILED {sid}: {why}")
    print(f"made {s['made']} shapes, skipped {s['skipped']} already complete, failed {s['failed']}; "
          f"{s['seconds']} s, throughput {s['shapes_per_minute']} shapes/min; splits {s['splits']}")


def _data_sheet(a) -> int:
    from .data.store import check_image_path, write_image
    from .sheets import contact_sheet

    check_output_file(check_image_path(a.out), "the image")
    img = contact_sheet(a.category, a.count, seed=a.seed)
    write_image(Path(a.out), img)
    print(f"wrote {a.out} ({a.count} {a.category} shapes, shaded | sketch at az 30, el 20)")
    return 0


def _refuse_replacing_inputs(out, a, what: str) -> None:
    """A ``ValueError`` when writing ``out`` would replace the weights file ``a.weights`` or a file of the
    dataset ``a.data`` (its meta.json, a shape's files): writing a new file into the dataset folder is fine."""
    from .data.store import refuse_overwriting

    refuse_overwriting(out, [getattr(a, "weights", None)], what)
    o, data = Path(out).resolve(), Path(a.data).resolve()
    if data in o.parents and o.exists():
        raise ValueError(f"will not write {what} to {out}: that would replace a file of the dataset {a.data}; "
                         "choose another place")


def _figure(a) -> int:
    from .data.store import check_image_path, write_image
    from .sheets import qualitative_sheet

    _refuse_replacing_inputs(a.out, a, "the image")
    check_output_file(check_image_path(a.out), "the image")
    _check_dataset(a.data)
    _weights_notice(a.weights, a.category)
    img = qualitative_sheet(a.category, Path(a.data), a.variant, a.weights, limit=a.limit, device=a.device,
                            subtype=a.subtype, ids=_id_list(a.ids))
    out = write_image(Path(a.out), img)
    print(f"wrote {out} ({img.shape[1]}x{img.shape[0]})")
    return 0


def _data_compare(a) -> int:
    from .cameras import View
    from .data import store
    from .shapes import generate
    from .sheets import compare_sheet

    check_output_file(store.check_image_path(a.out), "the image")
    views = [View(*map(float, v.split(","))) for v in a.views]
    root = Path(a.imported)
    if not (root / "shapes").is_dir():
        raise FileNotFoundError(f"{root} is not a dataset made by data import (no {root / 'shapes'} folder)")
    gen = [generate(a.category, 1_000_003 * a.seed + i)[0] for i in range(a.count)]
    ids = sorted(p.name for p in (root / "shapes").iterdir() if store.is_complete(root, p.name))[: a.count]
    real = [store.load_mesh(root, i) for i in ids]
    img = compare_sheet(gen, real, views)
    store.write_image(Path(a.out), img)
    print(f"wrote {a.out}: rows 1-{len(gen)} generated, rows {len(gen) + 1}-{len(gen) + len(real)} imported ({', '.join(ids)})")
    return 0


def _shadows(a) -> int:
    from .sheets import make_shadows

    check_output_folder(a.out, "the shadows")
    paths = make_shadows(a.category, a.count, Path(a.out), seed=a.seed)
    total = sum(p.stat().st_size for p in paths)
    print(f"wrote {len(paths)} shadow images to {a.out} ({total / 1e6:.2f} MB)")
    return 0


def _train(a) -> int:
    from .train import STAGES, TrainConfig, train

    stages = tuple(a.stages.split(","))
    steps = tuple(int(x) for x in a.steps.split(","))
    net = dict(a.net or {})
    if a.variant:
        net["variant"] = a.variant
    cfg = TrainConfig(category=a.category, data=tuple(a.data), out=a.out, stages=stages, steps=steps,
                      batch=a.batch, lr=a.lr, lr_min=a.lr_min, single_first_views=a.first_views, single_depth=a.single_depth, stroke_aug=a.stroke_aug, bn_calibration_batches=a.bn_calibration, occ_pos_weight=a.pos_weight, n_points=a.points, bf16=not a.fp32, device=a.device,
                      workers=a.workers, seed=a.seed, ckpt_every=a.ckpt_every, net=net,
                      threads=a.threads, init_from=a.init_from,
                      init_modules=tuple(a.init_modules.split(",")) if a.init_modules else None)
    bad = [s for s in stages if s not in STAGES]
    if bad:
        raise ValueError(f"unknown stages {bad}; stages: {', '.join(STAGES)}")
    for d in a.data:
        _check_dataset(d, a.category)
    check_output_folder(a.out, "the run")
    res = train(cfg)
    print(json.dumps(res, indent=1))
    return 0


def _export(a) -> int:
    from .train import export_weights

    desc = {}
    if a.description:
        d = Path(a.description)
        if not d.is_file():
            raise CliError(f"--description {d}: {'it is a folder' if d.is_dir() else 'no such file'}")
        try:
            desc = json.loads(d.read_text())
        except UnicodeDecodeError as e:
            raise ValueError(f"--description {a.description} is not valid JSON (not text)") from e
        except json.JSONDecodeError as e:
            raise ValueError(f"--description {a.description} is not valid JSON ({e})") from e
        if not isinstance(desc, dict):
            raise ValueError(f"--description {a.description} must hold a JSON object ({{\"data\": ..., \"recipe\": ...}}), "
                             f"not a {type(desc).__name__}")
    run, out = Path(a.run), Path(a.out)
    if not run.is_dir():
        raise FileNotFoundError(f"--run {run} is not a training run's folder (one made by ga-sketching train --out)")
    if out.resolve() == (run / "model.pt").resolve() or (out.name == "model.pt" and (out.parent / "config.json").exists()):
        raise ValueError(f"will not write the bundle to {out}: it is a training run's checkpoint (resuming needs it); "
                         "choose another name, e.g. " + str(run / "bundle.pt"))
    check_output_file(out, "the weights")
    p = export_weights(run, out, desc, later_depth=a.later_depth)
    print(f"wrote {p} ({p.stat().st_size / 1e6:.1f} MB)")
    return 0


def _weights_info(a) -> int:
    from . import weights as W

    infos = []
    for item in a.weights or list(W.REGISTRY):
        if not a.weights and not W.weights_path(item).exists():
            print(f"{item}: {W.bundled_status()[item]}")
            continue
        info = W.bundle_info(item)
        infos.append(info)
        if not a.json:
            print(f"{item}:" if item in W.REGISTRY else f"{Path(item).name}:")
            for label, text in W.bundle_rows(info):
                print(f"  {label}: {text}")
    if a.json:
        print(json.dumps(infos, indent=1))
    return 0


def _id_list(text: str | None) -> list[str] | None:
    return [t for t in text.split(",") if t] if text else None


def _eval(a) -> int:
    from .cameras import View
    from .evaluate import evaluate, format_row, write_json

    _refuse_replacing_inputs(a.json, a, "the result")
    check_output_file(a.json, "the result")
    _check_dataset(a.data)
    _weights_notice(a.weights, a.category)
    views = tuple(int(v) for v in a.views.split(","))
    first = View(*map(float, a.first_view.split(","))) if a.first_view else None
    shard = None
    if a.shard:
        try:
            shard = tuple(int(v) for v in a.shard.split("/"))
        except ValueError:
            shard = ()
        if len(shard) != 2:
            raise ValueError(f"--shard is K/N (for example 1/2), got {a.shard!r}")
    res = evaluate(a.category, Path(a.data), a.variant, views, a.limit, a.weights, a.device, a.seed,
                   n_metric=a.metric_points, first_view=first, split=a.split,
                   later_depth=a.later_depth, shard=shard, subtype=a.subtype, ids=_id_list(a.ids),
                   mirror=a.mirror)
    write_json(res, a.json)
    print(f"{res['category']} {res['variant']} on {res['n_shapes']} shapes ({res['seconds']} s): "
          "IoU / CD x1e-3 / NC per view count")
    print(format_row(res))
    return 0


def _read_eval_json(path, keys=("category", "variant", "n_shapes", "views")) -> dict:
    """An ``eval`` JSON file, with ``keys`` at least: anything else is a ``ValueError`` naming the file."""
    p = Path(path)
    if p.is_dir() or not p.exists():
        raise ValueError(f"cannot read the eval JSON file {p}: {'it is a folder' if p.is_dir() else 'no such file'}")
    try:
        res = json.loads(p.read_text())
    except UnicodeDecodeError as e:
        raise ValueError(f"{p} is not an eval JSON file (not text)") from e
    except json.JSONDecodeError as e:
        raise ValueError(f"{p} is not an eval JSON file (not valid JSON: {e})") from e
    missing = [k for k in keys if not isinstance(res, dict) or k not in res]
    if missing or not isinstance(res["views"], dict) or not all(isinstance(v, dict) for v in res["views"].values()):
        raise ValueError(f"{p} is not a ga-sketching eval result (missing or malformed: "
                         f"{', '.join(missing) or 'views'})")
    return res


def _malformed(paths, e: Exception) -> ValueError:
    return ValueError(f"{', '.join(map(str, paths))}: not ga-sketching eval results of this version "
                      f"({type(e).__name__}: {e})")


def _eval_merge(a) -> int:
    from .data import store
    from .data.store import refuse_overwriting
    from .evaluate import format_row, merge_results, write_json

    refuse_overwriting(a.json, a.files, "the merged result")
    check_output_file(a.json, "the merged result")
    parts = [_read_eval_json(f, ("category", "variant", "views", "per_shape")) for f in a.files]
    data = Path(parts[0].get("data") or "")
    order = store.read_split(data, parts[0].get("split") or "test") if (data / "meta.json").exists() else None
    try:
        res = merge_results(parts, order)
    except (KeyError, TypeError, AttributeError) as e:
        raise _malformed(a.files, e) from e
    write_json(res, a.json)
    print(f"merged {len(parts)} shards: {res['category']} {res['variant']} on {res['n_shapes']} shapes "
          f"({res['seconds']} s in all): IoU / CD x1e-3 / NC per view count")
    print(format_row(res))
    return 0


def _eval_completion(a) -> int:
    from .evaluate import COMPLETION_MODES, evaluate_completion, format_row, write_json

    _refuse_replacing_inputs(a.json, a, "the result")
    check_output_file(a.json, "the result")
    _check_dataset(a.data)
    _weights_notice(a.weights, a.category)
    views = tuple(int(v) for v in a.views.split(","))
    scan = tuple(int(v) for v in a.scan_views.split(","))
    if len(scan) == 1:
        scan = scan * 2
    if len(scan) != 2 or not 1 <= scan[0] <= scan[1]:
        raise ValueError(f"--scan-views is N or MIN,MAX (at least 1), got {a.scan_views!r}")
    res = evaluate_completion(a.category, Path(a.data), a.weights, views, a.limit, a.device, a.seed,
                              n_metric=a.metric_points, resolution=a.resolution, split=a.split, scan_views=scan,
                              noise=a.noise)
    write_json(res, a.json)
    print(f"{res['category']} completion on {res['n_shapes']} shapes ({res['seconds']} s): "
          "IoU / CD x1e-3 / NC per view count")
    for m in COMPLETION_MODES:
        print(format_row({"variant": m, "views": res["modes"][m]}))
    return 0


def _eval_table(a) -> int:
    from .evaluate import first_view_grid, format_row

    if a.grid and a.by_subtype:
        raise ValueError("eval-table: --grid and --by-subtype do not combine (a grid is one run per first view; "
                         "give each viewpoint's file to --by-subtype alone)")
    results = [_read_eval_json(f) for f in a.files]
    if a.by_subtype:
        from .evaluate import split_by_subtype

        try:
            results = [sub for res in results for sub in split_by_subtype(res, a.data)]
        except (ValueError, OSError) as e:
            raise SystemExit(f"eval-table --by-subtype: {e}") from e
    if a.grid:
        print(first_view_grid(results, a.grid))
        return 0

    try:
        views = sorted({k for res in results for k in res["views"]}, key=int)   # the columns: every file's view counts
        rows = [format_row(res, views).replace(f"| {res['variant']} |", f"| {res['variant']} | {res['n_shapes']} |", 1)
                for res in results]
    except (KeyError, TypeError, ValueError, AttributeError) as e:
        raise _malformed(a.files, e) from e
    print("| variant | n | " + " | ".join(f"{m} ({k} view{'s' if k != '1' else ''})" for k in views
                                          for m in ("IoU", "CD x1e-3", "NC")) + " |")
    print("|---|---|" + "---|" * (3 * len(views)))
    print("\n".join(rows))
    return 0


def _eval_compare(a) -> int:
    from .evaluate import paired_difference

    pair = [_read_eval_json(f, ("views", "per_shape")) for f in (a.a, a.b)]
    cats = [r.get("category") for r in pair]
    if None not in cats and cats[0] != cats[1]:
        raise ValueError(f"{a.a} holds {cats[0]} results and {a.b} {cats[1]} ones: a paired comparison needs "
                         "the same test shapes (evaluate both on one dataset)")
    try:
        ids = [{r["id"] for r in res["per_shape"]} for res in pair]
        res = paired_difference(*pair)
    except (KeyError, TypeError, AttributeError) as e:
        raise _malformed((a.a, a.b), e) from e
    common = len(ids[0] & ids[1])
    if not common:
        raise ValueError(f"{a.a} ({len(ids[0])} shapes) and {a.b} ({len(ids[1])}) share no shape: a paired "
                         "comparison needs results on the same test shapes (the same --data and split)")
    if not res:
        raise SystemExit(f"{a.a} and {a.b} share no view count")
    print(f"B - A, B = {a.b}, A = {a.a}, paired over the {common} shapes both hold "
          f"(A has {len(ids[0])}, B {len(ids[1])}; CD x1e-3)")
    print(f"{'views':<6}{'metric':<7}{'mean':>9}{'95% interval':>22}  {'n':>4}  verdict")
    for k, ms in res.items():
        for m, r in ms.items():
            f = 1e3 if m == "cd" else 1.0
            if r["n"] < 2:
                verdict = "too few shapes"
            else:
                verdict = "within noise" if r["within_noise"] else ("B higher" if r["mean"] > 0 else "B lower")
            print(f"{k:<6}{m:<7}{r['mean'] * f:>9.4f}   [{r['lo'] * f:>8.4f}, {r['hi'] * f:>8.4f}]  {r['n']:>4}  {verdict}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ga-sketching", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = p.add_subparsers(dest="command", required=True)

    data = sub.add_parser("data", help="build, import and inspect datasets").add_subparsers(dest="data_cmd", required=True)
    b = data.add_parser("build", help="generate procedural shapes with their 120 views and occupancy samples")
    b.add_argument("--category", choices=CATEGORIES, required=True)
    b.add_argument("--count", type=int_at_least(1), required=True)
    b.add_argument("--out", required=True)
    b.add_argument("--seed", type=int_at_least(0), default=0)
    b.add_argument("--workers", type=int_at_least(0), default=2)
    b.add_argument("--split", choices=("auto", "train", "val", "test"), default="auto",
                   help="auto: 80/10/10 by a hash of the shape id")
    b.set_defaults(func=_data_build)

    i = data.add_parser("import", help="import real meshes (OBJ/OFF/PLY/STL), made watertight")
    i.add_argument("--category", choices=CATEGORIES, required=True)
    i.add_argument("--meshes", required=True)
    i.add_argument("--out", required=True)
    i.add_argument("--up", choices=("y", "z"), default="y")
    i.add_argument("--split", choices=("test", "train", "auto"), default="test")
    i.add_argument("--workers", type=int_at_least(0), default=2)
    far = i.add_mutually_exclusive_group()
    far.add_argument("--keep-outliers", action="store_true",
                     help="import a mesh with a few vertices far outside the rest (a stray triangle, a broken "
                     "coordinate) as it is, shrunk with them, instead of failing it with the reason")
    far.add_argument("--drop-outliers", action="store_true",
                     help="import such a mesh without them (and their faces), as File > Open mesh does")
    i.set_defaults(func=_data_import)

    rs = data.add_parser("resample", help="a copy of a dataset with its occupancy samples drawn again (tighter near "
                         "the surface), the meshes and views hard-linked")
    rs.add_argument("--data", required=True, help="the dataset to relabel")
    rs.add_argument("--out", required=True, help="the new dataset folder (resumable)")
    rs.add_argument("--tight-frac", type=float_in(0.0, 1.0), required=True,
                    help="fraction of the near-surface half drawn at --tight-sigma instead of 0.015")
    rs.add_argument("--tight-sigma", type=float_in(0.0, above=True), default=None, help="default 0.004 (occupancy.TIGHT_SIGMA)")
    rs.set_defaults(func=_data_resample)
    ck = data.add_parser("check-import", help="watertighting quality per mesh file (occupancy agreement, surface distance)")
    ck.add_argument("files", nargs="+")
    ck.add_argument("--up", choices=("y", "z"), default="y")
    ck.set_defaults(func=_data_check_import)

    s = data.add_parser("sheet", help="contact sheet PNG of generated shapes (shaded and sketch)")
    s.add_argument("--category", choices=CATEGORIES, required=True)
    s.add_argument("--count", type=int_at_least(1), default=64)
    s.add_argument("--seed", type=int_at_least(0), default=0)
    s.add_argument("--out", required=True)
    s.set_defaults(func=_data_sheet)

    c = data.add_parser("compare", help="sketches of generated and imported shapes at the same views")
    c.add_argument("--category", choices=CATEGORIES, required=True)
    c.add_argument("--imported", required=True, help="a folder made by data import")
    c.add_argument("--count", type=int_at_least(1), default=4)
    c.add_argument("--seed", type=int_at_least(0), default=0)
    c.add_argument("--views", nargs="+", type=_az_el, default=["30,15", "120,30", "270,0", "210,45"],
                   help="AZ,EL views in degrees")
    c.add_argument("--out", required=True)
    c.set_defaults(func=_data_compare)

    sh = sub.add_parser("shadows", help="make the shadow backdrops of a category (120 grid views)")
    sh.add_argument("--category", choices=CATEGORIES, required=True)
    sh.add_argument("--count", type=int_at_least(1), default=48)
    sh.add_argument("--seed", type=int_at_least(0), default=7)
    sh.add_argument("--out", required=True)
    sh.set_defaults(func=_shadows)
    t = sub.add_parser("train", help="train the networks of one category, stage by stage (resumable)")
    t.add_argument("--category", choices=CATEGORIES, required=True)
    t.add_argument("--data", nargs="+", required=True, help="dataset folders (their train split)")
    t.add_argument("--out", required=True, help="run folder (model.pt, loss logs); rerun to resume")
    t.add_argument("--stages", default="s2d,s2d_ref,single,agg")
    t.add_argument("--steps", type=_step_counts, default="3000,1500,6000,2000", help="steps per stage, same order")
    t.add_argument("--variant", default=None, help="ours, no-dp, avg, updater, pifu")
    t.add_argument("--net", type=_json_object, default=None, help="JSON NetConfig overrides")
    t.add_argument("--batch", type=int_at_least(1), default=4)
    t.add_argument("--lr", type=float_in(0.0, above=True), default=1e-4)
    t.add_argument("--first-views", choices=("informative", "all"), default="informative",
                   help="views of the single-view stage: the protocol's informative first views, or the whole grid")
    t.add_argument("--single-depth", choices=("predicted", "true"), default="predicted",
                   help="depth lifted by the single-view stage: t's (the paper's) or the true one (an oracle)")
    t.add_argument("--stroke-aug", type=float_in(0.0, 1.0), default=0.0, metavar="P",
                   help="probability of redrawing a training sketch with a uniform 1-3 px pen (the app's strokes)")
    t.add_argument("--pos-weight", type=float_in(0.0, above=True), default=1.0, metavar="W",
                   help="weight of inside points in the occupancy BCE (1: the paper's plain BCE)")
    t.add_argument("--bn-calibration", type=int_at_least(0), default=100, metavar="N",
                   help="recompute Sketch2Depth's BatchNorm statistics over N batches after its stages (0: off)")
    t.add_argument("--lr-min", type=float_in(0.0), default=None,
                   help="cosine-decay every stage's learning rate from --lr to this value")
    t.add_argument("--points", type=int_at_least(1), default=5000)
    t.add_argument("--fp32", action="store_true", help="no bf16 autocast")
    t.add_argument("--device", default=None)
    t.add_argument("--workers", type=int_at_least(0), default=0)
    t.add_argument("--seed", type=int_at_least(0), default=0)
    t.add_argument("--ckpt-every", type=float_in(0.0), default=300.0, help="seconds between checkpoints")
    t.add_argument("--threads", type=int_at_least(0), default=0, help="torch threads (0: default; 1 on a busy machine)")
    t.add_argument("--init-from", default=None, metavar="PATH",
                   help="start a new run from these weights (a run folder, its model.pt, or a weights bundle); "
                   "a sketch-only model can seed a completion model (--net '{\"lift_extra_channels\": 1}')")
    t.add_argument("--init-modules", default=None, metavar="NAMES",
                   help="with --init-from: copy only these parts (s2d_first, s2d_ref, lifting, agg, ifnet; "
                   "comma-separated), e.g. a from-scratch single-view network on the bundled Sketch2Depth")
    t.set_defaults(func=_train)

    x = sub.add_parser("export-weights", help="bundle a training run as app weights (int8 kernels, fp16 for the rest)")
    x.add_argument("--run", required=True)
    x.add_argument("--out", required=True)
    x.add_argument("--description", default=None, help="JSON file describing the training data")
    x.add_argument("--later-depth", choices=("reference", "sketch", "silhouette"), default=None,
                   help="the bundle's default later-view depth (NetConfig.later_depth), where it differs "
                        "from the mode the run trained with")
    x.set_defaults(func=_export)

    wi = sub.add_parser("weights", help="what a weights file holds: sha256, format, network, training data "
                        "and recipe (default: every category's bundled file)")
    wi.add_argument("weights", nargs="*", metavar="CATEGORY|PATH",
                    help="a category (its bundled file) or a weights file; none: every category")
    wi.add_argument("--json", action="store_true", help="print the entries as JSON")
    wi.set_defaults(func=_weights_info)

    e = sub.add_parser("eval", help="evaluate a variant with the paper's protocol and metrics")
    e.add_argument("--category", choices=CATEGORIES, required=True)
    e.add_argument("--data", required=True)
    e.add_argument("--views", type=_view_counts, default="1,2,3")
    e.add_argument("--variant", choices=("ours", "no-dp", "avg", "updater", "pifu", "visual-hull"), default="ours")
    e.add_argument("--weights", default=None, help="a weights bundle (default: the bundled one)")
    e.add_argument("--json", required=True)
    e.add_argument("--limit", type=int_at_least(1), default=None, help="only the first N shapes")
    e.add_argument("--subtype", default=None, help="only the shapes of this generator sub-type (info.json)")
    e.add_argument("--ids", default=None, help="only these shapes, comma-separated ids")
    e.add_argument("--seed", type=int_at_least(0), default=0)
    e.add_argument("--first-view", type=_az_el, default=None, help="AZ,EL: fix the first view (Table 1)")
    e.add_argument("--split", default="test")
    e.add_argument("--later-depth", choices=("reference", "sketch", "silhouette"), default=None,
                   help="Sketch2Depth on later views: t* with the depth rendered from the current shape "
                        "(the paper), t alone, or t's silhouette with t*'s depths (ours, avg, updater; "
                        "default: the weights' own, NetConfig.later_depth)")
    e.add_argument("--metric-points", type=int_at_least(1), default=100_000,
                   help="uniform points for IoU and surface samples for CD/NC (protocol: 100k)")
    e.add_argument("--mirror", choices=MIRRORS, default=None,
                   help="mirror symmetry about x = 0 (Session.mirror, the app's Mirror setting; pifu: the same "
                        "extraction; visual-hull: each sketch carves its mirror image too); default: off, "
                        "the paper's method")
    e.add_argument("--shard", default=None, metavar="K/N",
                   help="only every N-th shape from the K-th, so that N processes share the cores; "
                        "eval-merge joins the N files")
    e.add_argument("--device", default=None)
    e.set_defaults(func=_eval)

    em = sub.add_parser("eval-merge", help="join the JSON files of eval --shard 1/N ... N/N into one")
    em.add_argument("files", nargs="+")
    em.add_argument("--json", required=True, help="the merged file")
    em.set_defaults(func=_eval_merge)

    fg = sub.add_parser("figure", help="qualitative PNG: protocol sketches -> meshes after 1/2/3 views, and truth")
    fg.add_argument("--category", choices=CATEGORIES, required=True)
    fg.add_argument("--data", required=True)
    fg.add_argument("--out", required=True)
    fg.add_argument("--variant", choices=("ours", "no-dp", "avg", "updater", "pifu", "visual-hull"), default="ours")
    fg.add_argument("--weights", default=None)
    fg.add_argument("--limit", type=int_at_least(1), default=6, help="test shapes (rows)")
    fg.add_argument("--subtype", default=None, help="only the shapes of this generator sub-type (info.json)")
    fg.add_argument("--ids", default=None, help="only these shapes, comma-separated ids")
    fg.add_argument("--device", default=None)
    fg.set_defaults(func=_figure)

    ec = sub.add_parser("eval-completion", help="sketch-guided point-cloud completion: sketch+cloud, sketch "
                        "only and cloud only on simulated partial scans (completion weights)")
    ec.add_argument("--category", choices=CATEGORIES, required=True)
    ec.add_argument("--data", required=True)
    ec.add_argument("--weights", required=True, help="completion weights (trained with lift_extra_channels 1)")
    ec.add_argument("--views", type=_view_counts, default="1,2")
    ec.add_argument("--scan-views", type=_view_counts, default="1,2", help="N or MIN,MAX grid views scanned per shape (not the "
                    "sketch views)")
    ec.add_argument("--noise", type=float_in(0.0), default=0.005, help="standard deviation of the scan noise")
    ec.add_argument("--json", required=True)
    ec.add_argument("--limit", type=int_at_least(1), default=None)
    ec.add_argument("--seed", type=int_at_least(0), default=0)
    ec.add_argument("--split", default="test")
    ec.add_argument("--resolution", type=int, default=128, help="marching-cubes resolution")
    ec.add_argument("--metric-points", type=int_at_least(1), default=100_000)
    ec.add_argument("--device", default=None)
    ec.set_defaults(func=_eval_completion)

    et = sub.add_parser("eval-table", help="markdown rows of eval JSON files (for RESULTS.md)")
    et.add_argument("files", nargs="+")
    et.add_argument("--grid", choices=("iou", "cd", "nc"), default=None,
                    help="Table 1 layout: single-view METRIC by fixed first view (elevation x azimuth)")
    et.add_argument("--by-subtype", action="store_true",
                    help="a row per generator sub-type of each file (the shapes' info.json), means over its shapes")
    et.add_argument("--data", default=None,
                    help="with --by-subtype: the dataset the files were measured on (default: each file's own)")
    et.set_defaults(func=_eval_table)

    ep = sub.add_parser("eval-compare", help="paired B - A differences of two eval JSON files, with 95 %% intervals "
                        "(is a rerun within noise?)")
    ep.add_argument("a", help="baseline eval JSON")
    ep.add_argument("b", help="eval JSON compared with it")
    ep.set_defaults(func=_eval_compare)

    from .engine_cli import add_commands

    add_commands(sub)  # reconstruct, bench
    from .recording_cli import add_commands as add_recording_commands

    add_recording_commands(sub)  # session replay, study report
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        rc = int(args.func(args) or 0)
        sys.stdout.flush()  # here, where a closed pipe is caught (at exit Python would print a traceback)
        return rc
    except BrokenPipeError:  # `ga-sketching eval-table ... | head`: the reader has what it wanted
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 141  # as a shell reports a command ended by SIGPIPE
    except (ValueError, FileNotFoundError, RuntimeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: files are written atomically, so nothing is left half-written
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
