"""The training-chain scripts' commands parse with the real CLI (a dry run through scripts/ga_dry.sh),
so a renamed or removed flag breaks this test rather than hour nine of a retrain."""
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


def _dry_run(script: str, *args: str, **env: str) -> subprocess.CompletedProcess:
    """``scripts/<script>`` run with GA=scripts/ga_dry.sh: every command parsed by the real CLI, none run."""
    env = dict(os.environ, GA=str(ROOT / "scripts/ga_dry.sh"), PYTHON=sys.executable, **env)
    return subprocess.run(["bash", str(ROOT / "scripts" / script), *args], env=env,
                          capture_output=True, text=True, timeout=600)


def _dry_chain(prefix: Path, variant: str, **env: str) -> list[str]:
    """The commands ``retrain_grid.sh`` would run, parsed by the real CLI and not run."""
    r = _dry_run("retrain_grid.sh", variant, str(prefix), **env)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines()


def _refused(variant: str, message: str, **env: str) -> None:
    """retrain_grid.sh stops with exit status 2 and ``message`` before it runs anything."""
    r = _dry_run("retrain_grid.sh", variant, **env)
    assert r.returncode == 2 and message in r.stderr, r.stderr


@pytest.mark.parametrize("variant,n_train", [("ours", 7), ("no-dp", 6)])
def test_retrain_grid_chain_parses(tmp_path, variant, n_train):
    prefix = tmp_path / "grid"
    lines = _dry_chain(prefix, variant)
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert len(trains) == n_train, lines
    assert all(f"--variant {variant}" in ln for ln in trains)
    # each stage starts from the one before it
    for before, after in zip(trains, trains[1:]):
        out = before.split("--out ")[1].split()[0]
        if "--init-from" in after:
            assert f"--init-from {out}/model.pt" in after
    assert lines[-1].startswith(f"ga-sketching export-weights --run {prefix}_agg2 ")
    assert ("--later-depth silhouette" in lines[-1]) == (variant == "ours")
    desc = json.loads((Path(f"{prefix}_agg2") / "description.json").read_text())
    assert desc["recipe"].startswith(f"scripts/retrain_grid.sh {variant}:")


def test_retrain_grid_rejects_an_unknown_variant():
    _refused("avg", "variant must be ours or no-dp")


def test_retrain_grid_second_agg_depth_modes(tmp_path):
    prefix = tmp_path / "grid"
    lines = _dry_chain(prefix, "ours", AGG2_DEPTH="reference", USE_DEPTH="reference")
    agg2 = [ln for ln in lines if ln.startswith("ga-sketching train ") and f"--out {prefix}_agg2 " in ln]
    assert len(agg2) == 1 and '"later_depth": "reference"' in agg2[0]
    assert "--later-depth reference" in lines[-1]
    desc = json.loads((Path(f"{prefix}_agg2") / "description.json").read_text())
    assert "seed 1, reference later depths" in desc["recipe"]
    assert desc["recipe"].endswith("used with later_depth 'reference'")


def test_retrain_grid_rejects_an_unknown_depth_mode():
    _refused("ours", "must be reference or silhouette, not sketchy", AGG2_DEPTH="sketchy")


def test_retrain_grid_fourth_64_leg(tmp_path):
    prefix = tmp_path / "grid"
    lines = _dry_chain(prefix, "no-dp", G64D_STEPS="500")
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert len(trains) == 7, lines
    leg4 = [ln for ln in trains if f"--out {prefix}_g64d " in ln]
    assert len(leg4) == 1 and "--steps 500 " in leg4[0] and f"--init-from {prefix}_g64c/model.pt" in leg4[0]
    agg = [ln for ln in trains if f"--out {prefix}_agg " in ln]
    assert len(agg) == 1 and f"--init-from {prefix}_g64d/model.pt" in agg[0]
    desc = json.loads((Path(f"{prefix}_agg2") / "description.json").read_text())
    assert "a fourth 64^3 leg of 500 steps (lr 3e-4, seed 3)" in desc["recipe"]
    _refused("ours", "G64D_STEPS must be a whole number of steps", G64D_STEPS="five hundred")


def test_retrain_grid_other_data(tmp_path):
    """DATA=DIR trains every stage on DIR (e.g. a `data resample` folder), builds nothing, and says so
    in the bundle's description; a DIR without a split is refused before anything runs."""
    data = tmp_path / "airplane_tight25"
    data.mkdir()
    (data / "train.txt").write_text("a\nb\nc\n")
    prefix = tmp_path / "grid"
    lines = _dry_chain(prefix, "ours", DATA=str(data))
    assert not [ln for ln in lines if ln.startswith("ga-sketching data ")], lines
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert trains and all(f"--data {data} " in ln for ln in trains)
    desc = json.loads((Path(f"{prefix}_agg2") / "description.json").read_text())
    assert desc["data"] == f"{data} (its meta.json says how it was made), train split (3)"
    _refused("no-dp", "has no train.txt", DATA=str(tmp_path / "none"))


def test_retrain_grid_without_second_agg_stage(tmp_path):
    prefix = tmp_path / "grid"
    lines = _dry_chain(prefix, "ours", AGG2_STEPS="0")
    assert not [ln for ln in lines if f"--out {prefix}_agg2 " in ln], lines
    assert lines[-1].startswith(f"ga-sketching export-weights --run {prefix}_agg --out {prefix}_agg/airplane.pt ")
    desc = json.loads((Path(f"{prefix}_agg") / "description.json").read_text())
    assert "agg 400 steps (lr 1e-3, seed 0), no second agg stage;" in desc["recipe"]
    _refused("ours", "AGG2_STEPS must be a whole number of steps", AGG2_STEPS="-1")


