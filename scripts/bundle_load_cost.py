"""What one read of a weights bundle costs: the ``load_bundle`` that ``eval``, ``eval-completion`` and ``figure``
made only for their other-category notice, next to the ``load_model`` that does the work (read, build the network,
load the state dict), in the same run.

    .venv/bin/python scripts/bundle_load_cost.py [--repeats 7] [--weights PATH_OR_CATEGORY ...]

Medians of ``--repeats`` after one untimed warm-up, per bundle (default: every bundled category's), one thread.
"""

from __future__ import annotations

import argparse
import statistics
import time


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--repeats", type=int, default=7)
    p.add_argument("--weights", nargs="*")
    a = p.parse_args()

    import torch

    from model import weights as W

    torch.set_num_threads(1)
    items = a.weights or [c for c in W.REGISTRY if W.weights_path(c).exists()]

    def median_time(fn) -> float:
        fn()
        out = []
        for _ in range(a.repeats):
            t = time.perf_counter()
            fn()
            out.append(time.perf_counter() - t)
        return statistics.median(out)

    for item in items:
        path = W._bundle_path(item)
        t_bundle = median_time(lambda p=path: W.load_bundle(p))
        t_model = median_time(lambda p=path: W.load_model(p, "cpu"))
        print(f"{path.name} ({path.stat().st_size / 1e6:.1f} MB): load_bundle {t_bundle * 1e3:.0f} ms, "
              f"load_model {t_model * 1e3:.0f} ms: the notice's extra read adds "
              f"{100 * t_bundle / t_model:.0f} % to the command's weights loading")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
