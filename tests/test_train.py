"""Two-step smoke tests of every training stage on CPU, resume, export and a 2-process DDP run."""

import json
import os
import shutil
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import torch

from model.cli import main as main_cli
from model.nets.config import tiny_config
from model.train import TrainConfig, simulate_reference, train
from model.train import export_weights as export_weights_
from model.weights import WeightsError, load_bundle, load_model

ROOT = Path(__file__).resolve().parent.parent


def _cfg(data, out, **kw):
    base = dict(category="chair", data=(str(data),), out=str(out), steps=(2, 2, 2, 2), batch=2, n_points=256,
                log_every=1, bf16=False, net=tiny_config().to_dict(), bn_calibration_batches=3)
    base.update(kw)
    return TrainConfig(**base)


def test_every_stage_trains_two_steps_and_resumes(tiny_data, tmp_path):
    out = tmp_path / "run"
    res = train(_cfg(tiny_data, out))
    assert set(res) == {"s2d", "s2d_ref", "single", "agg"}
    for stage in res:
        assert res[stage]["steps"] == 2
        rows = (out / f"{stage}.csv").read_text().strip().splitlines()
        assert len(rows) == 3 and np.isfinite(float(rows[-1].split(",")[2]))
    ck = torch.load(out / "model.pt", weights_only=True)
    assert ck["stage_steps"] == {"s2d": 2, "s2d_ref": 2, "single": 2, "agg": 2}
    assert ck["bn_calibrated"] == ["s2d", "s2d_ref"]  # Sketch2Depth's BatchNorm statistics recomputed
    before = {k: v.clone() for k, v in ck["model"].items()}
    # resume: only the extra steps of the last stage run, and only agg changes
    res2 = train(_cfg(tiny_data, out, steps=(2, 2, 2, 3)))
    assert res2["s2d"].get("resumed") and res2["agg"]["steps"] == 3
    after = torch.load(out / "model.pt", weights_only=True)["model"]
    changed = {k.split(".")[0] for k in after if not torch.equal(after[k], before[k])}
    assert changed == {"agg"}


def test_pifu_stage_and_variant_no_dp(tiny_data, tmp_path):
    res = train(_cfg(tiny_data, tmp_path / "pifu", stages=("pifu",), steps=(2,),
                     net=tiny_config(variant="pifu").to_dict()))
    assert res["pifu"]["steps"] == 2
    res = train(_cfg(tiny_data, tmp_path / "nodp", net=tiny_config(variant="no-dp").to_dict()))
    assert set(res) == {"single", "agg"}  # no Sketch2Depth to train


def test_mismatched_config_refuses_to_resume(tiny_data, tmp_path):
    out = tmp_path / "run"
    train(_cfg(tiny_data, out, stages=("s2d",), steps=(1,)))
    with pytest.raises(ValueError, match="another network config"):
        train(_cfg(tiny_data, out, stages=("s2d",), steps=(2,), net=tiny_config(ngf=4).to_dict()))


def test_a_checkpoint_from_before_a_new_config_key_still_resumes(tiny_data, tmp_path):
    from model.trainutil import save_checkpoint

    out = tmp_path / "run"
    train(_cfg(tiny_data, out, stages=("s2d",), steps=(1,)))
    ck = torch.load(out / "model.pt", weights_only=True)
    del ck["net_config"]["later_depth"]  # as a run started before the key existed
    ck.pop("format", None)
    save_checkpoint(out / "model.pt", **ck)
    res = train(_cfg(tiny_data, out, stages=("s2d",), steps=(2,)))
    assert res["s2d"]["steps"] == 2


@pytest.mark.parametrize("mode", ["sketch", "silhouette"])
def test_agg_stage_trains_with_each_later_depth_mode(tiny_data, tmp_path, mode, monkeypatch):
    from model.nets.pipeline import GASketch

    calls = []
    orig = GASketch.depth_in_silhouette

    def spy(self, *a, **k):
        calls.append(1)
        return orig(self, *a, **k)

    monkeypatch.setattr(GASketch, "depth_in_silhouette", spy)
    out = tmp_path / mode
    res = train(_cfg(tiny_data, out, stages=("agg",), steps=(2,), net=tiny_config(later_depth=mode).to_dict()))
    assert res["agg"]["steps"] == 2
    assert bool(calls) == (mode == "silhouette")
    assert torch.load(out / "model.pt", weights_only=True)["net_config"]["later_depth"] == mode


