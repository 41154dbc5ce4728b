"""The headless command line: ``ga-sketching <command> ...``.

The console script ``ga-sketching`` (``app.cli``) adds the ``app`` command, which starts the
desktop window, and hands every other command to ``main`` here, so the headless tools never
import Qt.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

CATEGORIES = ("chair", "airplane")


def _data_build(a) -> int:
    from .data.build import build

    s = build(a.category, a.count, Path(a.out), seed=a.seed, workers=a.workers, split=a.split)
    _print_summary(s)
    return 0 if s["made"] + s["skipped"] > 0 else 1


def _data_import(a) -> int:
    from .data.build import import_meshes

    s = import_meshes(a.category, Path(a.meshes), Path(a.out), up=a.up, split=a.split, workers=a.workers)
    _print_summary(s)
    return 0 if s["made"] + s["skipped"] > 0 else 1


def _print_summary(s: dict) -> None:
    for sid, why in sorted(s["failures"].items()):
        print(f"FAILED {sid}: {why}")
    print(f"made {s['made']} shapes, skipped {s['skipped']} already complete, failed {s['failed']}; "
          f"{s['seconds']} s, throughput {s['shapes_per_minute']} shapes/min; splits {s['splits']}")


def _data_sheet(a) -> int:
    import cv2

    from .sheets import contact_sheet

    img = contact_sheet(a.category, a.count, seed=a.seed)
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(a.out, img)
    print(f"wrote {a.out} ({a.count} {a.category} shapes, shaded | sketch at az 30, el 20)")
    return 0


def _data_compare(a) -> int:
    import cv2

    from .cameras import View
    from .data import store
    from .shapes import generate
    from .sheets import compare_sheet

    views = [View(*map(float, v.split(","))) for v in a.views]
    gen = [generate(a.category, 1_000_003 * a.seed + i)[0] for i in range(a.count)]
    root = Path(a.imported)
    ids = sorted(p.name for p in (root / "shapes").iterdir() if store.is_complete(root, p.name))[: a.count]
    real = [store.load_mesh(root, i) for i in ids]
    img = compare_sheet(gen, real, views)
    cv2.imwrite(a.out, img)
    print(f"wrote {a.out}: rows 1-{len(gen)} generated, rows {len(gen) + 1}-{len(gen) + len(real)} imported ({', '.join(ids)})")
    return 0


def _shadows(a) -> int:
    from .sheets import make_shadows

    paths = make_shadows(a.category, a.count, Path(a.out), seed=a.seed)
    total = sum(p.stat().st_size for p in paths)
    print(f"wrote {len(paths)} shadow images to {a.out} ({total / 1e6:.2f} MB)")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="ga-sketching", description=__doc__.splitlines()[0])
    p.add_argument("-v", "--verbose", action="store_true", help="log more")
    sub = p.add_subparsers(dest="command", required=True)

    data = sub.add_parser("data", help="build, import and inspect datasets").add_subparsers(dest="data_cmd", required=True)
    b = data.add_parser("build", help="generate procedural shapes with their 120 views and occupancy samples")
    b.add_argument("--category", choices=CATEGORIES, required=True)
    b.add_argument("--count", type=int, required=True)
    b.add_argument("--out", required=True)
    b.add_argument("--seed", type=int, default=0)
    b.add_argument("--workers", type=int, default=2)
    b.add_argument("--split", choices=("auto", "train", "val", "test"), default="auto",
                   help="auto: 80/10/10 by a hash of the shape id")
    b.set_defaults(func=_data_build)

    i = data.add_parser("import", help="import real meshes (OBJ/OFF/PLY/STL), made watertight")
    i.add_argument("--category", choices=CATEGORIES, required=True)
    i.add_argument("--meshes", required=True)
    i.add_argument("--out", required=True)
    i.add_argument("--up", choices=("y", "z"), default="y")
    i.add_argument("--split", choices=("test", "train", "auto"), default="test")
    i.add_argument("--workers", type=int, default=2)
    i.set_defaults(func=_data_import)

    s = data.add_parser("sheet", help="contact sheet PNG of generated shapes (shaded and sketch)")
    s.add_argument("--category", choices=CATEGORIES, required=True)
    s.add_argument("--count", type=int, default=64)
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--out", required=True)
    s.set_defaults(func=_data_sheet)

    c = data.add_parser("compare", help="sketches of generated and imported shapes at the same views")
    c.add_argument("--category", choices=CATEGORIES, required=True)
    c.add_argument("--imported", required=True, help="a folder made by data import")
    c.add_argument("--count", type=int, default=4)
    c.add_argument("--seed", type=int, default=0)
    c.add_argument("--views", nargs="+", default=["30,15", "120,30", "270,0", "210,45"])
    c.add_argument("--out", required=True)
    c.set_defaults(func=_data_compare)

    sh = sub.add_parser("shadows", help="make the shadow backdrops of a category (120 grid views)")
    sh.add_argument("--category", choices=CATEGORIES, required=True)
    sh.add_argument("--count", type=int, default=48)
    sh.add_argument("--seed", type=int, default=7)
    sh.add_argument("--out", required=True)
    sh.set_defaults(func=_shadows)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    try:
        return int(args.func(args) or 0)
    except (ValueError, FileNotFoundError, RuntimeError, OSError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


def dump_json(obj, path: str) -> None:
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_text(json.dumps(obj, indent=1))


if __name__ == "__main__":
    sys.exit(main())
