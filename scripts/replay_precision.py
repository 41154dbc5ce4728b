"""Does a session recorded under bf16 autocast replay on a CPU without native bf16?

    .venv/bin/python scripts/replay_precision.py [--seeds 1005,1011] [--category chair] [--out DIR] [--json OUT]

A study recorded on a machine with AMX (or a GPU) runs its steps under bf16 autocast and records
that (``engine.bf16``); ``session replay`` on a CPU without native bf16 runs them in fp32. Per
procedural shape ``generate(category, seed)`` this records a two-step session with the bundled
weights, the first sketch at az 30 el 15 and a refine at az 300 el 15 (the shape's own
training-style sketches), under bf16 autocast: forced on where the CPU lacks native bf16, so
emulated there (several minutes a step on 2 cores); then it replays the file with
``model.recording.replay`` in this CPU's own precision and prints each step's IoU of the replayed
mesh against the recorded one, and the threshold and verdict the replay gave. On a CPU with native
bf16 the replay runs bf16 too, so the same run is the same-precision check.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import torch  # noqa: E402

import model.nets.common as common  # noqa: E402
from model.cameras import View  # noqa: E402
from model.lines import sketch_of  # noqa: E402
from model.recording import Recorder, engine_settings, replay, weights_identity  # noqa: E402
from model.render import Renderer  # noqa: E402
from model.session import Session  # noqa: E402
from model.shapes import generate  # noqa: E402
from model.weights import load_model, weights_path  # noqa: E402

VIEWS = (View(30.0, 15.0), View(300.0, 15.0))


def record_bf16(category: str, seed: int, path: Path) -> dict:
    """Record the two-step session under bf16 autocast (forced on) into ``path``."""
    native = common.cpu_bf16_supported
    common.cpu_bf16_supported = lambda: True  # what bf16_available / autocast_context consult
    try:
        model = load_model(category)[0]
        s = Session(category, model=model)
        assert s.bf16, "bf16 autocast could not be turned on"
        rec = Recorder(category, weights_identity(weights_path(category)), engine_settings(s))
        r = Renderer(generate(category, seed)[0])
        seconds = []
        for v in VIEWS:
            t = time.perf_counter()
            rec.generate(s, sketch_of(r.render(v)), v)
            seconds.append(round(time.perf_counter() - t, 1))
        rec.save(path)
    finally:
        common.cpu_bf16_supported = native
    return {"record_seconds": seconds, "native_bf16": bool(native())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--category", default="chair")
    ap.add_argument("--seeds", default="1005,1011", help="procedural shape seeds, comma-separated")
    ap.add_argument("--out", default="out/replay_precision", help="where the sessions and replays go")
    ap.add_argument("--json", default=None, help="write the figures here too")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args(argv)
    torch.set_num_threads(a.threads)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for seed in (int(x) for x in a.seeds.split(",")):
        sess = out / f"{a.category}_{seed}_bf16"
        info = record_bf16(a.category, seed, sess)
        rep = replay(sess, out / f"{a.category}_{seed}_replayed")
        row = {"seed": seed, **info, "ious": [r["iou"] for r in rep.steps], "threshold": rep.threshold,
               "ok": rep.ok, "notes": rep.notes}
        rows.append(row)
        print(f"{a.category} {seed}: recorded bf16 in {info['record_seconds']} s; replay IoU "
              f"{', '.join(f'{x:.4f}' for x in row['ious'])}; threshold {rep.threshold}, "
              f"{'ok' if rep.ok else 'MISMATCH'}", flush=True)
        for n in rep.notes:
            print(f"  note: {n}")
    ious = [x for r in rows for x in r["ious"]]
    print(f"{len(ious)} steps: IoU min {min(ious):.4f}, mean {sum(ious) / len(ious):.4f}")
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(json.dumps({"category": a.category, "rows": rows}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