def test_export_and_safe_loading(tiny_data, tmp_path):
    from model.train import export_weights

    out = tmp_path / "run"
    train(_cfg(tiny_data, out, stages=("s2d",), steps=(1,)))
    p = export_weights(out, tmp_path / "w.pt", {"data": "three test solids"})
    b = load_bundle(p)
    assert b["description"]["data"] == "three test solids"
    model, desc = load_model(p)
    assert desc["category"] == "chair" and not model.training
    (tmp_path / "bad.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(WeightsError, match="bad.pt.*corrupt"):
        load_model(tmp_path / "bad.pt")
    with pytest.raises(WeightsError, match="does not exist"):
        load_model(tmp_path / "missing.pt")
    # a bundle whose tensors do not match its config
    b["net_config"]["ngf"] = 4
    torch.save(b, tmp_path / "mismatch.pt")
    with pytest.raises(WeightsError, match="does not match"):
        load_model(tmp_path / "mismatch.pt")


def test_weights_command_names_a_bundle_and_refuses_bad_files_clearly(demo_bundle, tmp_path, capsys, monkeypatch):
    import hashlib
    import pickle

    from model import weights

    info = weights.bundle_info(demo_bundle)
    b = load_bundle(demo_bundle)
    assert info["sha256"] == hashlib.sha256(demo_bundle.read_bytes()).hexdigest()
    assert info["n_tensors"] == len(b["state_dict"]) and 0 < info["n_int8"] < info["n_tensors"]
    assert info["values"] == sum(v.numel() for v in b["state_dict"].values())
    assert info["grid"] == 32 and info["description"] == {"note": "test demo model"}
    assert main_cli(["weights", str(demo_bundle)]) == 0
    out = capsys.readouterr().out
    assert f"tiny.pt:\n  file: {demo_bundle}" in out and info["sha256"] in out
    assert "note: test demo model" in out and "32\u00b3 feature grid" in out
    assert main_cli(["weights", "--json", str(demo_bundle)]) == 0
    assert json.loads(capsys.readouterr().out)[0]["sha256"] == info["sha256"]
    # bad files: one line naming the file and why, never the advice to load it unsafely
    (tmp_path / "plain.pt").write_bytes(pickle.dumps({"a": 1}))
    for name, why in (("missing.pt", "does not exist"), ("plain.pt", "refused by the safe loader")):
        assert main_cli(["weights", str(tmp_path / name)]) == 2
        err = capsys.readouterr().err
        assert name in err and why in err and "weights_only=False" not in err and len(err.splitlines()) == 1
    # no argument: every category's bundled file, and a line for a category without one
    shutil.copy(demo_bundle, tmp_path / "chair.pt")
    monkeypatch.setattr(weights, "WEIGHTS_DIR", tmp_path)
    assert main_cli(["weights"]) == 0
    out = capsys.readouterr().out
    assert "chair:\n  file:" in out and info["sha256"] in out
    assert f"airplane: no trained weights yet (expected {tmp_path / 'airplane.pt'})" in out


def test_export_can_set_the_bundles_later_depth(tiny_data, tmp_path):
    from model.session import Session

    out = tmp_path / "run"
    train(_cfg(tiny_data, out, stages=("s2d",), steps=(1,)))
    assert main_cli(["export-weights", "--run", str(out), "--out", str(tmp_path / "w.pt"),
                     "--later-depth", "silhouette"]) == 0
    model, desc = load_model(tmp_path / "w.pt")
    assert model.cfg.later_depth == "silhouette" and "trained with reference" in desc["later_depth"]
    assert Session("chair", model=model).later_depth == "silhouette"
    plain, desc = load_model(export_weights_(out, tmp_path / "p.pt", {}))
    assert plain.cfg.later_depth == "reference" and "later_depth" not in desc


def test_simulated_reference_depths_are_plausible():
    d = torch.ones(8, 1, 64, 64)
    d[:, :, 16:48, 16:48] = 0.4
    ref = simulate_reference(d, torch.Generator().manual_seed(0))
    assert ref.shape == d.shape and ref.min() >= 0 and ref.max() <= 1
    fg_true, fg_ref = d < 1, ref < 1
    ious = [(fg_true[i] & fg_ref[i]).sum() / max((fg_true[i] | fg_ref[i]).sum(), 1) for i in range(8)]
    assert any(i < 0.99 for i in ious)  # some are corrupted
    assert np.mean([float(i) for i in ious]) > 0.4  # but mostly right


def test_ddp_two_cpu_processes(tiny_data, tmp_path):
    out = tmp_path / "ddp"
    cfg = _cfg(tiny_data, out, stages=("single",), steps=(2,), batch=1)
    (tmp_path / "cfg.json").write_text(json.dumps(cfg.to_dict()))
    code = (
        "import json, sys; from model.train import TrainConfig, train\n"
        "d = json.load(open(sys.argv[1]))\n"
        "d = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}\n"
        "print(train(TrainConfig(**d)))\n"
    )
    script = tmp_path / "run_ddp.py"
    script.write_text(code)
    # --standalone: a free port. A gloo worker has aborted twice (SIGABRT, "terminate called
    # without an active exception": once in a full local run under load, once in CI; not in 16
    # runs under load on 2026-12-17). A failed attempt is reported
    # as a warning and the run made again from scratch; two failures fail the test.
    # PYTHONFAULTHANDLER prints the Python stack of a process that aborts.
    env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=str(ROOT), PYTHONFAULTHANDLER="1")
    cmd = [sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc_per_node", "2", str(script),
           str(tmp_path / "cfg.json")]
    for attempt in range(2):
        r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=240, cwd=ROOT)
        if r.returncode == 0:
            break
        warnings.warn(f"DDP smoke test, attempt {attempt + 1} failed (rc {r.returncode}):\n{r.stderr[-3000:]}", stacklevel=1)
        shutil.rmtree(out, ignore_errors=True)
    assert r.returncode == 0, r.stderr[:3000] + "\n...\n" + r.stderr[-3000:] + "\nstdout:\n" + r.stdout[-2000:]
    ck = torch.load(out / "model.pt", weights_only=True)
    assert ck["stage_steps"]["single"] == 2
    rows = (out / "single.csv").read_text().strip().splitlines()
    assert len(rows) == 3  # header + 2 steps, written once (by rank 0)


