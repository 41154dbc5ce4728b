"""Run-time configuration shared by the CLI, training and the app: device and precision.

The device is never written in code: it comes from ``--device`` on the command line or the
``GA_SKETCHING_DEVICE`` environment variable, and defaults to the CPU. ``"auto"`` picks CUDA when
present. Library code logs through ``logging.getLogger(__name__)``; only entry points configure
handlers.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import torch

DEFAULT_DEVICE = "cpu"
ENV_DEVICE = "GA_SKETCHING_DEVICE"


@dataclass(frozen=True)
class RuntimeConfig:
    """Where and how inference and training run."""

    device: str = DEFAULT_DEVICE
    """'cpu', 'cuda', 'cuda:N' or 'auto' (CUDA when present, else CPU)."""
    bf16: bool = True
    """Use bfloat16 autocast where the hardware runs it natively (AMX/AVX512-BF16 CPUs, CUDA;
    detected by ``model.nets.common.bf16_available``)."""
    threads: int = 0
    """torch intra-op threads; 0 keeps torch's default (all cores)."""


def resolve_device(name: str | torch.device | None = None) -> torch.device:
    """Turn a configured device name (or ``$GA_SKETCHING_DEVICE``, or the CPU default) into a
    ``torch.device``. Asking for CUDA on a machine without it is a clear error."""
    if isinstance(name, torch.device):
        name = str(name)
    name = (name or os.environ.get(ENV_DEVICE) or DEFAULT_DEVICE).strip().lower()
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else DEFAULT_DEVICE)
    if not re.fullmatch(DEVICE_NAME, name):
        raise RuntimeError(f"unknown device {name!r}: use cpu, cuda, cuda:N or auto")
    dev = torch.device(name)
    if dev.type == "cuda" and not torch.cuda.is_available():
        raise RuntimeError(f"device {name!r} was asked for, but this torch build sees no CUDA device")
    return dev


def cuda_devices() -> list[tuple[str, str]]:
    """The CUDA devices this torch build sees, as ``(device name, label)``, e.g.
    ``("cuda:0", "cuda:0: NVIDIA H100 80GB HBM3")``; empty without CUDA (a CPU-only build)."""
    if not torch.cuda.is_available():
        return []
    return [(f"cuda:{i}", f"cuda:{i}: {torch.cuda.get_device_name(i)}") for i in range(torch.cuda.device_count())]


DEVICE_NAME = r"cpu|auto|cuda(:\d+)?"
"""The device names a configuration may give (``resolve_device``), as a regular expression."""
