"""Bundled-weights registry and safe loading.

A bundle is a checkpoint as data: ``{"format": BUNDLE_FORMAT, "kind": "ga-sketching-weights",
"net_config": dict, "state_dict": {name: fp16 tensor}, "quantized": {name: {"q": int8 tensor,
"scale": fp32 tensor}}, "description": dict}``. It is read with ``torch.load(...,
weights_only=True)``. Format 2 stores every weight matrix / kernel of at least ``QUANT_MIN``
elements as int8 with one scale per output channel (a quarter of fp32: the budget for bundled
weights is tight) and the rest (biases, norms, small tensors) as fp16; everything comes back as
fp32 on load. Format 1 (all fp16, no "quantized") is still read. ``REGISTRY`` maps a category to
its file under ``assets/weights/``.
"""

from __future__ import annotations

import io
import json
import logging
import pickle
import warnings
from pathlib import Path

import torch

from .config import DEFAULT_DEVICE, resolve_device
from .data.store import atomic_write_bytes
from .shapes import CATEGORIES

log = logging.getLogger(__name__)

ASSETS = Path(__file__).resolve().parent.parent / "assets"
WEIGHTS_DIR = ASSETS / "weights"
REGISTRY = {c: f"{c}.pt" for c in CATEGORIES}  # chair.pt, airplane.pt, animal.pt (not trained yet)
BUNDLE_FORMAT = 2
READABLE_FORMATS = (1, 2)
QUANT_MIN = 1024
KIND = "ga-sketching-weights"


class WeightsError(ValueError):
    """A weights file is missing, corrupt, of another version or for another network."""


def weights_path(category: str) -> Path:
    if category not in REGISTRY:
        raise WeightsError(f"no bundled weights are registered for category {category!r} "
                           f"(known: {', '.join(REGISTRY)})")
    return WEIGHTS_DIR / REGISTRY[category]


def bundled_status() -> dict[str, str]:
    """A human-readable line per category saying whether its bundled weights are present."""
    out = {}
    for cat in REGISTRY:
        p = weights_path(cat)
        shown = p.relative_to(ASSETS.parent) if p.is_relative_to(ASSETS.parent) else p
        out[cat] = f"weights at {shown}" if p.exists() else f"no trained weights yet (expected {shown})"
    return out


def quantize(w: torch.Tensor) -> dict:
    """Symmetric int8 with one fp32 scale per output channel (dim 0): |error| <= scale / 2."""
    w = w.detach().float()
    flat = w.reshape(w.shape[0], -1)
    scale = (flat.abs().amax(1) / 127.0).clamp_min(1e-12)
    q = torch.round(flat / scale[:, None]).clamp(-127, 127).to(torch.int8).reshape(w.shape)
    return {"q": q, "scale": scale}


def dequantize(entry: dict) -> torch.Tensor:
    q = entry["q"]
    return (q.float().reshape(q.shape[0], -1) * entry["scale"].float()[:, None]).reshape(q.shape)


def bundle_tensors(state_dict: dict, quantized: bool = True) -> tuple[dict, dict]:
    """The tensors a bundle stores for ``state_dict``: ``(state_dict, quantized)`` as in the
    bundle's dict (fp16 / int8 + scale; other dtypes as they are)."""
    sd, qd = {}, {}
    for k, v in state_dict.items():
        if quantized and torch.is_floating_point(v) and v.ndim >= 2 and v.numel() >= QUANT_MIN:
            qd[k] = quantize(v)
        else:
            sd[k] = v.half() if torch.is_floating_point(v) else v
    return sd, qd


def save_bundle(path: Path, state_dict: dict, net_config: dict, description: dict, quantized: bool = True) -> Path:
    """Write a bundle (format ``BUNDLE_FORMAT``); ``quantized=False`` keeps every float tensor
    fp16 (no int8)."""
    sd, qd = bundle_tensors(state_dict, quantized)
    buf = io.BytesIO()
    torch.save({"format": BUNDLE_FORMAT, "kind": KIND, "net_config": net_config, "state_dict": sd,
                "quantized": qd, "description": description}, buf)
    atomic_write_bytes(Path(path), buf.getvalue())
    return Path(path)