def test_cosine_learning_rate_schedule():
    from model.train import TrainConfig, stage_lr

    flat = TrainConfig(category="chair", data=("x",), out="y", lr=1e-3)
    assert stage_lr(flat, 0, 100) == stage_lr(flat, 99, 100) == 1e-3
    cos = TrainConfig(category="chair", data=("x",), out="y", lr=1e-3, lr_min=1e-5)
    lrs = [stage_lr(cos, s, 100) for s in range(100)]
    assert lrs[0] == pytest.approx(1e-3) and lrs[-1] == pytest.approx(1e-5)
    assert lrs[50] == pytest.approx(0.5 * (1e-3 + 1e-5), rel=0.05)
    assert all(a >= b for a, b in zip(lrs, lrs[1:]))


def test_int8_bundles_round_trip_and_old_format_still_loads(tmp_path):
    import io

    from model.nets import build_model
    from model.weights import KIND, QUANT_MIN, quantize, save_bundle

    cfg = tiny_config()
    sd = build_model(cfg).state_dict()
    p = save_bundle(tmp_path / "q.pt", sd, cfg.to_dict(), {"data": "x"})
    f16 = save_bundle(tmp_path / "f.pt", sd, cfg.to_dict(), {"data": "x"}, quantized=False)
    assert p.stat().st_size < 0.7 * f16.stat().st_size
    back = load_bundle(p)["state_dict"]
    assert set(back) == set(sd)
    n_quant = 0
    for k, v in sd.items():
        if not torch.is_floating_point(v):
            continue
        err = (back[k] - v.float()).abs().reshape(v.shape[0], -1) if v.ndim else (back[k] - v).abs()
        if v.ndim >= 2 and v.numel() >= QUANT_MIN:
            n_quant += 1
            bound = v.float().abs().reshape(v.shape[0], -1).amax(1, keepdim=True) / 127 * 0.5 + 1e-6
            assert bool((err <= bound).all()), k
        else:
            assert float(err.max()) <= 1e-3 * max(float(v.abs().max()), 1.0), k
    assert n_quant > 0
    q = quantize(torch.tensor([[1.0, -0.5, 0.0], [0.0, 0.0, 0.0]]))
    assert q["q"].dtype == torch.int8 and q["q"][0].tolist() == [127, -64, 0] and q["q"][1].tolist() == [0, 0, 0]
    # a format-1 bundle (all fp16, as the first bundled weights were written) still loads
    old = {"format": 1, "kind": KIND, "net_config": cfg.to_dict(),
           "state_dict": {k: (v.half() if torch.is_floating_point(v) else v) for k, v in sd.items()},
           "description": {}}
    buf = io.BytesIO()
    torch.save(old, buf)
    (tmp_path / "old.pt").write_bytes(buf.getvalue())
    model, _ = load_model(tmp_path / "old.pt")
    old["format"] = 9
    torch.save(old, tmp_path / "future.pt")
    with pytest.raises(WeightsError, match="format 9.*reads formats 1, 2"):
        load_model(tmp_path / "future.pt")


def test_single_stage_can_draw_views_from_the_whole_grid(tiny_data, tmp_path):
    from model.data.dataset import INFORMATIVE, MultiViewShapes

    inf = MultiViewShapes([tiny_data], "train", n_views=1, n_points=10)
    anyv = MultiViewShapes([tiny_data], "train", n_views=1, n_points=10, first_views="all")
    firsts_inf, firsts_any = set(), set()
    for epoch in range(40):
        inf.set_epoch(epoch)
        anyv.set_epoch(epoch)
        firsts_inf.add(int(inf[0]["views"][0]))
        firsts_any.add(int(anyv[0]["views"][0]))
    assert firsts_inf <= set(INFORMATIVE)
    assert firsts_any - set(INFORMATIVE)  # views outside the informative set come up
    with pytest.raises(ValueError, match="first_views"):
        MultiViewShapes([tiny_data], "train", first_views="front")
    out = tmp_path / "run"
    train(_cfg(tiny_data, out, stages=("single",), steps=(2,), single_first_views="all"))
    assert json.loads((out / "config.json").read_text())["single_first_views"] == "all"


def test_sketch2depth_losses_keep_the_mask_out_of_the_depth_terms():
    """The v2 failure: an L1 on the soft composite depth let the mask sit below 0.5 on the shape,
    so the hard mask (inference) was empty. Now the depth terms see only the raw depth head on
    the ground-truth foreground, the mask only BCE + Dice, and mask_iou reports the hard mask."""
    from model.train import s2d_losses

    g = torch.Generator().manual_seed(0)
    fg = torch.zeros(2, 1, 32, 32)
    fg[:, :, 8:24, 6:20] = 1
    gt_d = torch.rand(2, 1, 32, 32, generator=g) * 0.5 + 0.2
    batch = {"depth": torch.where(fg > 0, gt_d, torch.ones_like(gt_d)),
             "normal": torch.zeros(2, 3, 32, 32)}
    cfg = TrainConfig(category="chair", data=("x",), out="y")
    d = torch.rand(2, 1, 32, 32, generator=g)
    low = fg * 0.4 + 0.01  # the v2 solution: soft mask below 0.5 on the shape
    good = fg * 0.98 + 0.01
    lo, hi = s2d_losses(d, low, batch, cfg), s2d_losses(d, good, batch, cfg)
    assert torch.isclose(lo["l1"], hi["l1"]) and torch.isclose(lo["normal"], hi["normal"])
    assert lo["loss"] > hi["loss"]  # the mask terms prefer the mask that survives the 0.5 cut
    assert float(lo["mask_iou"]) == 0.0 and float(hi["mask_iou"]) == 1.0
    exact = s2d_losses(batch["depth"], good, batch, cfg)
    assert float(exact["l1"]) == 0.0 and float(exact["l1_hard"]) < 1e-6