def test_retrain_grid_seed_shift(tmp_path):
    """SEED_SHIFT=N moves every stage's seed by N (the 32³ and Sketch2Depth stages' default 0 too), and
    the bundle's description says which seeds; without it the seeds are the ones the bundles were made with."""
    def seeds(lines):
        trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
        return [int(ln.split("--seed ")[1].split()[0]) for ln in trains]
    base = seeds(_dry_chain(tmp_path / "a", "ours", G64D_STEPS="500"))
    assert base == [0, 0, 0, 1, 2, 3, 0, 1]  # s2d, g32, g64a-d, agg, agg2
    shifted = seeds(_dry_chain(tmp_path / "b", "ours", G64D_STEPS="500", SEED_SHIFT="10"))
    assert shifted == [s + 10 for s in base]
    desc = json.loads((tmp_path / "b_agg2" / "description.json").read_text())
    assert "(lr 1e-3, seed 10)" in desc["recipe"] and "seeds 10,11,12" in desc["recipe"]
    assert "seed 13)" in desc["recipe"] and "seed 11, silhouette later depths" in desc["recipe"]
    _refused("ours", "SEED_SHIFT must be a whole number", SEED_SHIFT="-3")


@pytest.mark.parametrize("cat,more_agg", [("chair", True), ("airplane", True), ("animal", False)])
def test_retrain_chain_parses(tmp_path, cat, more_agg):
    """``retrain.sh C``: the dataset build, the four stages in one train command, its export, and (chair,
    airplane) the second agg stage from that run's checkpoint and its export; seed 0 as the bundles were made."""
    run = tmp_path / "r"
    r = _dry_run("retrain.sh", cat, str(run))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == f"ga-sketching data build --category {cat} --count 200 --out data/{cat} --workers 2"
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert len(trains) == 1 + more_agg, lines
    assert f"--out {run} --stages s2d,s2d_ref,single,agg " in trains[0]
    assert all(ln.endswith("--seed 0") for ln in trains)
    exports = [ln.split("--out ")[1].split()[0] for ln in lines if ln.startswith("ga-sketching export-weights ")]
    assert exports == [f"{run}/{cat}.pt"] + ([f"{run}_agg/{cat}.pt"] if more_agg else [])
    if more_agg:
        assert f"--out {run}_agg --stages agg " in trains[1] and f"--init-from {run}/model.pt" in trains[1]
    last = run.parent / (run.name + ("_agg" if more_agg else "")) / "description.json"
    assert "seed" not in json.loads(last.read_text())["recipe"]


def test_retrain_seed_shift(tmp_path):
    """SEED_SHIFT=N seeds both of ``retrain.sh``'s train commands with N, and the descriptions say so."""
    run = tmp_path / "s"
    r = _dry_run("retrain.sh", "chair", str(run), SEED_SHIFT="10")
    assert r.returncode == 0, r.stderr
    trains = [ln for ln in r.stdout.splitlines() if ln.startswith("ga-sketching train ")]
    assert len(trains) == 2 and all(ln.endswith("--seed 10") for ln in trains)
    for d in (run, tmp_path / "s_agg"):
        assert "s2d_max_channels 64, seed 10" in json.loads((d / "description.json").read_text())["recipe"]
    bad = _dry_run("retrain.sh", "chair", str(run), SEED_SHIFT="x1")
    assert bad.returncode == 2 and "SEED_SHIFT must be a whole number" in bad.stderr, bad.stderr
    assert not bad.stdout


