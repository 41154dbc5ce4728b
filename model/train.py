"""Staged training, as the paper does it (Sec. 5.1), resumable and data-parallel.

Stages (``--stages``, run in order, each for its own number of steps):

``s2d``      Sketch2Depth t(S, theta): L1 on depth + L1 on normals derived from the predicted
             depth (``cameras.normals_from_depth``) against the rendered normals + BCE on the
             foreground mask.
``s2d_ref``  t*(S, d, theta) with d a reference depth "like the app renders": the app renders d
             from the shape reconstructed so far, which is right in most places and wrong in
             some, so d is the ground-truth depth corrupted by ``simulate_reference`` (missing
             and extra parts, blur, offsets; sometimes exact, sometimes empty). Same losses.
``single``   the single-view network (lifting + IF-Net) on one informative view, with D from the
             frozen t (as at run time). BCE on 5000 query points per shape.
``pifu``     the PIFu baseline (variant ``pifu`` only): image encoder + point MLP on 1..max_views
             views, multi-view by average pooling inside the MLP.
``agg``      the aggregation module on 2-3 views with everything else frozen: D_0 = t(S_0),
             D_i = t*(S_i, d_i) with d_i simulated as above (``NetConfig.later_depth``
             "reference"; "sketch": t(S_i); "silhouette": t's silhouette with t*'s depths).
             Loss on every prefix of the views (A_1, A_2, ...), so it learns to improve
             each step.

Point-cloud completion (paper Sec. 6.1; ``--net '{"lift_extra_channels": 1}'``): ``single`` and
``agg`` also get a voxelized simulated partial scan of each shape (``MultiViewShapes(cloud_grid=
N)``: 1-3 views, noise, holes; 20 % of the items with blank sketches, 10 % with an empty cloud)
and pass it to every lifting call. ``--init-from`` starts from a trained sketch-only model
(``init_from_weights``: the lifting's new input channel starts at zero), so only ``single`` and
``agg`` need to run.

Every stage checkpoints to ``OUT/model.pt`` (all modules, the stage's step and optimizer)
every ``--ckpt-every`` seconds and at its end; rerunning the same command resumes, and carries on
as if never cut (the same epoch's remaining batches, the per-step generator's saved state; on one
process: tested to give the uncut run's tensors). Losses go to
``OUT/<stage>.csv`` and ``.png``, a row per ``log_every`` steps (the mean over them; 25 by default); its
``seconds`` column is the stage's training time over all its runs (the checkpoint carries it, and a
resumed stage drops the rows logged after its checkpoint, which it logs again; the row in progress at
the checkpoint is carried too, so a row after a resume still averages all its steps). ``torchrun --nproc_per_node K -m model.cli train ...`` trains
data-parallel (gloo on CPU, NCCL on CUDA); rank 0 writes the files.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
import torch.nn.functional as F
from torch.nn.parallel import DistributedDataParallel as DDP
from torch.utils.data import BatchSampler, DataLoader, DistributedSampler, RandomSampler, Sampler

from .cameras import BG_DEPTH, normals_from_depth, training_views
from .config import resolve_device
from .data.dataset import MultiViewShapes, SketchViews
from .nets import build_model
from .nets.common import as_cameras, autocast_context
from .nets.config import NetConfig
from .trainutil import LossLog, all_reduce_mean, distributed, load_checkpoint, save_checkpoint

log = logging.getLogger(__name__)

STAGES = ("s2d", "s2d_ref", "single", "agg", "pifu")
VIEWS = training_views()


@dataclass(frozen=True)
class TrainConfig:
    """One training run of one category and variant."""

    category: str
    """'chair' or 'airplane' (recorded in the checkpoint; the registry maps it to weights)."""
    data: tuple[str, ...]
    """Dataset folders made by ``data build``/``data import --split train|auto``."""
    out: str
    """Run folder: model.pt, <stage>.csv/.png, config.json."""
    stages: tuple[str, ...] = ("s2d", "s2d_ref", "single", "agg")
    """Stages to run, in order (a subset of STAGES)."""
    steps: tuple[int, ...] = (3000, 1500, 6000, 2000)
    """Optimizer steps per stage (same order as ``stages``)."""
    batch: int = 4
    """Shapes (or views, for s2d stages) per step and process (paper: 4)."""
    lr: float = 1e-4
    """Adam learning rate (paper: 1e-4)."""
    lr_min: float | None = None
    """If set, the learning rate of every stage decays from ``lr`` to ``lr_min`` along a cosine
    over the stage's steps (a function of the step, so a resumed run follows the same curve);
    None: constant ``lr``."""
    n_points: int = 5000
    """Query points per shape and step (IF-Net / paper code: 5000)."""
    max_views: int = 3
    """The agg stage trains on 2..max_views views."""
    single_first_views: str = "informative"
    """Where the single-view stage draws its view: ``informative`` (elevation 15/30, azimuth not a
    multiple of 90, as the protocol's first view) or ``all`` (the whole 120-view grid, so that the
    lifted volumes of later views are in the IF-Net's training distribution too)."""
    single_depth: str = "predicted"
    """The depth the single-view stage lifts: ``predicted`` (t's, frozen: what inference gives it,
    the paper's recipe) or ``true`` (the view's true depth map: an oracle, to measure how much
    the lifting and IF-Net can get from depth at all; ``scripts/oracle_depth.py`` then feeds it
    the true depth at test time too)."""
    stroke_aug: float = 0.0
    """Probability that a training sketch is redrawn with a uniform pen of 1, 2 or 3 px
    (``data.dataset.augment_strokes``), so the models also know the app's strokes."""
    bn_calibration_batches: int = 100
    """After each Sketch2Depth stage, recompute its BatchNorm running statistics as the plain
    average over this many training batches (train-mode forwards, no gradients; 0: keep the
    exponential averages). Measured on the v3 airplane run (``scripts/bn_check.py``, 8 test
    views): the EMA statistics made the eval-mode hard mask cover 71.5 % of the image (IoU 0.084
    with the silhouette, against 0.881 in train mode); 100 recalibration batches of 4 gave 0.876."""
    occ_pos_weight: float = 1.0
    """Weight of the inside (occupied) query points in the occupancy BCE of the single, agg and
    pifu stages (1: the paper's plain BCE). Measured on runs/chair_v3 (8 test chairs,
    ``scripts/cd_split.py``): completeness^2 was ~10x accuracy^2, i.e. thin parts predicted at
    p ~ 0.3-0.5 and cut off by the threshold sigma = 0.5; a weight w moves the decision
    boundary of a perfectly fitted model to p = 1 / (1 + w) in unweighted terms while the
    extraction keeps sigma = 0.5."""
    normal_weight: float = 1.0
    """Weight of the normal loss in the Sketch2Depth stages."""
    mask_weight: float = 1.0
    """Weight of the foreground-mask BCE + soft Dice in the Sketch2Depth stages."""
    bf16: bool = True
    """bf16 autocast for forward passes where the device runs it natively (AMX CPUs, CUDA)."""
    ckpt_every: float = 300.0
    """Seconds between checkpoints."""
    log_every: int = 25
    """Steps between loss-log rows."""
    seed: int = 0
    """Seed of the data order and the view choices."""
    workers: int = 0
    """DataLoader worker processes (0: load in the training process)."""
    device: str | None = None
    """Device name ('cpu', 'cuda', 'auto'); None: $GA_SKETCHING_DEVICE or the CPU."""
    threads: int = 0
    """torch intra-op threads (0: torch's default). On a shared 2-core machine 1 thread was
    ~10x faster than 2 (OpenMP threads spin while waiting for a core)."""
    net: dict = field(default_factory=dict)
    """``NetConfig`` overrides (e.g. {"variant": "no-dp"}; {"lift_extra_channels": 1} for
    sketch-guided point-cloud completion: the voxelized cloud is the lifting's 4th channel)."""
    init_from: str | None = None
    """Start a new run from these weights (a run folder, its ``model.pt``, or a weights bundle):
    ``init_from_weights``; a sketch-only model becomes a completion model that starts out
    computing exactly what it did. Ignored when the run resumes from its own checkpoint."""
    init_modules: tuple[str, ...] | None = None
    """With ``init_from``: copy only these parts (``GASketch.parameter_groups`` names, e.g.
    ``("s2d_first", "s2d_ref")``); the others keep their fresh initialisation. The two network
    configs may then differ in anything that leaves those parts' tensors alike (the grid, the
    variant), e.g. to train a single-view network from scratch on the bundled Sketch2Depth."""

    def net_config(self) -> NetConfig:
        return NetConfig.from_dict(self.net)

    def to_dict(self) -> dict:
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}


