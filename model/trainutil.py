"""Training plumbing shared by every stage: checkpoints as data, resumable loops, loss logs,
and data-parallel set-up (``torchrun``, gloo on CPU, NCCL on CUDA).

A checkpoint is a plain dict of tensors and Python values (``torch.load(weights_only=True)``
reads it): ``{"format", "stage", "step", "modules": {name: state_dict}, "optim": state_dict,
"net_config": dict, "train_config": dict, "history": [...]}``. It is written atomically (temp
file + rename), so an interrupted save leaves the previous checkpoint intact.
"""

from __future__ import annotations

import csv
import gc
import io
import logging
import os
from contextlib import contextmanager
from pathlib import Path

import torch
import torch.distributed as dist

from .config import DEFAULT_DEVICE
from .data.store import atomic_write_bytes

log = logging.getLogger(__name__)

CKPT_FORMAT = 1


def save_checkpoint(path: Path, **payload) -> None:
    buf = io.BytesIO()
    torch.save(dict(payload, format=CKPT_FORMAT), buf)
    atomic_write_bytes(Path(path), buf.getvalue())


def load_checkpoint(path: Path, map_location=None) -> dict:
    """Load a checkpoint safely (``weights_only=True``); a clear error names the file when it is
    missing, unreadable or of another format."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"checkpoint {path} does not exist")
    try:
        ck = torch.load(path, map_location=map_location or DEFAULT_DEVICE, weights_only=True)
    except Exception as e:
        raise ValueError(f"checkpoint {path} is corrupt or not a GA-Sketching checkpoint ({e})") from e
    if not isinstance(ck, dict) or ck.get("format") != CKPT_FORMAT:
        raise ValueError(f"checkpoint {path} has format {ck.get('format') if isinstance(ck, dict) else '?'}; "
                         f"this version reads format {CKPT_FORMAT}")
    return ck


class LossLog:
    """Appends ``step, seconds, <metrics...>`` rows to a CSV and redraws a PNG plot of it."""

    def __init__(self, path: Path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)

    def append(self, row: dict) -> None:
        new = not self.path.exists()
        with open(self.path, "a", newline="") as f:
            w = csv.DictWriter(f, fieldnames=list(row))
            if new:
                w.writeheader()
            w.writerow(row)

    def truncate_after(self, step: int) -> None:
        """Drop the rows past ``step``: a stage resumed from a checkpoint at ``step`` logs them again."""
        rows = self.read()
        keep = [r for r in rows if int(r["step"]) <= step]
        if len(keep) == len(rows):
            return
        if not keep:
            self.path.unlink()
            return
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(keep)
        atomic_write_bytes(self.path, buf.getvalue().encode())

    def read(self) -> list[dict]:
        if not self.path.exists():
            return []
        with open(self.path) as f:
            return list(csv.DictReader(f))

    def plot(self, png: Path | None = None) -> Path | None:
        rows = self.read()
        if len(rows) < 2:
            return None
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        png = Path(png or self.path.with_suffix(".png"))
        keys = [k for k in rows[0] if k not in ("step", "seconds")]
        fig, ax = plt.subplots(figsize=(7, 4))
        steps = [int(r["step"]) for r in rows]
        for k in keys:
            vals = [float(r[k]) for r in rows if r.get(k) not in (None, "")]
            if len(vals) == len(steps):
                ax.plot(steps, vals, label=k)
        ax.set_xlabel("step")
        ax.set_yscale("log")
        ax.legend()
        ax.grid(alpha=0.3)
        ax.set_title(self.path.stem)
        fig.tight_layout()
        fig.savefig(png, dpi=90)
        plt.close(fig)
        return png


# --- data parallel ---------------------------------------------------------------------------

def dist_env() -> tuple[int, int, int]:
    """``(rank, world_size, local_rank)`` from torchrun's environment (single process: 0, 1, 0)."""
    return int(os.environ.get("RANK", 0)), int(os.environ.get("WORLD_SIZE", 1)), int(os.environ.get("LOCAL_RANK", 0))


@contextmanager
def distributed(device: torch.device):
    """Initialise the process group when launched by ``torchrun`` (gloo on CPU, NCCL on CUDA)
    and tear it down afterwards; a no-op for single-process runs."""
    rank, world, _ = dist_env()
    started = False
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("nccl" if device.type == "cuda" else "gloo")
        started = True
    try:
        yield rank, world
    finally:
        if started:
            # DistributedDataParallel wrappers sit in reference cycles; free their reducers (and
            # the work they hold) now, while the process group and the interpreter are alive,
            # not in the interpreter's teardown, where gloo can abort the process
            gc.collect()
            dist.barrier()
            dist.destroy_process_group()


def all_reduce_mean(x: float) -> float:
    if dist.is_available() and dist.is_initialized():
        t = torch.tensor([x], dtype=torch.float64)
        dist.all_reduce(t)
        return float(t.item() / dist.get_world_size())
    return x