def test_occupancy_loss_weights_inside_points():
    """pos weight 1 is the plain BCE; w multiplies the inside points' terms only, so a model that
    is unsure about a thin part (p = 0.4 inside) pays more, and an outside point's loss is unchanged."""
    import torch.nn.functional as F

    from model.train import occupancy_loss

    logits = torch.tensor([[0.0, -0.4, 0.3, 1.0]])
    occ = torch.tensor([[1.0, 1.0, 0.0, 0.0]])
    plain = TrainConfig(category="chair", data=("x",), out="y")
    w2 = TrainConfig(category="chair", data=("x",), out="y", occ_pos_weight=2.0)
    assert torch.isclose(occupancy_loss(logits, occ, plain), F.binary_cross_entropy_with_logits(logits, occ))
    per = F.binary_cross_entropy_with_logits(logits, occ, reduction="none")
    expect = (per * torch.tensor([[2.0, 2.0, 1.0, 1.0]])).mean()
    assert torch.isclose(occupancy_loss(logits, occ, w2), expect)


def test_init_from_ours_for_another_aggregation_copies_all_but_agg(tmp_path):
    """Table 5's ablations share ours' Sketch2Depth, lifting and IF-Net: --init-from an ours run
    into the updater (or a residual agg) copies everything except agg; no-dp cannot start there."""
    from model.nets import GASketch
    from model.train import init_from_weights
    from model.trainutil import save_checkpoint

    torch.manual_seed(2)
    ours = GASketch(tiny_config())
    run = tmp_path / "run"
    save_checkpoint(run / "model.pt", model=ours.state_dict(), net_config=ours.cfg.to_dict(), stage="agg",
                    stage_steps={"agg": 1}, category="chair")
    for cfg in (tiny_config(variant="updater"), tiny_config(agg_residual=True)):
        other = GASketch(cfg)
        agg_before = {k: v.clone() for k, v in other.agg.state_dict().items()}
        rep = init_from_weights(other, run)
        assert rep["copied"] == sum(1 for k in ours.state_dict() if not k.startswith("agg."))
        for k, v in ours.state_dict().items():
            if not k.startswith("agg."):
                assert torch.equal(other.state_dict()[k], v), k
        for k, v in other.agg.state_dict().items():
            assert torch.equal(v, agg_before[k]), k
    with pytest.raises(ValueError, match="differs in variant"):
        init_from_weights(GASketch(tiny_config(variant="no-dp")), run)


def test_stroke_width_augmentation_redraws_with_a_uniform_pen(tiny_data, tmp_path):
    """lines.restroke: a 1 px skeleton inside the strokes, wider pens contain narrower ones;
    the datasets redraw sketches only when asked, and a blank sketch stays blank."""
    from model.data.dataset import MultiViewShapes, SketchViews, augment_strokes
    from model.lines import restroke

    plain = SketchViews([tiny_data], "train")
    sk = plain[3]["sketch"][0].numpy()
    w1, w2, w3 = (restroke(sk, w) for w in (1, 2, 3))
    assert w1.sum() > 0 and np.all(sk[w1 > 0] > 0)  # the skeleton lies on the strokes
    assert w1.sum() < w2.sum() < w3.sum() and np.all(w2[w1 > 0] > 0) and np.all(w3[w2 > 0] > 0)
    with pytest.raises(ValueError):
        restroke(sk, 0)
    rng = np.random.default_rng(0)
    assert augment_strokes(np.zeros_like(sk), 1.0, rng).sum() == 0
    assert augment_strokes(sk, 0.0, rng) is sk
    aug = SketchViews([tiny_data], "train", stroke_aug=1.0)
    assert not torch.equal(aug[3]["sketch"], plain[3]["sketch"])
    assert torch.equal(aug[3]["depth"], plain[3]["depth"])
    a = MultiViewShapes([tiny_data], "train", n_views=2, n_points=10, stroke_aug=1.0)[0]
    b = MultiViewShapes([tiny_data], "train", n_views=2, n_points=10)[0]
    assert torch.equal(a["views"], b["views"]) and not torch.equal(a["sketch"], b["sketch"])
    out = tmp_path / "run"
    train(_cfg(tiny_data, out, stages=("s2d", "single"), steps=(2, 2), stroke_aug=0.5))
    assert json.loads((out / "config.json").read_text())["stroke_aug"] == 0.5


def test_batchnorm_recalibration_is_the_plain_average_over_the_batches():
    from model.train import recalibrate_batchnorm

    torch.manual_seed(0)
    net = torch.nn.Sequential(torch.nn.Conv2d(1, 3, 1), torch.nn.BatchNorm2d(3))
    batches = [torch.randn(4, 1, 5, 5) * (i + 1) + i for i in range(5)]
    with torch.no_grad():
        means = [net[0](b).mean((0, 2, 3)) for b in batches[:3]]
    assert recalibrate_batchnorm(net, iter(batches), net, 3) == 3
    bn = net[1]
    torch.testing.assert_close(bn.running_mean, torch.stack(means).mean(0))
    assert bn.momentum == 0.1 and not net.training and int(bn.num_batches_tracked) == 3
    assert recalibrate_batchnorm(net, iter(batches[:2]), net, 10) == 2  # runs out of batches