# --- simulated reference depths -------------------------------------------------------------

def simulate_reference(depth: torch.Tensor, generator: torch.Generator) -> torch.Tensor:
    """A reference depth "like the app renders" from a ground-truth depth (B, 1, H, W): the
    shape reconstructed so far is right in most places and wrong in some. Per image, one of:
    exact (10%), empty (10%: the reference of an empty shape), or corrupted (80%): blurred and
    offset, with random blobs removed (missing parts) and blobs of background filled with a
    nearby depth (extra parts), and the silhouette eroded or dilated a few pixels."""
    B, _, H, W = depth.shape
    out = depth.clone()
    u = torch.rand(B, generator=generator)
    for b in range(B):
        if u[b] < 0.1:
            continue
        if u[b] < 0.2:
            out[b] = BG_DEPTH
            continue
        d = out[b : b + 1]
        fg = (d < BG_DEPTH).float()
        # coarse, smooth version of the depth (a reconstruction loses detail)
        k = int(torch.randint(1, 4, (1,), generator=generator)) * 2 + 1
        dfill = torch.where(fg > 0, d, d[fg > 0].mean() if fg.any() else torch.tensor(BG_DEPTH))
        dblur = F.avg_pool2d(F.pad(dfill, (k // 2,) * 4, mode="replicate"), k, 1)
        # silhouette erosion / dilation
        r = int(torch.randint(-3, 4, (1,), generator=generator))
        if r > 0:
            fg2 = F.max_pool2d(fg, 2 * r + 1, 1, r)
        elif r < 0:
            fg2 = -F.max_pool2d(-fg, -2 * r + 1, 1, -r)
        else:
            fg2 = fg
        # blobs: low-frequency noise thresholded -> regions to drop or add
        noise = torch.rand(1, 1, 8, 8, generator=generator)
        noise = F.interpolate(noise, (H, W), mode="bicubic", align_corners=False)
        drop = (noise > 0.85).float() * fg2
        noise2 = torch.rand(1, 1, 8, 8, generator=generator)
        noise2 = F.interpolate(noise2, (H, W), mode="bicubic", align_corners=False)
        near = F.max_pool2d(fg, 31, 1, 15)  # extra parts appear next to the shape
        add = (noise2 > 0.85).float() * near * (1 - fg2)
        fg3 = ((fg2 - drop + add) > 0.5).float()
        offset = (torch.rand(1, generator=generator) - 0.5) * 0.04
        dd = (dblur + offset).clamp(0, 0.999)
        out[b : b + 1] = torch.where(fg3 > 0, dd, torch.full_like(dd, BG_DEPTH))
    return out


# --- stages ----------------------------------------------------------------------------------

def stage_lr(cfg: TrainConfig, step: int, steps: int) -> float:
    """Learning rate of optimizer step ``step`` (0-based) of a stage of ``steps`` steps."""
    if cfg.lr_min is None or steps <= 1:
        return cfg.lr
    t = min(max(step / (steps - 1), 0.0), 1.0)
    return cfg.lr_min + 0.5 * (cfg.lr - cfg.lr_min) * (1.0 + math.cos(math.pi * t))


def _views_of(idx: torch.Tensor):
    return [VIEWS[int(i)] for i in idx.reshape(-1)]


def occupancy_loss(logits: torch.Tensor, occ: torch.Tensor, cfg: TrainConfig) -> torch.Tensor:
    """Mean BCE of (B, P) occupancy logits against (B, P) labels; inside points weighted by
    ``cfg.occ_pos_weight``."""
    w = float(cfg.occ_pos_weight)
    pos = torch.tensor(w, device=logits.device) if w != 1.0 else None
    return F.binary_cross_entropy_with_logits(logits.float(), occ, pos_weight=pos)


def s2d_losses(d, m, batch, cfg: TrainConfig) -> dict:
    """Sketch2Depth losses on the two heads separately (see ``nets.sketch2depth``): L1 on the raw
    depth ``d`` and L1 on the normals derived from it, both on the ground-truth foreground (the
    normals on its interior: next to a depth jump they are not defined), plus BCE and soft Dice
    on the foreground probability ``m``. The depth losses do not depend on ``m``, so the mask cannot
    trade off against the depth (the failure of the composite loss this replaced). Also logged:
    ``mask_iou``, the IoU of the hard mask (m > 0.5, as inference uses it) with the silhouette,
    and ``l1_hard``, the L1 of the hard composite depth map over the whole image."""
    gt = batch["depth"]
    fg = (gt < BG_DEPTH).float()
    n_fg = fg.sum().clamp(min=1)
    l1 = ((d - gt).abs() * fg).sum() / n_fg
    n_pred = normals_from_depth(d)
    interior = -F.max_pool2d(-fg, 3, 1, 1)
    nl = ((n_pred - batch["normal"]).abs().sum(1, keepdim=True) * interior).sum() / interior.sum().clamp(min=1)
    bce = F.binary_cross_entropy(m.clamp(1e-5, 1 - 1e-5), fg)
    # soft Dice per image: the silhouette is ~6 % of an airplane view, and BCE alone first learns
    # "all background" and leaves the hard mask empty for hundreds of steps
    dice = 1 - (2 * (m * fg).sum((1, 2, 3)) + 1) / (m.sum((1, 2, 3)) + fg.sum((1, 2, 3)) + 1)
    dice = dice.mean()
    total = l1 + cfg.normal_weight * nl + cfg.mask_weight * (bce + dice)
    with torch.no_grad():
        hard = (m > 0.5).float()
        mask_iou = (hard * fg).sum() / ((hard + fg) > 0).float().sum().clamp(min=1)
        l1_hard = (BG_DEPTH - hard * (BG_DEPTH - d) - gt).abs().mean()
    return {"loss": total, "l1": l1.detach(), "normal": nl.detach(), "mask": bce.detach(),
            "dice": dice.detach(), "mask_iou": mask_iou, "l1_hard": l1_hard}


class Trainer:
    """Runs the configured stages of one ``TrainConfig``."""

    def __init__(self, cfg: TrainConfig):
        if cfg.init_modules is not None and not cfg.init_from:
            raise ValueError("init_modules (--init-modules) needs init_from (--init-from)")
        self.cfg = cfg
        self.device = resolve_device(cfg.device)
        self.out = Path(cfg.out)
        self.ckpt_path = self.out / "model.pt"
        torch.manual_seed(cfg.seed)
        if cfg.threads > 0:
            torch.set_num_threads(cfg.threads)
        self.model = build_model(cfg.net_config()).to(self.device)
        self.is_pifu = cfg.net_config().variant == "pifu"
        self.cloud_grid = 0
        if not self.is_pifu and self.model.cfg.lift_extra_channels:
            if self.model.cfg.lift_extra_channels != 1:
                raise ValueError("training supports lift_extra_channels 0 (sketches) or 1 (a voxelized point "
                                 f"cloud), got {self.model.cfg.lift_extra_channels}")
            self.cloud_grid = self.model.cfg.grid
        self.state = {"stage_steps": {}, "history": [], "stage_seconds": {}}
        if self.ckpt_path.exists():
            ck = load_checkpoint(self.ckpt_path, map_location=self.device)
            # through from_dict, so that a key added since (with its default) is no mismatch
            if NetConfig.from_dict(ck["net_config"]).to_dict() != cfg.net_config().to_dict():
                raise ValueError(f"{self.ckpt_path} was trained with another network config; "
                                 f"use a new --out folder")
            self.model.load_state_dict(ck["model"])
            self.state = {"stage_steps": dict(ck["stage_steps"]), "history": list(ck.get("history", [])),
                          "bn_calibrated": list(ck.get("bn_calibrated", [])),
                          "stage_seconds": dict(ck.get("stage_seconds", {}))}
            self._resume = ck
            log.info("resumed from %s: %s", self.ckpt_path, self.state["stage_steps"])
            if cfg.init_from:
                log.info("resuming: --init-from %s is not applied again", cfg.init_from)
        else:
            self._resume = None
            if cfg.init_from:
                rep = init_from_weights(self.model, cfg.init_from, self.device, cfg.init_modules)
                log.info("initialised from %s: %d tensors copied, grown with zero channels: %s", cfg.init_from,
                         rep["copied"], rep["grown"] or "none")

    # which modules each stage trains
    TRAINS = {"s2d": ("s2d_first",), "s2d_ref": ("s2d_ref",), "single": ("lifting", "ifnet"), "agg": ("agg",),
              "pifu": ("pifu",)}

    def _groups(self) -> dict:
        return {"pifu": self.model} if self.is_pifu else self.model.parameter_groups()

    def run(self) -> dict:
        cfg = self.cfg
        if len(cfg.stages) != len(cfg.steps):
            raise ValueError("give one step count per stage")
        if cfg.single_depth not in ("predicted", "true"):
            raise ValueError(f"single_depth {cfg.single_depth!r}: use 'predicted' or 'true'")
        results = {}
        with distributed(self.device) as (rank, world):
            self.rank, self.world = rank, world
            if rank == 0:
                self.out.mkdir(parents=True, exist_ok=True)
                (self.out / "config.json").write_text(json.dumps(cfg.to_dict(), indent=1))
            for stage, steps in zip(cfg.stages, cfg.steps):
                if stage not in STAGES:
                    raise ValueError(f"unknown stage {stage!r}; stages: {', '.join(STAGES)}")
                if (stage == "pifu") != self.is_pifu:
                    continue  # PIFu trains only its own stage; GASketch variants skip it
                if stage in ("s2d", "s2d_ref") and not self.model.cfg.uses_depth:
                    continue
                if stage == "agg" and not list(self.model.agg.parameters()):
                    continue  # the avg variant has nothing to train
                results[stage] = self._run_stage(stage, int(steps))
        return results

    def _trainable(self, stage):
        for name, mod in self._groups().items():
            if mod is None:
                continue
            on = name in self.TRAINS[stage]
            for p in mod.parameters():
                p.requires_grad_(on)
            mod.train(on)
        return [p for n in self.TRAINS[stage] for p in self._groups()[n].parameters()]

    def _loader(self, stage):
        cfg = self.cfg
        if stage in ("s2d", "s2d_ref"):
            ds = SketchViews(cfg.data, "train", stroke_aug=cfg.stroke_aug, seed=cfg.seed)
        else:
            ds = MultiViewShapes(cfg.data, "train", n_views=1 if stage == "single" else cfg.max_views,
                                 n_points=cfg.n_points, seed=cfg.seed,
                                 cloud_grid=0 if stage == "pifu" else self.cloud_grid,
                                 first_views=cfg.single_first_views if stage == "single" else "informative",
                                 stroke_aug=cfg.stroke_aug)
        if self.world > 1:
            sampler = DistributedSampler(ds, self.world, self.rank, shuffle=True, seed=cfg.seed)
        else:
            sampler = RandomSampler(ds, generator=torch.Generator().manual_seed(cfg.seed))
        batches = _SkipFirst(BatchSampler(sampler, cfg.batch, drop_last=True))
        # not persistent: the workers take a copy of the dataset when an epoch's iterator starts, so
        # each epoch's ``set_epoch`` reaches them (persistent ones kept the first epoch's copy)
        return ds, sampler, DataLoader(ds, batch_sampler=batches, num_workers=cfg.workers)

    def _run_stage(self, stage: str, steps: int) -> dict:
        cfg = self.cfg
        done = int(self.state["stage_steps"].get(stage, 0))
        if done >= steps:
            log.info("stage %s already done (%d steps)", stage, done)
            if stage in ("s2d", "s2d_ref") and stage not in self.state.get("bn_calibrated", []):
                self._calibrate_bn(stage)  # interrupted between the last step and the calibration
            return {"steps": done, "resumed": True}
        params = self._trainable(stage)
        trained = {n: self._groups()[n] for n in self.TRAINS[stage]}
        wrapped = {n: (DDP(m) if self.world > 1 else m) for n, m in trained.items()}
        opt = torch.optim.Adam(params, lr=cfg.lr)
        if self._resume is not None and self._resume.get("stage") == stage and self._resume.get("optim"):
            opt.load_state_dict(self._resume["optim"])
        ds, sampler, loader = self._loader(stage)
        if len(loader) == 0:  # no full batch (drop_last): every epoch would be empty, for ever
            raise ValueError(f"stage {stage}: {len(ds)} training items ({len(sampler)} on this process) make no "
                             f"full batch of {cfg.batch}; use a smaller --batch or more training shapes")
        # a resumed stage carries on exactly where it was cut: the same epoch, the rest of that
        # epoch's batches, and (from the checkpoint) the per-step random generator's state
        epoch, into = divmod(done, max(len(loader), 1))
        if done and isinstance(sampler, RandomSampler):
            for _ in range(epoch):  # replay the draws the finished epochs took from its generator
                for _ in sampler:
                    pass
        loader.batch_sampler.skip = into
        gen = torch.Generator().manual_seed(cfg.seed * 7919 + done + self.rank)
        saved = self._resume.get("gen_state") if self._resume is not None and self._resume.get("stage") == stage else None
        if saved is not None and self.rank == 0:
            # other DDP ranks (and checkpoints from before this) reseed from the step; the state is kept as
            # a list: a tensor came back on the training device (map_location), which set_state refuses
            gen.set_state(saved.cpu() if torch.is_tensor(saved) else torch.tensor(saved, dtype=torch.uint8))
        self._gen = gen
        logger = LossLog(self.out / f"{stage}.csv")
        if self.rank == 0:
            logger.truncate_after(done)  # rows logged after the checkpoint are logged again
        t_last_ckpt = t_run = time.time()
        # the CSV's seconds count this stage's training time over all its runs (the checkpoint carries
        # it; a run cut between checkpoints loses the time since the last one, as it loses those steps)
        t0 = t_run - float(self.state["stage_seconds"].get(stage, 0.0)) if done else t_run
        self._clock = (stage, t0)
        # the running means of the CSV row being built: a checkpoint carries them, so the first row after
        # a resume averages all its steps, not only the ones since the checkpoint
        acc = self._acc = {"stage": stage, "sums": {}, "n": 0}
        saved = self._resume.get("log_acc") if self._resume is not None else None
        if saved and saved.get("stage") == stage and int(saved.get("step", -1)) == done:
            acc.update(sums={k: float(v) for k, v in saved["sums"].items()}, n=int(saved["n"]))
        step = done
        while step < steps:
            if hasattr(sampler, "set_epoch"):
                sampler.set_epoch(epoch)
            if hasattr(ds, "set_epoch"):
                ds.set_epoch(epoch)
            for batch in loader:
                batch = {k: (v.to(self.device) if torch.is_tensor(v) else v) for k, v in batch.items()}
                with autocast_context(self.device, cfg.bf16):
                    losses = getattr(self, f"_step_{stage}")(batch, wrapped, gen)
                for g in opt.param_groups:
                    g["lr"] = stage_lr(cfg, step, steps)
                opt.zero_grad(set_to_none=True)
                losses["loss"].backward()
                opt.step()
                step += 1
                for k, v in losses.items():
                    acc["sums"][k] = acc["sums"].get(k, 0.0) + float(v.detach())
                acc["n"] += 1
                if step % cfg.log_every == 0 or step == steps:
                    row = {"step": step, "seconds": round(time.time() - t0, 1)}
                    row.update({k: all_reduce_mean(v / acc["n"]) for k, v in acc["sums"].items()})
                    if self.rank == 0:
                        logger.append(row)
                        log.info("%s step %d: %s", stage, step, {k: round(v, 4) for k, v in row.items()})
                    acc.update(sums={}, n=0)
                if time.time() - t_last_ckpt > cfg.ckpt_every or step == steps:
                    self._save(stage, step, opt)
                    t_last_ckpt = time.time()
                if step >= steps:
                    break
            epoch += 1
        wrapped.clear()  # drop the DDP wrappers of this stage (``distributed`` collects them)
        if self.rank == 0:
            logger.plot()
        if stage in ("s2d", "s2d_ref"):
            self._calibrate_bn(stage, opt)
        secs = time.time() - t_run
        return {"steps": step, "seconds": round(secs, 1), "stage_seconds": round(time.time() - t0, 1),
                "steps_per_second": round((step - done) / secs, 3)}

    def _calibrate_bn(self, stage, opt=None):
        """``bn_calibration_batches``: the Sketch2Depth net of ``stage`` gets BatchNorm running
        statistics averaged over that many training batches; then a checkpoint."""
        n = int(self.cfg.bn_calibration_batches)
        if n > 0:
            _, _, loader = self._loader(stage)
            used = calibrate_sketch2depth(self.model, stage, loader, n, self.device, self.cfg.bf16,
                                          seed=self.cfg.seed * 104729 + 1)
            log.info("%s: BatchNorm statistics recalibrated over %d batches", stage, used)
        self.state.setdefault("bn_calibrated", []).append(stage)
        self._save(stage, int(self.state["stage_steps"].get(stage, 0)), opt)

    def _save(self, stage, step, opt):
        self.state["stage_steps"][stage] = step
        clock = getattr(self, "_clock", None)
        if clock is not None and clock[0] == stage:
            self.state["stage_seconds"][stage] = round(time.time() - clock[1], 1)
        if self.rank != 0:
            return
        save_checkpoint(self.ckpt_path, model=self.model.state_dict(), net_config=self.cfg.net_config().to_dict(),
                        train_config=self.cfg.to_dict(), stage=stage, stage_steps=dict(self.state["stage_steps"]),
                        optim=opt.state_dict() if opt is not None else {}, category=self.cfg.category,
                        history=self.state["history"], bn_calibrated=list(self.state.get("bn_calibrated", [])),
                        stage_seconds=dict(self.state["stage_seconds"]), log_acc=self._log_acc(stage, step),
                        gen_state=self._gen.get_state().tolist() if getattr(self, "_gen", None) is not None else None)

    def _log_acc(self, stage, step):
        """The CSV row in progress at ``step`` (loss sums and their count; rank 0's under DDP, which
        every rank takes up on resume), or None."""
        acc = getattr(self, "_acc", None)
        return dict(acc, sums=dict(acc["sums"]), step=int(step)) if acc and acc["stage"] == stage else None

    # -- per-stage steps ------------------------------------------------------------------------

    def _step_s2d(self, batch, mods, gen):
        cams = as_cameras(_views_of(batch["view"]), self.device)
        _, m, d = mods["s2d_first"](batch["sketch"], cams.vectors, None, return_raw=True)
        return s2d_losses(d.float(), m.float(), batch, self.cfg)

    def _step_s2d_ref(self, batch, mods, gen):
        cams = as_cameras(_views_of(batch["view"]), self.device)
        ref = simulate_reference(batch["depth"].cpu(), gen).to(self.device)
        _, m, d = mods["s2d_ref"](batch["sketch"], cams.vectors, ref, return_raw=True)
        return s2d_losses(d.float(), m.float(), batch, self.cfg)

    def _predicted_depth(self, sketch, views, ref=None):
        with torch.no_grad():
            return self.model.depth(sketch, views, ref, hard=True)

    def _step_single(self, batch, mods, gen):
        sk = batch["sketch"][:, 0]
        views = _views_of(batch["views"][:, 0])
        d = None
        if self.model.cfg.uses_depth:
            d = batch["depth"][:, 0] if self.cfg.single_depth == "true" else self._predicted_depth(sk, views)
        v = mods["lifting"](sk, d, as_cameras(views, self.device).frames, batch.get("cloud"))
        logits = mods["ifnet"](v, batch["points"])
        loss = occupancy_loss(logits, batch["occ"], self.cfg)
        return {"loss": loss, "bce": loss.detach()}

    def _step_agg(self, batch, mods, gen):
        n_views = int(torch.randint(2, self.cfg.max_views + 1, (1,), generator=gen))
        with torch.no_grad():
            vs = []
            for i in range(n_views):
                sk = batch["sketch"][:, i]
                views = _views_of(batch["views"][:, i])
                d = None
                if self.model.cfg.uses_depth:
                    mode = self.model.cfg.later_depth
                    if i == 0 or mode == "sketch":
                        d = self._predicted_depth(sk, views)
                    else:
                        ref = simulate_reference(batch["depth"][:, i].cpu(), gen).to(self.device)
                        d = (self.model.depth_in_silhouette(sk, views, ref) if mode == "silhouette"
                             else self._predicted_depth(sk, views, ref))
                vs.append(self.model.lifting(sk, d, as_cameras(views, self.device).frames, batch.get("cloud")).float())
        a = vs[0]
        loss = 0.0
        for i in range(1, n_views):
            a = mods["agg"](a, vs[i], i).float()
            logits = self.model.ifnet(a, batch["points"])
            loss = loss + occupancy_loss(logits, batch["occ"], self.cfg)
        loss = loss / (n_views - 1)
        return {"loss": loss, "bce": loss.detach()}


    def _step_pifu(self, batch, mods, gen):
        n_views = int(torch.randint(1, self.cfg.max_views + 1, (1,), generator=gen))
        cams = [as_cameras(_views_of(batch["views"][:, i]), self.device) for i in range(n_views)]
        logits = mods["pifu"](batch["sketch"][:, :n_views], cams, batch["points"])
        loss = occupancy_loss(logits, batch["occ"], self.cfg)
        return {"loss": loss, "bce": loss.detach()}


def recalibrate_batchnorm(net: torch.nn.Module, batches, forward, n: int) -> int:
    """Reset the running statistics of every BatchNorm layer of ``net`` and recompute them as the
    plain (cumulative) average over ``n`` items of ``batches``, each passed to ``forward(batch)``
    with ``net`` in train mode and no gradients; ``net`` ends in eval mode. Returns the batches
    used (fewer than ``n`` if ``batches`` runs out)."""
    bns = [m for m in net.modules() if isinstance(m, torch.nn.modules.batchnorm._BatchNorm)]
    saved = [m.momentum for m in bns]
    for m in bns:
        m.reset_running_stats()
        m.momentum = None  # cumulative average
    net.train()
    used = 0
    try:
        with torch.no_grad():
            for batch in batches:
                if used >= n:
                    break
                forward(batch)
                used += 1
    finally:
        for m, mom in zip(bns, saved):
            m.momentum = mom
        net.eval()
    return used


def calibrate_sketch2depth(model, stage: str, loader, n: int, device, bf16: bool = True, seed: int = 0) -> int:
    """``recalibrate_batchnorm`` for a ``GASketch``'s Sketch2Depth net of ``stage`` (``s2d``: t,
    ``s2d_ref``: t* on ``simulate_reference`` depths, as its training sees them) over ``n``
    batches of ``loader`` (a ``SketchViews`` loader). Returns the batches used."""
    net = model.s2d_first if stage == "s2d" else model.s2d_ref
    gen = torch.Generator().manual_seed(seed)

    def forward(batch):
        cams = as_cameras(_views_of(batch["view"]), device)
        ref = simulate_reference(batch["depth"].cpu(), gen).to(device) if stage == "s2d_ref" else None
        with autocast_context(device, bf16):
            net(batch["sketch"].to(device), cams.vectors, ref)

    return recalibrate_batchnorm(net, loader, forward, n)


class _SkipFirst(Sampler):
    """A batch sampler that leaves out the first ``skip`` batches of its next pass only: a resumed
    stage starts inside the epoch it was cut in, not at that epoch's first batch. The indices of
    the skipped batches are drawn (so the sampler's generator moves as it did) but not loaded."""

    def __init__(self, batches: BatchSampler, skip: int = 0):
        self.batches, self.skip = batches, skip

    def __len__(self) -> int:
        return len(self.batches)

    def __iter__(self):
        skip, self.skip = self.skip, 0
        for i, b in enumerate(self.batches):
            if i >= skip:
                yield b


def train(cfg: TrainConfig) -> dict:
    return Trainer(cfg).run()


def read_weights(path) -> tuple[dict, dict]:
    """``(state_dict, net_config)`` of a weights bundle (``weights.load_bundle``) or a training
    checkpoint (``trainutil.load_checkpoint``; a run folder means its ``model.pt``), both read with
    ``weights_only=True``; a ``ValueError`` naming the file otherwise."""
    from .weights import WeightsError, load_bundle

    p = Path(path)
    if p.is_dir():
        p = p / "model.pt"
    if not p.exists():
        raise FileNotFoundError(f"weights {p} do not exist (give a run folder, its model.pt or a weights bundle)")
    try:
        b = load_bundle(p)
        return b["state_dict"], b["net_config"]
    except WeightsError as e:
        bundle_error = e
    try:
        ck = load_checkpoint(p)
    except ValueError as e:
        raise ValueError(f"{p} is neither a weights bundle ({bundle_error}) nor a training checkpoint ({e})") from e
    if not isinstance(ck.get("model"), dict) or not isinstance(ck.get("net_config"), dict):
        raise ValueError(f"{p} is a checkpoint without a model state dict and network config")
    return ck["model"], ck["net_config"]


def init_from_weights(model, path, device=None, modules: tuple[str, ...] | None = None) -> dict:
    """Initialise ``model`` (a ``GASketch``) from the weights at ``path`` (``read_weights``) with
    ``nets.transfer_weights``: every matching tensor is copied; the lifting's first conv, when
    its input channels grew (a sketch-only model -> ``lift_extra_channels = 1``), keeps the old
    channels and gets zeros for the new one, so the new model starts out equal to the old one.
    The two network configs must agree except in ``lift_extra_channels`` and run-time options
    (``later_depth`` included: a second agg stage may train with another one),
    or, between ``ours``, ``avg`` and ``updater``, in the aggregation (variant, ``agg_residual``):
    then all but ``agg`` is copied (the ``updater`` ablation trains only its ``agg`` stage on the
    frozen networks of ``ours``, as the paper's Table 5 compares them).
    ``modules`` (``TrainConfig.init_modules``): copy only these parts; the configs need not agree
    then, the tensors of those parts must (``transfer_weights`` says which do not)."""
    from .nets import transfer_weights

    state, net = read_weights(path)
    if modules is not None:
        skip = _init_modules_skip(model, path, net, modules)
    else:
        skip = _init_all_skip(model, path, net)
    return transfer_weights(model, {k: v.to(device) if device is not None else v for k, v in state.items()}, skip)


def _init_modules_skip(model, path, net: dict, modules: tuple[str, ...]) -> tuple[str, ...]:
    """``init_from_weights`` with ``modules``: check them; the prefixes of the other parts."""
    from .nets.config import NetConfig

    groups = model.parameter_groups()
    unknown = [m for m in modules if m not in groups]
    if unknown or not modules:
        raise ValueError(f"--init-modules {','.join(modules)}: choose among {', '.join(groups)}")
    absent = [m for m in modules if groups[m] is None]
    if absent:
        raise ValueError(f"--init-modules: this network has no {', '.join(absent)}")
    if "lifting" in modules and NetConfig.from_dict(net).uses_depth != model.cfg.uses_depth:
        inputs = {True: "[S, D, z]", False: "[S, z]"}
        raise ValueError(f"--init-modules lifting: {path}'s lifting encoder reads "
                         f"{inputs[not model.cfg.uses_depth]}, this one {inputs[model.cfg.uses_depth]}: "
                         "its input channels mean other things")
    return tuple(f"{g}." for g in groups if g not in modules)  # transfer_weights names what is missing


def _init_all_skip(model, path, net: dict) -> tuple[str, ...]:
    """``init_from_weights`` of the whole network: check the two configs agree (but for the
    run-time options and an ours-family aggregation); the prefixes not to copy."""
    from .nets.config import NetConfig

    src = NetConfig.from_dict(net)
    runtime = {"lift_extra_channels", "bf16", "channels_last", "sampler", "conv_padding", "later_depth"}
    # another aggregation on the same Sketch2Depth, lifting and IF-Net (ours -> updater / a
    # residual agg): everything but agg is copied, agg starts from its own initialisation
    agg_family = ("ours", "avg", "updater")
    skip = ()
    if src.variant in agg_family and model.cfg.variant in agg_family and (
            src.variant != model.cfg.variant or src.agg_residual != model.cfg.agg_residual):
        runtime |= {"variant", "agg_residual", "updater_width"}
        skip = ("agg.",)
    diff = [f.name for f in dataclasses.fields(NetConfig)
            if f.name not in runtime and getattr(src, f.name) != getattr(model.cfg, f.name)]
    if diff:
        raise ValueError(f"--init-from {path}: its network config differs in {', '.join(diff)} "
                         f"({', '.join(f'{k}={getattr(src, k)!r}' for k in diff)}); pass the same values with --net")
    if src.lift_extra_channels > model.cfg.lift_extra_channels:
        raise ValueError(f"--init-from {path}: its lifting takes more extra channels ({src.lift_extra_channels}) "
                         f"than this network's ({model.cfg.lift_extra_channels})")
    return skip


def export_weights(run: Path, out: Path, description: dict, later_depth: str | None = None) -> Path:
    """Bundle a finished run's model into an app checkpoint: fp16 state dict (halves the size),
    the network config, and a description of the data it was trained on. ``later_depth`` sets
    the bundle's ``NetConfig.later_depth`` (the mode a ``Session`` uses by default) where the run
    trained with another; the description records both."""
    from .nets.config import NetConfig
    from .weights import save_bundle

    ck = load_checkpoint(Path(run) / "model.pt")
    init = (ck.get("train_config") or {}).get("init_from")
    desc = dict(description, category=ck["category"], stage_steps=ck["stage_steps"])
    if init:
        desc.setdefault("init_from", init)
    net = NetConfig.from_dict(ck["net_config"])
    if later_depth is not None and later_depth != net.later_depth:
        desc["later_depth"] = f"{later_depth} (the run's agg stage trained with {net.later_depth})"
        net = net.replace(later_depth=later_depth)
    return save_bundle(out, ck["model"], net.to_dict(), desc)