def test_chair_spread_trains_what_is_missing_then_checks_their_spread_and_each_run(tmp_path):
    """``chair_spread.sh``: the retrain command (seed 0 or 10) of each run without a bundle, then the three
    checks (``check_bundle.sh``, tested on its own above): seed 10 against seed 0 first, then each run against
    the bundled chair, sharing the evaluations they have in common where the CPU model is the same."""
    runs, out = tmp_path / "runs", tmp_path / "out"
    (runs / "chair_s0_agg").mkdir(parents=True)
    (runs / "chair_s0_agg" / "chair.pt").write_bytes(b"a bundle")  # seed 0 finished, seed 10 not
    r = _dry_run("chair_spread.sh", str(out), RUNS=str(runs), LOGS=str(tmp_path / "logs"), CHECK="echo check_bundle.sh")
    assert r.returncode == 0, r.stderr
    assert "chair_s0: finished" in r.stdout and "chair_s10: training" in r.stdout
    log = (tmp_path / "logs" / "chair_s10.log").read_text()
    assert f"--out {runs}/chair_s10 --stages s2d,s2d_ref,single,agg " in log and "--seed 10" in log
    checks = [ln for ln in r.stdout.splitlines() if ln.startswith("check_bundle.sh ")]
    assert checks == [f"check_bundle.sh chair {runs}/chair_s10_agg/chair.pt {out}/spread {runs}/chair_s0_agg/chair.pt",
                      f"check_bundle.sh chair {runs}/chair_s0_agg/chair.pt {out}/check_chair_s0",
                      f"check_bundle.sh chair {runs}/chair_s10_agg/chair.pt {out}/check_chair_s10"]
    # the spread's two evaluations are the runs' sides of their checks, the bundled chair's (the first check's
    # baseline) the second check's baseline: copied, not made again (a dry check makes none: written here)
    (runs / "chair_s10_agg").mkdir(parents=True, exist_ok=True)
    (runs / "chair_s10_agg" / "chair.pt").write_bytes(b"another bundle")
    for d, name in (("spread", "baseline"), ("spread", "bundle"), ("check_chair_s0", "baseline")):
        for part in ("test", "realval"):
            (out / d / f"{name}_{part}.json").write_text(json.dumps({"from": f"{d}/{name}_{part}"}))
    cpu = (out / "spread" / "cpu.txt").read_text()
    assert cpu.strip() and (out / "check_chair_s10" / "cpu.txt").read_text() == cpu
    r = _dry_run("chair_spread.sh", str(out), RUNS=str(runs), LOGS=str(tmp_path / "logs"), CHECK="echo check_bundle.sh")
    assert r.returncode == 0, r.stderr
    assert "training" not in r.stdout and "chair_s10: finished" in r.stdout

    def origin(d, f):
        return json.loads((out / d / f).read_text())["from"]
    for part in ("test", "realval"):
        assert origin("check_chair_s0", f"bundle_{part}.json") == f"spread/baseline_{part}"
        assert origin("check_chair_s10", f"bundle_{part}.json") == f"spread/bundle_{part}"
        assert origin("check_chair_s10", f"baseline_{part}.json") == f"check_chair_s0/baseline_{part}"
    assert origin("check_chair_s0", "baseline_test.json") == "check_chair_s0/baseline_test"  # its own, kept
    # evaluations made on another CPU model are made again, not copied
    other = tmp_path / "other"
    (other / "spread").mkdir(parents=True)
    (other / "spread" / "cpu.txt").write_text("another CPU\n")
    (other / "spread" / "baseline_test.json").write_text("{}")
    r = _dry_run("chair_spread.sh", str(other), RUNS=str(runs), LOGS=str(tmp_path / "logs"), CHECK="echo check_bundle.sh")
    assert r.returncode == 0, r.stderr
    assert "reused" not in r.stdout and not (other / "check_chair_s0" / "bundle_test.json").exists()


def test_airplane_spread_builds_the_data_once_then_trains_both_runs_with_every_seed_shifted(tmp_path):
    """``spread.sh airplane``: the dataset built once before the two runs of ``retrain_airplane.sh`` start side
    by side (seed 0 as the bundle was made, seed 10 with every stage's seed shifted, steps 1 and 2 included),
    then the same three checks as the chair's, on the airplane bundles."""
    runs, out, logs = tmp_path / "runs", tmp_path / "out", tmp_path / "logs"
    r = _dry_run("spread.sh", "airplane", str(out), RUNS=str(runs), LOGS=str(logs), CHECK="echo check_bundle.sh")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("ga-sketching data build --category airplane --count 200 --out data/airplane ")
    assert "air_s0: training" in r.stdout and "air_s10: training" in r.stdout
    for seed in (0, 10):
        trains = [ln for ln in (logs / f"air_s{seed}.log").read_text().splitlines() if ln.startswith("ga-sketching train ")]
        assert len(trains) == 9, trains
        assert trains[0].split("--out ")[1].split()[0] == f"{runs}/air_s{seed}_t"
        assert trains[1].split("--out ")[1].split()[0] == f"{runs}/air_s{seed}_s2d"
        # steps 1 and 2 at the shifted seed; the chain's stages at 0..3 shifted (their own seeds, as for v7)
        assert f"--seed {seed} " in trains[0] and f"--seed {seed} " in trains[1]
        assert {int(ln.split("--seed ")[1].split()[0]) - seed for ln in trains[2:]} == {0, 1, 2, 3}
    desc = json.loads((runs / "air_s10_t" / "description.json").read_text())["recipe"]
    assert "s2d_max_channels 64, seed 10)" in desc
    assert "seed 10" not in json.loads((runs / "air_s0_t" / "description.json").read_text())["recipe"]
    checks = [ln for ln in lines if ln.startswith("check_bundle.sh ")]
    b0, b10 = f"{runs}/air_s0_v7_agg2/airplane.pt", f"{runs}/air_s10_v7_agg2/airplane.pt"
    assert checks == [f"check_bundle.sh airplane {b10} {out}/spread {b0}",
                      f"check_bundle.sh airplane {b0} {out}/check_air_s0",
                      f"check_bundle.sh airplane {b10} {out}/check_air_s10"]
    bad = _dry_run("spread.sh", "animal", RUNS=str(runs), LOGS=str(logs), CHECK="echo check_bundle.sh")
    assert bad.returncode == 2 and "usage: spread.sh chair|airplane" in bad.stderr and not bad.stdout
    bad = _dry_run("retrain_airplane.sh", str(runs / "x"), SEED_SHIFT="1x")
    assert bad.returncode == 2 and "SEED_SHIFT must be a whole number" in bad.stderr and not bad.stdout