def _load_error(e: Exception) -> str:
    """torch.load's reason in one line: the safe unpickler's own reason without torch's advice to
    load with ``weights_only=False`` (never done here: a weights file is data, not code)."""
    text = str(e)
    if "WeightsUnpickler error:" in text or "Weights only load failed" in text:
        # torch 2.6+ opens with the advice to load it unsafely, then (after "WeightsUnpickler error:", or on a
        # line of its own: "Trying to load unsupported GLOBAL posix.system ...", a file that would run code) why
        body = (text.split("WeightsUnpickler error:", 1)[1] if "WeightsUnpickler error:" in text
                else text.split("\n", 1)[1] if "\n" in text else "")
        reason = [ln.strip() for ln in body.splitlines() if ln.strip() and "weights_only" not in ln
                  and not ln.strip().startswith("Check the documentation")]
        return "refused by the safe loader (weights_only=True)" + (f": {reason[0]}" if reason else "")
    if "PytorchStreamReader failed" in text:  # a truncated archive: miniz's reason, not its paragraph of advice
        return text.split(". ", 1)[0].strip().rstrip(".") + " (the file is damaged or cut short)"
    if isinstance(e, (KeyError, pickle.UnpicklingError)):  # torch's legacy reader on text or other bytes
        return f"not a torch file ({type(e).__name__}: {text.strip() or '?'})"
    return text.strip().splitlines()[0] if text.strip() else type(e).__name__


def load_bundle(path: Path, map_location=None) -> dict:
    """Read a bundle, checking it is one and of this version; fp16 tensors come back as fp32."""
    path = Path(path)
    if not path.exists():
        raise WeightsError(f"weights file {path} does not exist")
    if path.is_dir():
        raise WeightsError(f"{path} is a folder, not a weights file (a bundle is one .pt file)")
    if path.stat().st_size == 0:
        raise WeightsError(f"weights file {path} is empty (0 bytes): an interrupted copy or download?")
    try:
        with warnings.catch_warnings():  # a plain pickle: the refusal below says it
            warnings.filterwarnings("ignore", message="Detected pickle protocol")
            b = torch.load(path, map_location=map_location or DEFAULT_DEVICE, weights_only=True)
    except Exception as e:
        raise WeightsError(f"weights file {path} is corrupt or not a GA-Sketching weights file "
                           f"(expected format {BUNDLE_FORMAT}): {_load_error(e)}") from e
    if not isinstance(b, dict) or b.get("kind") != KIND:
        raise WeightsError(f"{path} is not a GA-Sketching weights file (expected kind {KIND!r}, format {BUNDLE_FORMAT})")
    fmt = b.get("format")
    if isinstance(fmt, bool) or fmt not in READABLE_FORMATS:  # (True == 1, and "2" read as "format 2")
        newer = isinstance(fmt, int) and not isinstance(fmt, bool) and fmt > max(READABLE_FORMATS)
        raise WeightsError(f"{path} has weights format {fmt!r}; this version reads formats "
                           f"{', '.join(map(str, READABLE_FORMATS))}"
                           + (" (it was written by a newer GA-Sketching: update the app to use it)" if newer else ""))
    state, quantized = b.get("state_dict"), b.pop("quantized", {})
    if (not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values())
            or not isinstance(quantized, dict) or not isinstance(b.get("net_config"), dict)
            or not isinstance(b.get("description", {}), dict)):
        raise WeightsError(f"weights file {path} is corrupt: its state_dict, quantized tensors, network config or "
                           f"description is not what a format {BUNDLE_FORMAT} file holds")
    b.setdefault("description", {})
    sd = {k: (v.float() if torch.is_floating_point(v) else v) for k, v in state.items()}
    try:
        for k, e in quantized.items():
            q, scale = e["q"], e["scale"]
            # one scale per output channel: a scale of another length broadcast and loaded wrong weights silently
            if q.dtype != torch.int8 or q.ndim < 1 or tuple(scale.shape) != (q.shape[0],):
                raise ValueError(f"{k}: int8 values {tuple(q.shape)} {q.dtype} with scales {tuple(scale.shape)}")
            sd[k] = dequantize(e)
    except (KeyError, TypeError, RuntimeError, AttributeError, ValueError) as e:
        raise WeightsError(f"weights file {path} has a corrupt quantized tensor: {e}") from e
    b["state_dict"] = sd
    b["n_int8"] = len(quantized)
    return b


