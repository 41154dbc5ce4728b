"""Thin parts drawn as one line or as their outline: what the chair model makes of each.

    .venv/bin/python scripts/thin_parts_check.py [--weights PATH] [--views 30,15;60,15;330,15;300,30]
        [--mirror mean|off] [--png docs/thin_parts_chair.png] [--json OUT]

The README screenshot's wireframe chair (``app.screenshot.wireframe_chair``: seat, back, a
cross-bar and four legs) drawn as the app draws pen strokes (``app.sketch``), with each leg as a
single line, as its outline (a square post of side ``app.screenshot.LEG_SIDE`` seen from the
view), and as one stroke of the app's bar tool along that single line, and generated from one view with the chair
weights (default: the bundled ones). Per view and leg style it prints the mesh's volume and the
fraction of a box under the seat, between the legs (x, z in [-0.15, 0.15], y in [-0.35, -0.10]),
that the mesh fills: a chair on four thin legs leaves that box empty, a solid base fills it.
``--mirror``: the session's mirror symmetry (default: the app's for chairs, ``extract.MIRROR_DEFAULT``).
``--png`` writes a figure: a row per view, each style's sketch and mesh side by side.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

STYLES = ("single", "outlined", "bar")
"""How the legs are drawn: one pen line each, their outline in pen lines, or one stroke each of the
app's bar tool (its line, drawn as a band's outline)."""


def under_seat_fill(mesh, n: int = 16) -> float:
    """Fraction of an n^3 grid of the box under the seat, between the legs, inside ``mesh``."""
    axes = (np.linspace(-0.15, 0.15, n), np.linspace(-0.35, -0.10, n), np.linspace(-0.15, 0.15, n))
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    return float(mesh.contains(pts).mean())


def sketch_of(view, legs: str) -> np.ndarray:
    """The wireframe chair at ``view`` as the image the app sends the engine (``Sketch.engine_image``)."""
    from app.screenshot import wireframe_chair
    from app.sketch import BAR_PX, PEN_MIN_PX, SIZE, Sketch, Stroke, Tool

    sk = Sketch()
    for i, poly in enumerate(wireframe_chair(view, "single" if legs == "bar" else legs)):
        bar = legs == "bar" and i >= 4  # the four legs, after seat, front edge, back and bar
        sk = sk.add(Stroke(Tool.BAR, (poly[0], poly[-1]), BAR_PX / SIZE) if bar
                    else Stroke(Tool.PEN, tuple(poly), PEN_MIN_PX / SIZE))
    return sk.engine_image("chair")


def figure(rows: list[dict], sketches: list[np.ndarray], meshes, path: Path) -> None:
    """One row per view: for each leg style, the sketch and the mesh beside it."""
    import cv2
    import pyvista as pv

    shots = []
    plotter = pv.Plotter(off_screen=True, window_size=(256, 256))
    plotter.set_background("white")
    for mesh in meshes:
        plotter.clear_actors()
        plotter.add_mesh(pv.wrap(mesh), color="lightsteelblue", smooth_shading=True)
        plotter.camera_position = [(0.95, 0.55, 1.65), (0, 0, 0), (0, 1, 0)]
        shots.append(np.asarray(plotter.screenshot(return_img=True))[..., :3].copy())
    plotter.close()
    tiles = []
    for r, sk, shot in zip(rows, sketches, shots):
        tile = np.concatenate([np.repeat(((1 - sk) * 255).astype(np.uint8)[..., None], 3, 2), shot], 1)
        tile = np.ascontiguousarray(tile)
        txt = f"{r['view'][0]:g},{r['view'][1]:g}  {r['legs']} legs: under-seat fill {r['under_seat_fill']:.2f}"
        cv2.putText(tile, txt, (6, 248), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (200, 0, 0), 1, cv2.LINE_AA)
        tiles.append(tile)
    k = len(STYLES)
    img = np.concatenate([np.concatenate(tiles[i:i + k], 1) for i in range(0, len(tiles), k)], 0)
    path.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(path), cv2.cvtColor(img, cv2.COLOR_RGB2BGR))


def main(argv: list[str] | None = None) -> None:
    import torch

    from model.cameras import View
    from model.extract import MIRROR_DEFAULT, MIRRORS
    from model.session import Session
    from model.weights import load_model

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", default=None, help="chair weights (default: the bundled ones)")
    ap.add_argument("--views", default="30,15;60,15;330,15;300,30", help="first views AZ,EL;AZ,EL;...")
    ap.add_argument("--resolution", type=int, default=128)
    ap.add_argument("--mirror", choices=MIRRORS + ("off",), default=MIRROR_DEFAULT.get("chair") or "off",
                    help="mirror symmetry about x = 0 (default: the app's for chairs)")
    ap.add_argument("--png", type=Path, default=None, help="write a figure (a row per view: each style's sketch and mesh)")
    ap.add_argument("--json", type=Path, default=None, help="write the rows as JSON")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    model = load_model(args.weights)[0] if args.weights else None
    session = Session("chair", model=model, resolution=args.resolution)
    session.mirror = None if args.mirror == "off" else args.mirror
    rows, sketches, meshes = [], [], []
    for v in args.views.split(";"):
        view = View(*(float(x) for x in v.split(",")))
        for legs in STYLES:
            img = sketch_of(view, legs)
            session.reset()
            mesh = session.generate(img, view).mesh
            row = {"view": list(view.as_tuple()), "legs": legs, "volume": float(mesh.volume) if mesh.is_volume else None,
                   "under_seat_fill": under_seat_fill(mesh), "faces": int(len(mesh.faces))}
            rows.append(row)
            sketches.append(img)
            meshes.append(mesh)
            vol = "n/a" if row["volume"] is None else f"{row['volume']:.4f}"
            print(f"view {v:>7}  legs {legs:<8}  volume {vol}  under-seat fill {row['under_seat_fill']:.2f}", flush=True)
    for legs in STYLES:
        f = [r["under_seat_fill"] for r in rows if r["legs"] == legs]
        print(f"mean under-seat fill, {legs} legs: {np.mean(f):.2f} over {len(f)} views")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps({"weights": args.weights or "bundled", "mirror": session.mirror, "rows": rows},
                                        indent=1))
    if args.png:
        figure(rows, sketches, meshes, args.png)
        print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
