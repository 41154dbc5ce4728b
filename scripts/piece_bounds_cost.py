"""What ``model.session.piece_bounds`` (the mesh's connected pieces: the status bar's size once Export options drop
small pieces) cost the engine job of every step when ``app.engine.shape_state`` ran it for every step (it now runs once
per mesh: in the worker while Export options drop pieces, else when ``ShapeState.pieces`` is read).

    .venv/bin/python scripts/piece_bounds_cost.py [--repeats 5] [--category chair] [--threads 1]

With the bundled weights and the app's job for each step (the step, then ``shape_state``): a first generate
(30, 15) and a next-view generate (120, 15) of generated shape 3's sketches, a scale step (x1.2) and an undo. Each
repeat times the job and then ``piece_bounds`` on the job's mesh, back to back, so that the machine's swings fall
on both; printed are the medians and the median share of the job with ``piece_bounds`` in it (the job as it was:
their sum). Also ``piece_bounds`` on a 256^3 marching-cubes mesh of the same shape (denser than any step's mesh at
the default 128^3) next to a first generate. One untimed warm-up.
"""

from __future__ import annotations

import argparse
import statistics
import time


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=5)
    p.add_argument("--category", default="chair")
    p.add_argument("--threads", type=int, default=1)
    a = p.parse_args()

    import numpy as np
    import torch
    import trimesh
    from skimage.measure import marching_cubes

    from app.engine import shape_state
    from model.cameras import View
    from model.lines import sketch_of
    from model.render import Renderer
    from model.session import Session, piece_bounds
    from model.shapes import generate

    torch.set_num_threads(a.threads)
    shape, _ = generate(a.category, 3)
    v0, v1 = View(30.0, 15.0), View(120.0, 15.0)
    r = Renderer(shape)
    s0, s1 = sketch_of(r.render(v0)), sketch_of(r.render(v1))
    session = Session(a.category)

    def timed(fn):
        t = time.perf_counter()
        out = fn()
        return out, time.perf_counter() - t

    def job(step_fn):  # the app's job on the worker: the step, then its ShapeState
        return timed(lambda: shape_state(session, step_fn()))

    def first():
        session.reset()
        return job(lambda: session.generate(s0, v0))

    def next_view():
        session.reset()
        session.generate(s0, v0)
        return job(lambda: session.generate(s1, v1))

    def scale():
        session.set_scale(1.0)
        return job(lambda: session.set_scale(1.2))

    def undo():
        if not session.can_redo:
            session.set_scale(1.2)
        else:
            session.redo()
        return job(session.undo)

    rows = {}
    for name, fn in (("first generate", first), ("next-view generate", next_view), ("scale step x1.2", scale),
                     ("undo", undo)):
        fn()  # warm-up
        t_job, t_pb, share, faces = [], [], [], 0
        for _ in range(a.repeats):
            st, tj = fn()
            _, tp = timed(lambda m=st.mesh: piece_bounds(m))
            t_job.append(tj)
            t_pb.append(tp)
            share.append(tp / (tj + tp))
            faces = len(st.mesh.faces)
        rows[name] = (statistics.median(t_job), statistics.median(t_pb), statistics.median(share), faces)

    print(f"threads {torch.get_num_threads()}, medians of {a.repeats} (job = the step + shape_state as it is now)")
    for name, (tj, tp, sh, faces) in rows.items():
        print(f"{name:20s} job {tj * 1e3:8.1f} ms, {faces} faces; piece_bounds {tp * 1e3:6.1f} ms = "
              f"{100 * sh:5.1f} % of job + piece_bounds")

    n = 256
    g = (np.arange(n) + 0.5) / n - 0.5
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    occ = shape.contains(pts).reshape(n, n, n).astype(np.float32)
    v, f, _, _ = marching_cubes(occ, 0.5)
    dense = trimesh.Trimesh(v / n - 0.5, f, process=False)
    piece_bounds(dense)
    t_d = statistics.median(timed(lambda: piece_bounds(dense))[1] for _ in range(a.repeats))
    print(f"256^3 marching-cubes mesh of the shape: {len(dense.faces)} faces, piece_bounds {t_d * 1e3:.1f} ms "
          f"({100 * t_d / rows['first generate'][0]:.1f} % of the first generate job above)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