def _bundle_path(path_or_category) -> Path:
    return weights_path(str(path_or_category)) if str(path_or_category) in REGISTRY else Path(path_or_category)


def bundle_info(path_or_category) -> dict:
    """What a weights file (a path, or a category's bundled file) holds, read as ``load_model``
    reads it but without building the network: its path, sha256 and size, format, how many
    tensors are int8, the network (kind, tensors and their values, feature grid, later views' depth) and the
    description of the data and recipe it was trained with. A missing, corrupt or foreign file is
    a ``WeightsError`` naming it."""
    from .nets.config import NetConfig
    from .recording import file_sha256

    p = _bundle_path(path_or_category)
    b = load_bundle(p)
    try:
        cfg = NetConfig.from_dict(b["net_config"])
    except (KeyError, TypeError, ValueError) as e:
        raise WeightsError(f"weights file {p} has a network config this version cannot read: {e}") from e
    sd = b["state_dict"]
    return {"path": str(p), "sha256": file_sha256(p), "size_mb": p.stat().st_size / 1e6, "format": b["format"],
            "n_tensors": len(sd), "n_int8": b["n_int8"], "values": int(sum(v.numel() for v in sd.values())),
            "network": cfg.variant, "grid": int(cfg.grid), "later_depth": cfg.later_depth,
            "description": b.get("description") or {}}


def description_rows(description: dict) -> list[tuple[str, str]]:
    """A bundle description's entries as (label, text) rows, strings as they are and anything
    else as JSON."""
    return [(str(k), v if isinstance(v, str) else json.dumps(v)) for k, v in (description or {}).items()]


def bundle_rows(info: dict) -> list[tuple[str, str]]:
    """``bundle_info`` as (label, text) rows, for ``ga-sketching weights``."""
    return [("file", info["path"]), ("sha256", info["sha256"]),
            ("size", f"{info['size_mb']:.1f} MB, format {info['format']}: {info['n_int8']} tensors int8, "
                     "the rest fp16"),
            ("network", f"{info['network']}, {info['n_tensors']} tensors, {info['values']:,} values, "
                        f"{info['grid']}\u00b3 feature grid, "
                        f"later views' depth {info['later_depth']!r}")] + description_rows(info["description"])


def load_model(path_or_category, device=None):
    """A ``GASketch`` (or PIFu baseline) with the weights of a bundle, on ``device``, in eval mode.
    A bundle whose tensors do not fit its network config is a clear ``WeightsError``."""
    from .nets import build_model
    from .nets.config import NetConfig

    p = _bundle_path(path_or_category)
    device = resolve_device(device)  # an unknown device is named as such, not blamed on the file
    if device.type == "cuda" and device.index is not None and device.index >= torch.cuda.device_count():
        # (a GPU chosen on a machine with more of them): torch.load's "Attempting to deserialize object on CUDA
        # device 1" was said to be a corrupt weights file
        n = torch.cuda.device_count()
        raise RuntimeError(f"device {str(device)!r} was asked for, but this machine has {n} CUDA device"
                           f"{'s' if n != 1 else ''} ({', '.join(f'cuda:{i}' for i in range(n)) or 'none'})")
    b = load_bundle(p, map_location=device)
    try:
        model = build_model(NetConfig.from_dict(b["net_config"]))
        model.load_state_dict(b["state_dict"])
    except (RuntimeError, ValueError, TypeError) as e:
        raise WeightsError(f"weights file {p} does not match its network config "
                           f"(format {BUNDLE_FORMAT}): {e}") from e
    return model.to(device).eval(), b["description"]