def test_train_cli_passes_the_pos_weight_to_the_run(tiny_data, tmp_path):
    """`train --pos-weight 2` reaches TrainConfig.occ_pos_weight (saved in config.json) and the
    single stage trains with it."""
    from model.cli import main

    out = tmp_path / "run"
    rc = main(["train", "--category", "chair", "--data", str(tiny_data), "--out", str(out), "--stages", "single",
               "--steps", "1", "--batch", "2", "--points", "256", "--fp32", "--pos-weight", "2",
               "--net", json.dumps(tiny_config().to_dict())])
    assert rc in (0, None)
    assert json.loads((out / "config.json").read_text())["occ_pos_weight"] == 2.0
    assert torch.load(out / "model.pt", weights_only=True)["stage_steps"]["single"] == 1


def _same_weights_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location("same_weights", ROOT / "scripts" / "same_weights.py")
    sw = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(sw)
    return sw


def test_same_weights_script_tells_identical_runs_from_different_ones(tmp_path):
    from model.trainutil import save_checkpoint

    sw = _same_weights_script()
    torch.manual_seed(0)
    a = {"w": torch.randn(3, 4), "n": torch.tensor(5)}
    b = {k: v.clone() for k, v in a.items()}
    save_checkpoint(tmp_path / "a.pt", model=a)
    save_checkpoint(tmp_path / "b.pt", model=b)
    assert sw.main([str(tmp_path / "a.pt"), str(tmp_path / "b.pt")]) == 0
    b["w"][1, 2] += 1e-6
    r = sw.compare(a, b)
    assert r["differ"] == ["w"] and r["equal"] == 1 and 0 < r["max_abs"] < 1e-5
    save_checkpoint(tmp_path / "b.pt", model=b)
    assert sw.main([str(tmp_path / "a.pt"), str(tmp_path / "b.pt")]) == 1
    assert sw.compare(a, {"w": a["w"]})["only_a"] == ["n"]
    assert sw.main([str(tmp_path / "a.pt"), str(tmp_path / "b.pt"), "--only", "n"]) == 0


def test_same_weights_compares_a_checkpoint_with_a_bundle_as_the_bundle_stores_it(tmp_path, capsys):
    from model.trainutil import save_checkpoint
    from model.weights import save_bundle

    sw = _same_weights_script()
    torch.manual_seed(0)
    sd = {"k.weight": torch.randn(16, 8, 3, 3), "k.bias": torch.randn(16), "n": torch.tensor(3)}
    save_checkpoint(tmp_path / "run.pt", model=sd)
    save_bundle(tmp_path / "b.pt", sd, {}, {})
    save_bundle(tmp_path / "b1.pt", sd, {}, {}, quantized=False)
    for bundle in ("b.pt", "b1.pt"):  # format 2 (int8 kernel) and all-fp16, either order
        assert sw.main([str(tmp_path / "run.pt"), str(tmp_path / bundle)]) == 0
        assert sw.main([str(tmp_path / bundle), str(tmp_path / "run.pt")]) == 0
    assert "k.weight#scale" in sw._read(tmp_path / "b.pt")[0]
    capsys.readouterr()
    # a drift far below the int8 step still moves the channel's scale (its largest |weight|)
    drift = {k: v.clone() for k, v in sd.items()}
    i = drift["k.weight"][2].abs().argmax()
    drift["k.weight"][2].view(-1)[i] *= 1.0 + 1e-3
    save_checkpoint(tmp_path / "drift.pt", model=drift)
    assert sw.main([str(tmp_path / "drift.pt"), str(tmp_path / "b.pt")]) == 1
    out = capsys.readouterr().out
    assert "differs: k.weight#scale" in out and "as a bundle stores them" in out
    assert sw.main([str(tmp_path / "drift.pt"), str(tmp_path / "b.pt"), "--only", "k.bias"]) == 0
    assert sw.main([str(tmp_path / "b.pt"), str(tmp_path / "b1.pt")]) == 1  # int8 against fp16: refused


def test_same_weights_chain_compares_every_stage_and_waits_for_unfinished_ones(tmp_path, capsys):
    from model.trainutil import save_checkpoint

    sw = _same_weights_script()
    torch.manual_seed(0)
    w = {"w": torch.randn(3, 4)}

    def stage(prefix, name, steps, model):
        (tmp_path / f"{prefix}_{name}").mkdir(exist_ok=True)
        save_checkpoint(tmp_path / f"{prefix}_{name}" / "model.pt", model=model, stage_steps={"single": steps},
                        stage_seconds={"single": 10.0})

    for prefix in ("a", "a_r"):
        stage(prefix, "g32", 5, w)
    stage("a", "agg", 4, w)
    stage("a_r", "agg", 2, {"w": w["w"] + 1})  # still training: not a difference
    assert sw.main(["--chain", str(tmp_path / "a"), str(tmp_path / "a_r")]) == 0
    out = capsys.readouterr().out
    assert "g32: 1/1 tensors bit-for-bit equal" in out and "B still training" in out
    assert "r_g32" not in out  # B's folders are not A's stages
    stage("a_r", "agg", 4, {"w": w["w"] + 1})
    assert sw.main(["--chain", str(tmp_path / "a"), str(tmp_path / "a_r")]) == 1
    assert sw.main(["--chain", str(tmp_path / "none"), str(tmp_path / "a_r")]) == 1
    # an older checkpoint without stage_seconds: its CSV's clock restarted at a resume, the segments add up
    (tmp_path / "old").mkdir()
    (tmp_path / "old" / "single.csv").write_text("step,seconds,loss\n25,100.0,1\n50,200.0,1\n50,10.0,1\n75,60.0,1\n")
    assert sw._seconds({}, tmp_path / "old") == "260" and sw._seconds({}, tmp_path / "a_g32") == "?"