def test_animal_agg_parses_and_starts_from_the_v2_bundle(tmp_path):
    """``animal_agg.sh``: the data build, one agg-only train command with a residual agg from the v2
    bundle (BASE here: a dry run reads no weights), its export; without BASE and without the git
    history it stops with a clear message instead of training from something else."""
    run, base = tmp_path / "a", tmp_path / "v2.pt"
    r = _dry_run("animal_agg.sh", str(run), BASE=str(base))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == "ga-sketching data build --category animal --count 200 --out data/animal --workers 2"
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert len(trains) == 1 and f"--out {run} --stages agg --steps 120 " in trains[0]
    assert f"--init-from {base}" in trains[0] and '"agg_residual": true' in trains[0]
    assert lines[-1] == (f"ga-sketching export-weights --run {run} --out {run}/animal.pt "
                         f"--description {run}/description.json")
    recipe = json.loads((run / "description.json").read_text())["recipe"]
    assert recipe.startswith("scripts/animal_agg.sh: the v2 animal bundle (commit 042c4d2") and "120 steps" in recipe
    # a copy of the script outside any git repository cannot reach the v2 bundle
    lone = tmp_path / "lone"
    (lone / "scripts").mkdir(parents=True)
    (lone / "scripts" / "animal_agg.sh").write_text((ROOT / "scripts" / "animal_agg.sh").read_text())
    env = dict(os.environ, GA=str(ROOT / "scripts/ga_dry.sh"), PYTHON=sys.executable, GIT_CEILING_DIRECTORIES=str(tmp_path))
    bad = subprocess.run(["bash", str(lone / "scripts" / "animal_agg.sh")], env=env, capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "needs this repository's git history" in bad.stderr, bad.stderr
    assert not bad.stdout and not (lone / "runs" / "animal_v3" / "animal_v2.pt").exists()


def test_retrain_airplane_chain_parses(tmp_path):
    """The airplane bundle's one command: t and t* as the v6 recipe trains them, exported (the bundle's
    rounding is part of the recipe), trained further from that file, then the single-view network and
    agg on those, each step seeded from the one before."""
    prefix = tmp_path / "air"
    r = _dry_run("retrain_airplane.sh", str(prefix))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    exports = [ln for ln in lines if ln.startswith("ga-sketching export-weights ")]
    assert [e.split("--run ")[1].split()[0] for e in exports] == [f"{prefix}_t", f"{prefix}_v7_agg2"]
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    t = [ln for ln in trains if f"--out {prefix}_t " in ln]
    assert len(t) == 1 and "--stages s2d,s2d_ref --steps 1200,800" in t[0] and "--threads 1" in t[0]
    s2d = [ln for ln in trains if f"--out {prefix}_s2d " in ln]
    assert len(s2d) == 1 and "--stages s2d,s2d_ref --steps 3000,2000" in s2d[0] and "--threads 2" in s2d[0]
    assert f"--init-from {prefix}_t/airplane.pt --init-modules s2d_first,s2d_ref" in s2d[0]
    v7 = [ln for ln in trains if f"--out {prefix}_v7_" in ln]
    assert [ln.split("--out ")[1].split()[0].rsplit("_", 1)[1] for ln in v7] == [
        "g32", "g64a", "g64b", "g64c", "g64d", "agg", "agg2"]
    assert f"--init-from {prefix}_s2d/model.pt" in v7[0]
    assert len(trains) == 2 + len(v7) and lines[-1].endswith("--later-depth silhouette")


def test_table4_g32_pair_parses(tmp_path):
    """Both variants of the 32³ Table 4 pair: the same schedule, ours with the bundle's Sketch2Depth
    and silhouette later depths, each evaluated on both sets, then the paired comparison."""
    prefix, out = tmp_path / "g32", tmp_path / "res"
    env = dict(os.environ, GA=str(ROOT / "scripts/ga_dry.sh"), PYTHON=sys.executable, AGG_STEPS="300")
    r = subprocess.run(["bash", str(ROOT / "scripts/table4_g32.sh"), str(prefix), str(out)],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    for v in ("ours", "no-dp"):
        trains = [ln for ln in lines if ln.startswith("ga-sketching train ") and f"--variant {v} " in ln]
        assert len(trains) == 2 and all('"grid": 32' in ln for ln in trains)
        assert f"--out {prefix}_agg_{v} " in trains[1] and "--steps 300 " in trains[1]
        assert f"--init-from {prefix}_{v}/model.pt" in trains[1]
        assert ("--init-modules s2d_first,s2d_ref" in trains[0]) == (v == "ours")
        export = [ln for ln in lines if ln.startswith(f"ga-sketching export-weights --run {prefix}_agg_{v} ")]
        assert len(export) == 1 and ("--later-depth silhouette" in export[0]) == (v == "ours")
        evals = [ln for ln in lines if ln.startswith("ga-sketching eval ") and f"--variant {v} " in ln]
        assert [e.split("--json ")[1] for e in evals] == [f"{out}/g32_agg_{v}_test.json", f"{out}/g32_agg_{v}_realval.json"]
        desc = json.loads((Path(f"{prefix}_agg_{v}") / "description.json").read_text())
        assert desc["recipe"].startswith(f"scripts/table4_g32.sh ({v}):") and "agg 300 steps" in desc["recipe"]
    assert lines[-1] == f"ga-sketching eval-compare {out}/g32_agg_ours_realval.json {out}/g32_agg_no-dp_realval.json"
    bad = subprocess.run(["bash", str(ROOT / "scripts/table4_g32.sh")], capture_output=True, text=True,
                         env=dict(os.environ, AGG_STEPS="many"))
    assert bad.returncode == 2 and "AGG_STEPS must be a whole number of steps" in bad.stderr


def test_table4_grid_pair_parses(tmp_path):
    """The 64³ Table 4 pair: retrain_grid.sh for both variants with the fourth leg (ours seeded from the
    bundle's Sketch2Depth), both bundles evaluated on both sets, compared with each other and the bundle."""
    prefix, out = tmp_path / "grid", tmp_path / "res"
    env = dict(os.environ, GA=str(ROOT / "scripts/ga_dry.sh"), PYTHON=sys.executable)
    r = subprocess.run(["bash", str(ROOT / "scripts/table4_grid.sh"), str(prefix), str(out)],
                       env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    for v, n_train in (("ours", 7), ("no-dp", 7)):
        trains = [ln for ln in lines if ln.startswith("ga-sketching train ") and f"--variant {v} " in ln]
        assert len(trains) == n_train, lines
        assert not any(f"--out {prefix}_{v}_s2d " in ln for ln in trains)   # ours: t and t* from the bundle
        leg4 = [ln for ln in trains if f"--out {prefix}_{v}_g64d " in ln]
        assert len(leg4) == 1 and "--steps 500 " in leg4[0]
        assert ("--init-from assets/weights/airplane.pt" in trains[0]) == (v == "ours")
        evals = [ln for ln in lines if ln.startswith("ga-sketching eval ") and f"--variant {v} " in ln]
        assert [e.split("--json ")[1] for e in evals] == [f"{out}/grid_{v}_test.json", f"{out}/grid_{v}_realval.json"]
        assert all(f"--weights {prefix}_{v}_agg2/airplane.pt " in e for e in evals)
    assert lines[-1] == f"ga-sketching eval-compare results/realval_airplane_ours.json {out}/grid_ours_realval.json"


def test_table4_g32_chair_pair(tmp_path):
    """The same 32³ pair for chairs: chair data and sets, ours seeded from the chair bundle."""
    prefix, out = tmp_path / "g32c", tmp_path / "res"
    env = dict(os.environ, GA=str(ROOT / "scripts/ga_dry.sh"), PYTHON=sys.executable)
    r = subprocess.run(["bash", str(ROOT / "scripts/table4_g32.sh"), str(prefix), str(out), "chair"],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert not any("airplane" in ln for ln in lines), [ln for ln in lines if "airplane" in ln]
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert len(trains) == 4 and all("--category chair --data data/chair " in ln for ln in trains)
    assert "--init-from assets/weights/chair.pt --init-modules s2d_first,s2d_ref" in trains[0]
    evals = [ln for ln in lines if ln.startswith("ga-sketching eval ")]
    assert {e.split("--data ")[1].split()[0] for e in evals} == {"data/chair_test", "data/realval_chair"}
    desc = json.loads((Path(f"{prefix}_agg_ours") / "description.json").read_text())
    assert "bundled chair weights" in desc["recipe"]
    bad = subprocess.run(["bash", str(ROOT / "scripts/table4_g32.sh"), str(prefix), str(out), "animal"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and "category must be airplane or chair, not animal" in bad.stderr


def test_table5_g32_parses(tmp_path):
    """Table 5 on the 32³ pair's networks: the updater trained with ours' agg schedule on ours' frozen
    single-view run, avg on ours' bundle, both on both sets, compared with ours; a clear error when
    table4_g32.sh has not made ours' runs yet."""
    prefix, out = tmp_path / "g32c", tmp_path / "res"
    env = dict(os.environ, GA=str(ROOT / "scripts/ga_dry.sh"), PYTHON=sys.executable, AGG_STEPS="300")
    r = subprocess.run(["bash", str(ROOT / "scripts/table5_g32.sh"), str(prefix), str(out), "chair"],
                       env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert len(trains) == 1 and "--variant updater " in trains[0] and "--stages agg --steps 300 " in trains[0]
    assert f"--init-from {prefix}_ours/model.pt" in trains[0] and '"grid": 32' in trains[0]
    evals = [ln for ln in lines if ln.startswith("ga-sketching eval ")]
    assert [e.split("--json ")[1] for e in evals] == [f"{out}/g32_{n}_{s}.json" for n in ("agg_updater", "avg")
                                                      for s in ("test", "realval")]
    assert all(f"--weights {prefix}_agg_ours/chair.pt" in e for e in evals if "--variant avg " in e)
    desc = json.loads((Path(f"{prefix}_agg_updater") / "description.json").read_text())
    assert desc["recipe"].startswith("scripts/table5_g32.sh (updater):") and "300 agg-stage steps" in desc["recipe"]
    assert lines[-1] == f"ga-sketching eval-compare {out}/g32_agg_ours_realval.json {out}/g32_avg_realval.json"
    missing = subprocess.run(["bash", str(ROOT / "scripts/table5_g32.sh"), str(tmp_path / "none"), str(out), "chair"],
                             capture_output=True, text=True)
    assert missing.returncode == 2 and "none_ours/model.pt is missing: run bash scripts/table4_g32.sh" in missing.stderr


def test_check_bundle_evaluates_both_bundles_paired(tmp_path):
    """The reproduction check: the new bundle and the bundled one, each on the test set in two shards
    (merged) and on the real meshes, then paired comparisons; finished files are skipped."""
    new = tmp_path / "new.pt"
    new.write_bytes(b"x")
    out = tmp_path / "check"
    meshes = tmp_path / "meshes"  # where the real meshes would be (../shared is not on every machine)
    meshes.mkdir()
    r = _dry_run("check_bundle.sh", "airplane", str(new), str(out), REAL_MESHES=str(meshes))
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    evals = [ln for ln in lines if ln.startswith("ga-sketching eval ")]
    for w in ("assets/weights/airplane.pt", str(new)):  # the baseline by default: the bundled file
        mine = [ln for ln in evals if f"--weights {w} " in ln]
        assert sorted(ln.split("--shard ")[1] for ln in mine if "--shard" in ln) == ["1/2", "2/2"], evals
        assert sum("--data data/realval_airplane " in ln for ln in mine) == 1, evals
    assert all("--views 1,2,3 --variant ours" in ln for ln in evals)
    merges = [ln for ln in lines if ln.startswith("ga-sketching eval-merge ")]
    assert [m.split("--json ")[1].split()[0] for m in merges] == [f"{out}/baseline_test.json", f"{out}/bundle_test.json"]
    assert [ln for ln in lines if ln.startswith("ga-sketching eval-compare ")] == [
        f"ga-sketching eval-compare {out}/baseline_test.json {out}/bundle_test.json",
        f"ga-sketching eval-compare {out}/baseline_realval.json {out}/bundle_realval.json"]
    # a check cut after the baseline's test set carries on without evaluating it again
    (out / "baseline_test.json").write_text("{}")
    again = _dry_run("check_bundle.sh", "airplane", str(new), str(out), REAL_MESHES=str(meshes)).stdout.splitlines()
    assert not [ln for ln in again if ln.startswith(("ga-sketching eval ", "ga-sketching eval-merge "))
                and "baseline_test" in ln]
    assert sum(ln.startswith("ga-sketching eval ") for ln in again) == 4
    # a smoke run (LIMIT) writes files of its own, which a full check does not take for its results
    smoke = _dry_run("check_bundle.sh", "airplane", str(new), str(out), LIMIT="3",
                     REAL_MESHES=str(meshes)).stdout.splitlines()
    smoke_evals = [ln for ln in smoke if ln.startswith("ga-sketching eval ")]
    assert len(smoke_evals) == 6 and all("--limit 3" in ln and "_first3_" in ln for ln in smoke_evals)
    # VIEWS: only those view counts, into files of their own
    one = _dry_run("check_bundle.sh", "airplane", str(new), str(out), VIEWS="1",
                   REAL_MESHES=str(meshes)).stdout.splitlines()
    one_evals = [ln for ln in one if ln.startswith("ga-sketching eval ")]
    assert len(one_evals) == 6 and all("--views 1 --variant ours" in ln and "_views1_" in ln for ln in one_evals)
    assert f"ga-sketching eval-compare {out}/baseline_views1_test.json {out}/bundle_views1_test.json" in one
    bad = _dry_run("check_bundle.sh", "airplane", str(new), str(out), VIEWS="one")
    assert bad.returncode == 2 and "VIEWS must be view counts" in bad.stderr, bad.stderr
    # without real meshes the check is the test set's alone, and says so
    r = _dry_run("check_bundle.sh", "airplane", str(new), str(tmp_path / "c2"), REAL_MESHES=str(tmp_path / "none"))
    assert r.returncode == 0 and "the real-mesh check is left out" in r.stderr, r.stderr
    assert not [ln for ln in r.stdout.splitlines() if "realval" in ln]


@pytest.mark.parametrize("args,message", [(("plane", "x.pt"), "CATEGORY chair or airplane"),
                                          (("chair", "/no/such.pt"), "no bundle file '/no/such.pt'")])
def test_check_bundle_refuses_bad_arguments(args, message):
    r = _dry_run("check_bundle.sh", *args)
    assert r.returncode == 2 and message in r.stderr, r.stderr


def _script_module(name: str):
    """``scripts/<name>.py`` imported as a module."""
    import importlib.util

    spec = importlib.util.spec_from_file_location(name, ROOT / "scripts" / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_line_width_check_traces_at_the_asked_width():
    from app import sketch as drawing

    lw = _script_module("line_width_check")
    img = np.zeros((256, 256), np.float32)
    img[100:102, 40:200] = 1  # a 2-px line
    for px in (1, 3, 4):
        rows = np.nonzero(lw.traced(img, px)[:, 120])[0]
        assert abs(len(rows) - px) <= 1 and 98 <= rows.min() and rows.max() <= 104, (px, rows)
    assert (drawing.PEN_MIN_PX, drawing.PEN_MAX_PX) == (2.0, 2.0)  # the app's clamp is left as it was


def test_line_width_check_writes_paired_eval_files(tiny_data, demo_bundle, tmp_path):
    out = tmp_path / "lw"
    cmd = [sys.executable, str(ROOT / "scripts/line_width_check.py"), "--categories", "chair",
           "--data", f"chair={tiny_data}", "--weights", str(demo_bundle), "--px", "1,3", "--limit", "1",
           "--metric-points", "3000", "--out", str(out)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    names = {p.name for p in out.iterdir()}
    # 2 px: the app's pen; 2px_grow1: the app's pen with the outlines 1 px wider (--grow's default)
    assert names == {"chair_stored.json", "chair_1px.json", "chair_2px.json", "chair_3px.json", "chair_2px_grow1.json"}
    for name in names:
        res = json.loads((out / name).read_text())
        assert res["n_shapes"] == 1 and set(res["views"]) == {"1"} and 0 <= res["views"]["1"]["iou"] <= 1
        assert res["sketches"] == "stored" if name == "chair_stored.json" else "traced" in res["sketches"]
        assert ("outlines 1 px wider" in res["sketches"]) == name.endswith("grow1.json")
    rows = [line.split()[0] for line in r.stdout.splitlines() if line.endswith("]")]
    assert "against what the app sends (2px;" in r.stdout  # chairs: drawn as they are
    assert rows == ["stored", "1px", "2px", "3px", "2px_grow1"]
    again = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert again.returncode == 0 and "wrote" not in again.stdout  # finished files are kept
    multi = cmd[:cmd.index("--px")] + ["--px", "2", "--grow", "0", "--views", "1,2", "--limit", "1",
                                       "--metric-points", "3000", "--out", str(tmp_path / "lw2")]
    r = subprocess.run(multi, capture_output=True, text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    assert {p.name for p in (tmp_path / "lw2").iterdir()} == {"chair_stored.json", "chair_2px.json"}
    assert set(json.loads((tmp_path / "lw2" / "chair_2px.json").read_text())["views"]) == {"1", "2"}
    assert "chair: 1 view(s)" in r.stdout and "chair: 2 view(s)" in r.stdout


def test_wireframe_chair_draws_legs_outlined_or_as_single_lines():
    from app.screenshot import wireframe_chair
    from model.cameras import View

    view = View(30.0, 15.0)
    single, outlined = wireframe_chair(view, "single"), wireframe_chair(view, "outlined")
    assert len(single) == len(outlined) == 8 and single[:4] == outlined[:4]  # seat, front edge, back, bar
    for line, hull in zip(single[4:], outlined[4:]):
        line, hull = np.asarray(line), np.asarray(hull)
        assert np.allclose(hull[0], hull[-1])  # an outline is closed
        # the outline is a thin band around the single line: as long, LEG_SIDE-ish wide
        assert abs(np.ptp(hull[:, 1]) - np.ptp(line[:, 1])) < 0.05 and 0.005 < np.ptp(hull[:, 0]) < 0.06
    with pytest.raises(ValueError, match="outlined"):
        wireframe_chair(view, "double")


def test_thin_parts_check_under_seat_fill_and_run(demo_bundle, tmp_path):
    import trimesh

    tp = _script_module("thin_parts_check")
    block = trimesh.creation.box(extents=(0.44, 0.4, 0.44), transform=trimesh.transformations.translation_matrix((0, -0.22, 0)))
    assert tp.under_seat_fill(block) == 1.0
    legs = trimesh.util.concatenate([trimesh.creation.box(extents=(0.03, 0.4, 0.03), transform=trimesh.transformations.translation_matrix(
        (x, -0.22, z))) for x in (-0.2, 0.2) for z in (-0.2, 0.2)])
    assert tp.under_seat_fill(legs) == 0.0
    out = tmp_path / "thin.json"
    r = subprocess.run([sys.executable, str(ROOT / "scripts/thin_parts_check.py"), "--weights", str(demo_bundle),
                        "--views", "30,15", "--resolution", "64", "--json", str(out)],
                       capture_output=True, text=True, timeout=600, env=dict(os.environ, OMP_NUM_THREADS="1"))
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    rows = doc["rows"]
    assert [row["legs"] for row in rows] == ["single", "outlined", "bar"] and all(0 <= row["under_seat_fill"] <= 1 for row in rows)
    assert "mean under-seat fill, outlined legs" in r.stdout
    assert doc["mirror"] == "mean"  # the app's setting for chairs


def test_mirror_check_known_answers_and_run(tiny_data, capsys):
    import trimesh

    from model.metrics import mirror_iou

    mc = _script_module("mirror_check")
    assert mirror_iou(trimesh.creation.box(extents=(0.4, 0.3, 0.2)), 20000) == 1.0  # centred: symmetric
    off = trimesh.creation.box(extents=(0.2, 0.3, 0.2), transform=trimesh.transformations.translation_matrix((0.2, 0, 0)))
    assert mirror_iou(off, 20000) == 0.0  # wholly on one side
    assert mc.main([str(tiny_data), "--split", "train", "--points", "5000"]) == 0
    out = capsys.readouterr().out
    assert "3 shapes, mirror IoU min 1.000" in out  # a box, a sphere and a cylinder about the origin


def test_mirror_modes_known_answers():
    """The symmetrisations scripts/mirror_modes.py measures against the app's mean: both give a
    field that is its own mirror image; max is the union; near with one view facing +x copies that
    half, with a view facing each side it is the mean."""
    from model.cameras import View

    mm = _script_module("mirror_modes")
    rng = np.random.default_rng(0)
    vals = rng.random((9, 5, 5)).astype(np.float32)  # a corner grid, x index 4 on the plane
    np.testing.assert_array_equal(mm.symmetrise(vals, "max"), mm.symmetrise(vals, "max")[::-1])
    near = mm.symmetrise(vals, "near", 0.8)
    np.testing.assert_allclose(near, near[::-1], atol=1e-6)  # up to float32 rounding of the weights
    np.testing.assert_array_equal(mm.symmetrise(vals, "max"), np.maximum(vals, vals[::-1]))
    assert mm.near_weight([View(30, 15)], 1.0) == 1.0
    assert mm.near_weight([View(-30, 15)], 1.0) == 0.0
    assert mm.near_weight([View(30, 15), View(330, 15)], 1.0) == pytest.approx(0.5)
    assert mm.near_weight([View(0, 15)], 1.0) == 0.5  # facing neither side
    assert mm.near_weight([View(30, 15)], 0.5) == 0.75
    np.testing.assert_array_equal(mm.symmetrise(vals, "near", 1.0)[5:], vals[5:])  # the seen half kept
    np.testing.assert_allclose(mm.symmetrise(vals, "near", 0.5), (vals + vals[::-1]) / 2)


def test_retrain_overrides_for_another_machine(tmp_path):
    """retrain.sh's optional STEPS, MORE_AGG, DATA, COUNT, DATA_WORKERS and TRAIN_ARGS (scripts/device_train.sh's
    GPU run) reach every command, the later flags after the recipe's (argparse keeps the last), and the
    descriptions name them; a malformed STEPS is refused before anything runs."""
    run = tmp_path / "g"
    r = _dry_run("retrain.sh", "chair", str(run), STEPS="4800,3200,4800,1600", MORE_AGG="1600",
                 DATA=str(tmp_path / "d"), COUNT="400", DATA_WORKERS="16", TRAIN_ARGS="--batch 16 --workers 8")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0] == f"ga-sketching data build --category chair --count 400 --out {tmp_path / 'd'} --workers 16"
    trains = [ln for ln in lines if ln.startswith("ga-sketching train ")]
    assert "--steps 4800,3200,4800,1600 " in trains[0] and "--steps 1600 " in trains[1]
    assert all(f"--data {tmp_path / 'd'} " in ln and ln.endswith("--batch 16 --workers 8 --seed 0") for ln in trains)
    assert all(ln.index("--threads 1") < ln.index("--batch 16") for ln in trains)
    for d in (run, tmp_path / "g_agg"):
        desc = json.loads((d / "description.json").read_text())
        assert desc["data"].startswith(f"{tmp_path / 'd'}: 400 procedural chair shapes (ga-sketching data build --count 400")
        assert "steps 4800,3200,4800,1600" in desc["recipe"] and "train arguments added: --batch 16 --workers 8" in desc["recipe"]
    none = _dry_run("retrain.sh", "chair", str(run), MORE_AGG="0")
    assert sum(ln.startswith("ga-sketching train ") for ln in none.stdout.splitlines()) == 1
    for env, message in (({"STEPS": "5,5"}, "STEPS is four step counts"), ({"MORE_AGG": "x"}, "MORE_AGG must be"),
                         ({"COUNT": "-1"}, "COUNT must be")):
        bad = _dry_run("retrain.sh", "chair", str(run), **env)
        assert bad.returncode == 2 and message in bad.stderr and not bad.stdout, bad.stderr


def _stage_csv(path: Path, rows: list[tuple[int, float]]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("step,seconds,loss\n" + "".join(f"{s},{t},0.5\n" for s, t in rows))


def test_device_steps_scales_the_recipe_to_the_budget(tmp_path):
    """device_steps.py: each stage's seconds per step between its first and last logged rows (start-up in the
    first row left out), one factor for every stage so the recipe fills the budget, capped; clear refusals."""
    ds = _script_module("device_steps")
    calib, agg = tmp_path / "calib", tmp_path / "calib_agg"
    for stage, per in (("s2d", 0.01), ("s2d_ref", 0.02), ("single", 0.05), ("agg", 0.1)):
        _stage_csv(calib / f"{stage}.csv", [(25, 30.0), (50, 30.0 + 25 * per)])  # 30 s of start-up before row one
    _stage_csv(agg / "agg.csv", [(25, 5.0), (50, 5.0 + 25 * 0.08)])
    assert ds.seconds_per_step(calib / "single.csv") == pytest.approx(0.05)
    # recipe cost: 1200*0.01 + 800*0.02 + 1200*0.05 + 400*0.1 + 400*0.08 = 160 s; 480 s is 3 times it
    steps, more, factor, per = ds.size(calib, agg, 480, [1200, 800, 1200, 400], 400)
    assert factor == pytest.approx(3.0) and steps == [3600, 2400, 3600, 1200] and more == 1200
    assert per == pytest.approx([0.01, 0.02, 0.05, 0.1, 0.08])
    steps, more, factor, _ = ds.size(calib, agg, 80, [1200, 800, 1200, 400], 400)  # a slow machine: fewer steps
    assert factor == pytest.approx(0.5) and steps == [600, 400, 600, 200] and more == 200
    assert ds.size(calib, agg, 1e6, [1200, 800, 1200, 400], 0, max_factor=10)[:3] == ([12000, 8000, 12000, 4000], 0, 10)
    with pytest.raises(ValueError, match="no time left"):
        ds.size(calib, agg, -5, [1200, 800, 1200, 400], 400)
    _stage_csv(agg / "agg.csv", [(25, 5.0)])
    with pytest.raises(ValueError, match="two logged rows"):
        ds.size(calib, agg, 480, [1200, 800, 1200, 400], 400)
    with pytest.raises(ValueError, match="no such stage log"):
        ds.seconds_per_step(tmp_path / "none.csv")
    r = subprocess.run([sys.executable, str(ROOT / "scripts/device_steps.py"), str(calib), str(agg), "480",
                        "1200,800,1200,400", "0"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.split()[:3] == ["4500,3000,4500,1500", "0", "3.750"]  # 128 s without the second agg, r.stdout + r.stderr


def test_device_train_refuses_without_a_gpu(tmp_path):
    """device_train.sh on a machine whose torch sees no GPU stops before building anything, and says why."""
    env = dict(os.environ, PYTHON=sys.executable, OUT=str(tmp_path / "out"), WORK=str(tmp_path / "w"),
               GA_SKETCHING_DEVICE="cpu")
    r = subprocess.run(["bash", str(ROOT / "scripts/device_train.sh"), "chair", "60"], env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "torch sees no GPU here" in r.stderr, r.stderr
    assert not (tmp_path / "w" / "data").exists()
    bad = subprocess.run(["bash", str(ROOT / "scripts/device_train.sh"), "sofa"], env=env, capture_output=True, text=True)
    assert bad.returncode == 2 and "usage: device_train.sh" in bad.stderr
