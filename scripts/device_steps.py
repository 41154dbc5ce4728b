"""Size a training recipe's steps to a time budget from a short calibration run (scripts/device_train.sh).

    python scripts/device_steps.py CALIB_RUN CALIB_AGG_RUN SECONDS STEPS MORE_AGG [--max-factor F]

CALIB_RUN holds the stage CSVs (s2d.csv, s2d_ref.csv, single.csv, agg.csv) of a run of the four stages with a
few steps each, CALIB_AGG_RUN the agg.csv of the second agg stage's run (or the same folder: its agg.csv is then
used for both); STEPS is the recipe's four stage step counts (a,b,c,d), MORE_AGG its second agg stage's steps.
Each stage's seconds per step are read off its CSV between its first logged row and its last (so the first
steps' start-up, cuDNN's choice of kernels and the loader's workers starting, counts only in the first row),
then every stage's steps are multiplied by one factor so that the stages' sum fills SECONDS. Prints one line,
``STEPS MORE_AGG FACTOR SECONDS_PER_STEP...``, for the shell to read, e.g. ``4800,3200,4800,1600 1600 4.0 ...``.
The factor is at most --max-factor (default 50) and is not rounded up to 1: a slow machine gets fewer steps
than the recipe, and says so (the factor printed).
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

STAGES = ("s2d", "s2d_ref", "single", "agg")


def seconds_per_step(csv_path: Path) -> float:
    """Seconds per step between a stage CSV's first and last rows (``step,seconds,...``)."""
    if not csv_path.is_file():
        raise ValueError(f"{csv_path}: no such stage log (did the calibration run train this stage?)")
    with open(csv_path, newline="") as f:
        rows = [(int(r["step"]), float(r["seconds"])) for r in csv.DictReader(f)]
    if len(rows) < 2 or rows[-1][0] <= rows[0][0]:
        raise ValueError(f"{csv_path}: needs two logged rows at different steps, has {len(rows)} "
                         f"(give the calibration more steps than the log interval)")
    (s0, t0), (s1, t1) = rows[0], rows[-1]
    return max(t1 - t0, 1e-6) / (s1 - s0)


def size(calib: Path, calib_agg: Path, seconds: float, steps: list[int], more_agg: int,
         max_factor: float = 50.0) -> tuple[list[int], int, float, list[float]]:
    """The recipe's steps times one factor so that the calibrated stage costs sum to ``seconds``."""
    if len(steps) != 4 or min(steps) < 1 or more_agg < 0:
        raise ValueError(f"steps are four positive counts and more_agg >= 0, got {steps}, {more_agg}")
    if seconds <= 0:
        raise ValueError(f"no time left to train ({seconds:.0f} s)")
    per = [seconds_per_step(calib / f"{s}.csv") for s in STAGES]
    per_agg = seconds_per_step(calib_agg / "agg.csv") if more_agg else 0.0
    cost = sum(n * c for n, c in zip(steps, per)) + more_agg * per_agg
    factor = min(seconds / cost, max_factor)
    scaled = [max(1, round(n * factor)) for n in steps]
    scaled_agg = round(more_agg * factor) if more_agg else 0
    return scaled, scaled_agg, factor, per + ([per_agg] if more_agg else [])


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("calib", type=Path)
    p.add_argument("calib_agg", type=Path)
    p.add_argument("seconds", type=float)
    p.add_argument("steps")
    p.add_argument("more_agg", type=int)
    p.add_argument("--max-factor", type=float, default=50.0)
    a = p.parse_args(argv)
    try:
        steps = [int(v) for v in a.steps.split(",")]
        scaled, agg, factor, per = size(a.calib, a.calib_agg, a.seconds, steps, a.more_agg, a.max_factor)
    except ValueError as e:
        print(f"device_steps.py: {e}", file=sys.stderr)
        return 2
    print(",".join(map(str, scaled)), agg, f"{factor:.3f}", *(f"{c:.4f}" for c in per))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