def test_init_from_another_later_depth_copies_every_tensor(tiny_data, tmp_path):
    src = tmp_path / "src"
    train(_cfg(tiny_data, src, stages=("single",), steps=(1,)))
    dst = tmp_path / "dst"
    train(_cfg(tiny_data, dst, stages=("agg",), steps=(1,), init_from=str(src / "model.pt"),
               net=tiny_config(later_depth="silhouette").to_dict()))
    a = torch.load(src / "model.pt", weights_only=True)["model"]
    b = torch.load(dst / "model.pt", weights_only=True)["model"]
    same = {k.split(".")[0] for k in a if torch.equal(a[k], b[k])}
    assert {"s2d_first", "s2d_ref", "lifting", "ifnet"} <= same  # frozen and copied; agg trained on


def test_single_and_agg_stages_leave_sketch2depth_bit_for_bit(tiny_data, tmp_path):
    """The single-view and agg stages run t and t* frozen, BatchNorm statistics included (scripts/
    retrain_airplane.sh relies on it: a chain of those stages hands on t and t* exactly as it got them)."""
    src = tmp_path / "src"
    train(_cfg(tiny_data, src, stages=("s2d", "s2d_ref"), steps=(2, 2)))
    dst = tmp_path / "dst"
    train(_cfg(tiny_data, dst, stages=("single", "agg"), steps=(2, 2), init_from=str(src / "model.pt"),
               init_modules=("s2d_first", "s2d_ref")))
    a = torch.load(src / "model.pt", weights_only=True)["model"]
    b = torch.load(dst / "model.pt", weights_only=True)["model"]
    s2d = [k for k in a if k.startswith(("s2d_first.", "s2d_ref."))]
    assert any("running_mean" in k for k in s2d)
    assert all(torch.equal(a[k], b[k]) for k in s2d)
    assert not all(torch.equal(a[k], b[k]) for k in a if k.startswith("ifnet."))  # the single stage trained


def test_single_stage_lifts_the_true_depth_when_asked(tiny_data, tmp_path, monkeypatch):
    """`train --single-depth true` reaches TrainConfig.single_depth, and the single stage then lifts
    the batch's true depth and never runs t; the default runs t."""
    from model.train import Trainer

    calls = []
    real = Trainer._predicted_depth
    monkeypatch.setattr(Trainer, "_predicted_depth", lambda self, *a, **k: calls.append(1) or real(self, *a, **k))
    out = tmp_path / "oracle"
    rc = main_cli(["train", "--category", "chair", "--data", str(tiny_data), "--out", str(out), "--stages", "single",
                   "--steps", "2", "--batch", "2", "--points", "256", "--fp32", "--single-depth", "true",
                   "--net", json.dumps(tiny_config().to_dict())])
    assert rc in (0, None) and not calls
    assert json.loads((out / "config.json").read_text())["single_depth"] == "true"
    train(_cfg(tiny_data, tmp_path / "predicted", stages=("single",), steps=(2,)))
    assert len(calls) == 2
    with pytest.raises(ValueError, match="single_depth"):
        train(_cfg(tiny_data, tmp_path / "bad", stages=("single",), steps=(1,), single_depth="gt"))


def test_oracle_depth_script_feeds_the_asked_depth(demo, tmp_path):
    """scripts/oracle_depth.py's override: 'gt' returns the true map, 'flat' one constant (the true
    mean) inside t's silhouette, 't' and every later view (a reference given) are t's own; its
    --compare means an eval JSON over the same shapes."""
    import importlib.util

    from model.cameras import BG_DEPTH, View

    spec = importlib.util.spec_from_file_location("oracle_depth", ROOT / "scripts" / "oracle_depth.py")
    od = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(od)
    model = demo.model
    gt = np.full((256, 256), BG_DEPTH, np.float32)
    gt[64:192, 96:160] = np.linspace(0.2, 0.6, 64, dtype=np.float32)[None]
    sk = torch.zeros(1, 1, 256, 256)
    sk[..., 64:192, 96] = sk[..., 64:192, 159] = 1.0
    views = [View(30.0, 15.0)]
    with torch.inference_mode():
        own = model.depth(sk, views, hard=True)
        assert torch.equal(od.depth_override(model, "gt", gt)(sk, views, hard=True)[0, 0], torch.from_numpy(gt))
        assert torch.equal(od.depth_override(model, "t", gt)(sk, views, hard=True), own)
        ref = torch.ones(1, 1, 256, 256)
        assert torch.equal(od.depth_override(model, "gt", gt)(sk, views, ref, hard=True),
                           model.depth(sk, views, ref, hard=True))
        flat = od.depth_override(model, "flat", gt)(sk, views, hard=True)[0, 0]
    sil = own[0, 0] < BG_DEPTH
    assert sil.any() and torch.equal(flat < BG_DEPTH, sil)
    assert torch.allclose(flat[sil], torch.tensor(float(gt[gt < BG_DEPTH].mean())))
    res = {"variant": "no-dp", "per_shape": [{"id": f"s{i}", "1": {"iou": i / 10, "cd": i, "nc": 1.0}} for i in range(4)]}
    p = tmp_path / "r.json"
    p.write_text(json.dumps(res))
    variant, m = od.one_view_means(p, ["s1", "s3"])
    assert variant == "no-dp" and m["iou"] == pytest.approx(0.2) and m["cd"] == pytest.approx(2.0)
    with pytest.raises(SystemExit, match="lacks 1"):
        od.one_view_means(p, ["s1", "s9"])
    path = ROOT / "results" / "v6" / "airplane_test_no-dp.json"
    assert path.exists()  # the file the docstring's example compares with is committed


def test_init_modules_copies_only_the_named_parts_across_configs(tiny_data, tmp_path):
    """`--init-from W --init-modules s2d_first,s2d_ref`: a single-view network from scratch on
    W's Sketch2Depth, at another grid; the other parts keep their fresh initialisation. Parts the
    network lacks, unknown names and a missing --init-from are refused."""
    from model.nets import GASketch
    from model.train import init_from_weights

    src = tmp_path / "src"
    train(_cfg(tiny_data, src, stages=("s2d", "single"), steps=(1, 1)))
    a = torch.load(src / "model.pt", weights_only=True)["model"]
    torch.manual_seed(5)
    fresh = GASketch(tiny_config(grid=24))
    before = {k: v.clone() for k, v in fresh.state_dict().items()}
    with pytest.raises(ValueError, match="differs in grid"):
        init_from_weights(fresh, src)
    rep = init_from_weights(fresh, src, modules=("s2d_first", "s2d_ref"))
    assert rep["copied"] == sum(1 for k in a if k.startswith(("s2d_first.", "s2d_ref.")))
    for k, v in fresh.state_dict().items():
        if k.startswith(("s2d_first.", "s2d_ref.")):
            assert torch.equal(v, a[k]), k
        else:
            assert torch.equal(v, before[k]), k
    assert not torch.equal(a["lifting.conv_0.weight"], before["lifting.conv_0.weight"])
    with pytest.raises(ValueError, match="has no s2d_first"):
        init_from_weights(GASketch(tiny_config(variant="no-dp")), src, modules=("s2d_first",))
    with pytest.raises(ValueError, match="choose among"):
        init_from_weights(GASketch(tiny_config()), src, modules=("unet",))
    with pytest.raises(ValueError, match=r"reads \[S, D, z\], this one \[S, z\]"):
        init_from_weights(GASketch(tiny_config(variant="no-dp")), src, modules=("lifting", "ifnet"))
    with pytest.raises(ValueError, match="needs init_from"):
        train(_cfg(tiny_data, tmp_path / "bad", stages=("single",), steps=(1,), init_modules=("lifting",)))

    out = tmp_path / "g24"
    rc = main_cli(["train", "--category", "chair", "--data", str(tiny_data), "--out", str(out), "--stages", "single",
                   "--steps", "1", "--batch", "2", "--points", "256", "--fp32", "--init-from", str(src),
                   "--init-modules", "s2d_first,s2d_ref", "--net", json.dumps(tiny_config(grid=24).to_dict())])
    assert rc in (0, None)
    assert json.loads((out / "config.json").read_text())["init_modules"] == ["s2d_first", "s2d_ref"]
    b = torch.load(out / "model.pt", weights_only=True)["model"]
    assert all(torch.equal(b[k], a[k]) for k in a if k.startswith("s2d_first."))
    nodp = tmp_path / "nodp"  # a no-dp source has no Sketch2Depth to copy
    train(_cfg(tiny_data, nodp, stages=("single",), steps=(1,), net=tiny_config(variant="no-dp").to_dict()))
    with pytest.raises(ValueError, match="missing: s2d_first"):
        init_from_weights(GASketch(tiny_config()), nodp, modules=("s2d_first",))


@pytest.mark.parametrize("stage", ["single", "agg"])
def test_a_stage_cut_mid_epoch_resumes_as_if_never_cut(stage, tiny_data, tmp_path, monkeypatch):
    """Three shapes at batch 1 make 3 steps an epoch: cut after step 4 (inside the second epoch),
    the resumed run must give the very tensors of an uncut one (data order, views, points and the
    agg stage's random view counts all carry on where they were)."""
    from model.train import Trainer

    kw = dict(stages=(stage,), steps=(8,), batch=1, ckpt_every=0.0, net=tiny_config(variant="no-dp").to_dict())
    train(_cfg(tiny_data, tmp_path / "whole", **kw))
    whole = torch.load(tmp_path / "whole" / "model.pt", weights_only=True)["model"]

    step_fn, calls = getattr(Trainer, f"_step_{stage}"), []

    def cut(self, *a):
        calls.append(1)
        if len(calls) == 5:
            raise KeyboardInterrupt  # the session stops during step 5
        return step_fn(self, *a)

    monkeypatch.setattr(Trainer, f"_step_{stage}", cut)
    with pytest.raises(KeyboardInterrupt):
        train(_cfg(tiny_data, tmp_path / "cut", **kw))
    ck = torch.load(tmp_path / "cut" / "model.pt", weights_only=True)
    assert ck["stage_steps"][stage] == 4 and ck["stage_seconds"][stage] > 0
    # a row logged after the last checkpoint (the cut run got to step 5 before that save): logged again
    csv_path = tmp_path / "cut" / f"{stage}.csv"
    with open(csv_path, "a") as f:
        f.write("5,1000000.0" + ",0.5" * (len(csv_path.read_text().splitlines()[0].split(",")) - 2) + "\n")
    monkeypatch.setattr(Trainer, f"_step_{stage}", step_fn)
    res = train(_cfg(tiny_data, tmp_path / "cut", **kw))
    assert res[stage]["steps"] == 8 and res[stage]["stage_seconds"] >= res[stage]["seconds"] > 0
    resumed = torch.load(tmp_path / "cut" / "model.pt", weights_only=True)["model"]
    assert [k for k in whole if not torch.equal(whole[k], resumed[k])] == []
    # the loss CSV has each step once, and its seconds go on from the cut run's instead of from 0
    rows = [line.split(",") for line in csv_path.read_text().splitlines()[1:]]
    assert [int(r[0]) for r in rows] == list(range(1, 9))
    secs = [float(r[1]) for r in rows]
    assert secs == sorted(secs) and secs[4] >= ck["stage_seconds"][stage] and secs[-1] < 1000000.0


def test_the_loss_row_in_progress_survives_a_cut(tiny_data, tmp_path, monkeypatch):
    """A row averages ``log_every`` steps; cut inside it (checkpoint at step 2, cut in step 3), the
    resumed run's row at step 4 is the uncut run's: the mean over steps 1-4, not only 3-4."""
    import csv

    from model.train import Trainer

    kw = dict(stages=("single",), steps=(8,), batch=1, ckpt_every=0.0, log_every=4,
              net=tiny_config(variant="no-dp").to_dict())
    train(_cfg(tiny_data, tmp_path / "whole", **kw))
    step_fn, calls = Trainer._step_single, []

    def cut(self, *a):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return step_fn(self, *a)

    monkeypatch.setattr(Trainer, "_step_single", cut)
    with pytest.raises(KeyboardInterrupt):
        train(_cfg(tiny_data, tmp_path / "cut", **kw))
    ck = torch.load(tmp_path / "cut" / "model.pt", weights_only=True)
    assert ck["stage_steps"]["single"] == 2 and ck["log_acc"]["n"] == 2 and ck["log_acc"]["step"] == 2
    monkeypatch.setattr(Trainer, "_step_single", step_fn)
    train(_cfg(tiny_data, tmp_path / "cut", **kw))

    def rows(run):
        with open(tmp_path / run / "single.csv") as f:
            return [{k: v for k, v in r.items() if k != "seconds"} for r in csv.DictReader(f)]

    whole, resumed = rows("whole"), rows("cut")
    assert [r["step"] for r in whole] == ["4", "8"]
    assert len(resumed) == 2 and resumed[0]["step"] == "4"
    for a, b in zip(whole, resumed):
        for k in a:
            assert float(a[k]) == pytest.approx(float(b[k]), rel=1e-6), (a["step"], k)


def test_loader_workers_see_each_epoch_as_the_main_process_does(tiny_data, tmp_path):
    """With ``workers`` > 0 the items of the second epoch (views, query points) must be that epoch's,
    as with ``workers`` = 0: persistent workers kept the dataset copy of the first epoch, so every
    epoch (and a resumed run, from the epoch it resumed in) repeated one epoch's draws."""
    kw = dict(stages=("single",), steps=(6,), batch=1, net=tiny_config(variant="no-dp").to_dict())
    train(_cfg(tiny_data, tmp_path / "w0", workers=0, **kw))
    train(_cfg(tiny_data, tmp_path / "w1", workers=1, **kw))
    a = torch.load(tmp_path / "w0" / "model.pt", weights_only=True)["model"]
    b = torch.load(tmp_path / "w1" / "model.pt", weights_only=True)["model"]
    assert [k for k in a if not torch.equal(a[k], b[k])] == []


def test_a_dataset_smaller_than_a_batch_is_a_clear_error_not_a_hang(tiny_data, tmp_path, monkeypatch):
    """Three training shapes at batch 4 (the default) make no full batch: the stage looped over
    empty epochs for ever. It must say so instead."""
    from model.data.dataset import MultiViewShapes

    epochs = []

    def set_epoch(self, epoch):
        epochs.append(epoch)
        if len(epochs) > 50:
            raise RuntimeError("the stage loops over empty epochs")
        self._epoch = epoch

    monkeypatch.setattr(MultiViewShapes, "set_epoch", set_epoch)
    with pytest.raises(ValueError, match=r"3 training items.*full batch of 4"):
        train(_cfg(tiny_data, tmp_path / "run", stages=("single",), steps=(2,), batch=4,
                   net=tiny_config(variant="no-dp").to_dict()))


def test_a_run_resumes_when_the_checkpoint_loads_onto_the_training_device(tiny_data, tmp_path, monkeypatch):
    """The trainer loads its checkpoint with ``map_location`` = the training device, which moves
    every tensor there; the per-step generator's state must still restore (``Generator.set_state``
    takes a CPU tensor only: a CUDA run crashed on every resume). ``meta`` stands in for the GPU."""
    import model.train as train_mod
    from model.train import Trainer

    kw = dict(stages=("agg",), steps=(4,), batch=1, ckpt_every=0.0, net=tiny_config(variant="no-dp").to_dict())
    train(_cfg(tiny_data, tmp_path / "whole", **kw))
    whole = torch.load(tmp_path / "whole" / "model.pt", weights_only=True)["model"]

    step_fn, calls = Trainer._step_agg, []

    def cut(self, *a):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return step_fn(self, *a)

    monkeypatch.setattr(Trainer, "_step_agg", cut)
    with pytest.raises(KeyboardInterrupt):
        train(_cfg(tiny_data, tmp_path / "cut", **kw))
    monkeypatch.setattr(Trainer, "_step_agg", step_fn)
    real = train_mod.load_checkpoint

    def onto_device(path, map_location=None):
        ck = real(path, map_location)
        if torch.is_tensor(ck.get("gen_state")):  # what map_location="cuda" does to it
            ck["gen_state"] = ck["gen_state"].to("meta")
        return ck

    monkeypatch.setattr(train_mod, "load_checkpoint", onto_device)
    train(_cfg(tiny_data, tmp_path / "cut", **kw))
    resumed = torch.load(tmp_path / "cut" / "model.pt", weights_only=True)["model"]
    assert [k for k in whole if not torch.equal(whole[k], resumed[k])] == []
