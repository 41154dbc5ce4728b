import json

import numpy as np
import pytest

from model.cameras import View, training_views
from model.cli import main
from model.evaluate import protocol_views


def _check_schema(res, views=("1", "2", "3")):
    assert set(res) >= {"category", "variant", "n_shapes", "views"}
    assert set(res["views"]) == set(views)
    for v in res["views"].values():
        assert set(v) == {"iou", "cd", "nc"}
        assert 0 <= v["iou"] <= 1 and v["cd"] >= 0 and 0 <= v["nc"] <= 1


def test_eval_visual_hull_writes_the_json_schema(tiny_data, tmp_path):
    out = tmp_path / "vh.json"
    rc = main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
               "--json", str(out), "--limit", "2", "--split", "train", "--metric-points", "20000"])
    assert rc == 0
    res = json.loads(out.read_text())
    _check_schema(res)
    assert res["n_shapes"] == 2 and res["variant"] == "visual-hull"
    # carving from more silhouettes never adds volume, and on a box it is already close
    assert res["views"]["3"]["iou"] > 0.6


def test_protocol_views_are_fixed_informative_and_distinct():
    views = training_views()
    a = protocol_views("chair_s0_00001", 3)
    assert a == protocol_views("chair_s0_00001", 3)
    assert a != protocol_views("chair_s0_00002", 3)
    first = views[a[0]]
    assert first.elevation in (15.0, 30.0) and first.azimuth % 90 != 0
    assert len(set(a)) == 3
    fixed = protocol_views("x", 2, first=View(60, 30))
    assert views[fixed[0]] == View(60, 30)


def test_protocol_views_do_not_depend_on_the_runs_largest_view_count():
    """A shape's first k views are the same in a --views 1,2 run as in a --views 1,2,3 (or 1..5)
    run, so every run scores k views on the same sketches; the 3-view draw is the one the
    published tables were measured with."""
    for sid in ("chair_000", "chair_002", "airplane_s1_00007", "a", "b"):
        for seed in (0, 3):
            longest = protocol_views(sid, 6, seed)
            assert len(set(longest)) == 6
            for k in range(1, 6):
                assert protocol_views(sid, k, seed) == longest[:k], (sid, seed, k)
            fixed = protocol_views(sid, 5, seed, first=View(60, 30))
            assert [protocol_views(sid, k, seed, first=View(60, 30)) for k in (2, 3)] == [fixed[:2], fixed[:3]]
    # the views of the published 3-view runs are kept
    assert protocol_views("chair_000", 3) == [67, 56, 117]
    assert protocol_views("chair_002", 3) == [85, 82, 16]


def test_eval_refuses_more_views_than_the_grid_has_with_a_clear_message(tiny_data, tmp_path, capsys):
    out = tmp_path / "x.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
                 "--json", str(out), "--views", "1,121", "--metric-points", "5000"]) == 2
    err = capsys.readouterr().err
    assert "121" in err and "120" in err and not out.exists()


def test_eval_rejects_wrong_category_and_missing_weights(tiny_data, tmp_path):
    assert main(["eval", "--category", "airplane", "--data", str(tiny_data), "--variant", "visual-hull",
                 "--json", str(tmp_path / "x.json")]) == 2
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "pifu",
                 "--json", str(tmp_path / "x.json"), "--split", "train"]) == 2
    assert not (tmp_path / "x.json").exists()


@pytest.mark.parametrize("variant", ["pifu"])
def test_eval_trained_baseline_runs(tiny_data, tmp_path, variant):
    from model.nets.config import tiny_config
    from model.train import TrainConfig, export_weights, train

    run = tmp_path / "run"
    train(TrainConfig(category="chair", data=(str(tiny_data),), out=str(run), stages=("pifu",), steps=(2,),
                      batch=2, n_points=256, bf16=False, net=tiny_config(variant="pifu").to_dict()))
    w = export_weights(run, tmp_path / "pifu.pt", {"data": "test solids"})
    out = tmp_path / "p.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", variant, "--weights", str(w),
                 "--json", str(out), "--limit", "2", "--split", "train", "--views", "1,2",
                 "--metric-points", "20000"]) == 0
    _check_schema(json.loads(out.read_text()), views=("1", "2"))


def test_first_view_table_runs_eval_with_fixed_views_and_lays_out_the_grid(tiny_data, tmp_path, capsys):
    files = []
    for az, el in ((30, 15), (60, 15), (30, 30)):
        out = tmp_path / f"t1_{az}_{el}.json"
        assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
                     "--views", "1", "--first-view", f"{az},{el}", "--json", str(out), "--limit", "1",
                     "--split", "train", "--metric-points", "5000"]) == 0
        assert json.loads(out.read_text())["first_view"] == [az, el]
        files.append(str(out))
    capsys.readouterr()
    assert main(["eval-table", "--grid", "iou", *files]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[0].startswith("| elevation") and "30°" in lines[0] and "60°" in lines[0]
    assert lines[2].startswith("| 15° |") and lines[3].startswith("| 30° |") and "–" in lines[3]
    single = json.loads(open(files[0]).read())
    single["first_view"] = None
    (tmp_path / "nofirst.json").write_text(json.dumps(single))
    assert main(["eval-table", "--grid", "iou", str(tmp_path / "nofirst.json")]) == 2


def test_eval_table_grid_refuses_files_it_cannot_place_with_a_message(tmp_path, capsys):
    """--grid on a file without 1-view scores, or on two files at one viewpoint (one would be
    dropped), or on files of different variants: a clear error, no table and no traceback."""
    def res(az, el, views=("1",), variant="ours"):
        return {"category": "chair", "variant": variant, "n_shapes": 2, "first_view": [az, el],
                "views": {k: {"iou": 0.5, "cd": 0.002, "nc": 0.7} for k in views}}
    files = {}
    for name, r in {"a": res(30, 15), "b": res(60, 15), "again": res(30, 15), "later": res(30, 30, ("2", "3")),
                    "pifu": res(120, 15, variant="pifu")}.items():
        files[name] = tmp_path / f"{name}.json"
        files[name].write_text(json.dumps(r))
    assert main(["eval-table", "--grid", "iou", str(files["a"]), str(files["b"])]) == 0
    capsys.readouterr()
    for bad, says in ((["a", "later"], "1-view"), (["a", "b", "again"], "30"), (["a", "pifu"], "pifu")):
        assert main(["eval-table", "--grid", "iou", *(str(files[f]) for f in bad)]) == 2
        out = capsys.readouterr()
        assert not out.out and "error:" in out.err and says in out.err, (bad, out)


def test_eval_table_lines_up_files_with_different_view_counts(tmp_path, capsys):
    def res(variant, views):
        return {"category": "airplane", "variant": variant, "n_shapes": 3,
                "views": {k: {"iou": 0.1 * int(k), "cd": 0.001 * int(k), "nc": 0.5} for k in views}}
    full, later = tmp_path / "full.json", tmp_path / "later.json"
    full.write_text(json.dumps(res("ours", ("1", "2", "3"))))
    later.write_text(json.dumps(res("no-dp", ("2", "3"))))
    assert main(["eval-table", str(full), str(later)]) == 0
    head, rule, row_full, row_later = capsys.readouterr().out.strip().splitlines()
    assert head.count("IoU") == 3 and rule.count("---") == 2 + 9
    cells = [c.strip() for c in row_later.strip("|").split("|")]
    assert cells[:5] == ["no-dp", "3", "–", "–", "–"] and cells[5] == "0.200" and cells[8] == "0.300"
    assert len(cells) == len([c for c in row_full.strip("|").split("|")]) == 11
    assert main(["eval-table", str(later)]) == 0   # only the file's own view counts as columns
    head, _, row = capsys.readouterr().out.strip().splitlines()
    assert "1 view)" not in head and head.count("IoU") == 2 and row.split("|")[3].strip() == "0.200"


def test_figure_writes_the_qualitative_sheet(tiny_data, tmp_path):
    import cv2

    out = tmp_path / "fig.png"
    assert main(["figure", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
                 "--out", str(out), "--limit", "2"]) == 0
    from model.data import store

    rows = min(2, len(store.read_split(tiny_data, "test")))
    img = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    # a row per test shape: 3 sketches + 3 meshes + the truth, 160 px cells with a 2 px border
    assert rows >= 1 and img.shape == (rows * 162, 7 * 162)
    assert (img[:, 3 * 162:] < 200).mean() > 0.01  # meshes were drawn, not left blank


def test_precision_check_compares_fp32_bf16_and_int8_meshes(demo_bundle, tiny_data, capsys):
    from model.precision import main as precision_main

    assert precision_main([str(demo_bundle), str(tiny_data), "--limit", "1"]) == 0
    out = capsys.readouterr().out
    for key in ("bf16_vs_fp32", "int8_vs_bf16"):
        line = next(ln for ln in out.splitlines() if ln.startswith(key))
        iou = float(line.split("mean IoU ")[1].split(",")[0])
        assert 0.5 < iou <= 1.0, line  # the same shape, up to rounding


def test_eval_reports_the_first_view_depth_check(demo_bundle, tiny_data, tmp_path):
    """``ours`` results carry Sketch2Depth's hard-mask IoU and depth error on the first view, per
    shape and on average; the visual hull (no Sketch2Depth) carries none."""
    out = tmp_path / "ours.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "ours",
                 "--weights", str(demo_bundle), "--views", "1", "--json", str(out), "--limit", "1",
                 "--split", "train", "--metric-points", "5000"]) == 0
    res = json.loads(out.read_text())
    check = res["s2d_first_view"]
    assert 0.0 <= check["mask_iou"] <= 1.0
    assert set(res["per_shape"][0]["s2d_first_view"]) == {"mask_iou", "depth_l1", "constant_l1"}
    hull = tmp_path / "vh.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
                 "--views", "1", "--json", str(hull), "--limit", "1", "--split", "train",
                 "--metric-points", "5000"]) == 0
    assert "s2d_first_view" not in json.loads(hull.read_text())


def test_paired_difference_known_answers(tmp_path, capsys):
    from model.evaluate import paired_difference

    def res(ious, extra=()):
        rows = [{"id": f"s{i}", "1": {"iou": v, "cd": 0.001, "nc": 0.7}} for i, v in enumerate(ious)]
        return {"views": {"1": {}}, "per_shape": rows + list(extra)}

    a = res([0.5, 0.6, 0.7, 0.8])
    same = paired_difference(a, a)["1"]["iou"]
    assert same["mean"] == 0 and same["within_noise"] and same["n"] == 4
    # B is A + 0.1 +- 0.01 on every shape: a clear, consistent gain; a shape only B holds is ignored
    b = res([0.61, 0.69, 0.81, 0.89], [{"id": "new", "1": {"iou": 0.0, "cd": 1.0, "nc": 0.0}}])
    up = paired_difference(a, b)["1"]["iou"]
    assert up["n"] == 4 and abs(up["mean"] - 0.1) < 1e-9 and not up["within_noise"] and up["lo"] > 0
    assert abs(up["se"] - np.std([0.11, 0.09, 0.11, 0.09], ddof=1) / 2) < 1e-9
    # noisy differences that cancel: within noise
    c = res([0.7, 0.4, 0.9, 0.6])
    assert paired_difference(a, c)["1"]["iou"]["within_noise"]
    (tmp_path / "a.json").write_text(json.dumps(a))
    (tmp_path / "b.json").write_text(json.dumps(b))
    assert main(["eval-compare", str(tmp_path / "a.json"), str(tmp_path / "b.json")]) == 0
    assert "B higher" in capsys.readouterr().out
    # only the view counts both hold; one common shape is too few for a verdict
    multi = {"views": {"1": {}, "2": {}}, "per_shape": [dict(r, **{"2": r["1"]}) for r in b["per_shape"]]}
    assert set(paired_difference(a, multi)) == {"1"} and set(paired_difference(multi, a)) == {"1"}
    (tmp_path / "one.json").write_text(json.dumps(res([0.3])))
    assert main(["eval-compare", str(tmp_path / "one.json"), str(tmp_path / "b.json")]) == 0
    out = capsys.readouterr().out
    assert "too few shapes" in out and "nan" in out and "B lower" not in out


def test_eval_table_and_compare_name_a_folder_or_a_missing_file_as_the_eval_json_they_cannot_read(tmp_path, capsys):
    """``eval-table DIR`` / ``eval-compare DIR b.json`` said only '[Errno 21] Is a directory: ...' (and a missing
    file '[Errno 2] No such file or directory: ...'), not which argument was wrong."""
    missing = tmp_path / "nope.json"
    for argv, words in ((["eval-table", str(tmp_path)], f"cannot read the eval JSON file {tmp_path}: it is a folder"),
                        (["eval-compare", str(tmp_path), str(missing)],
                         f"cannot read the eval JSON file {tmp_path}: it is a folder"),
                        (["eval-table", str(missing)], f"cannot read the eval JSON file {missing}: no such file")):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and words in err and "Errno" not in err, err


def test_eval_compare_refuses_results_with_no_shape_in_common(tmp_path, capsys):
    """Two results of other categories, or of datasets without a shape in common, have nothing to pair: a clear
    error (was a table of nan rows, 'too few shapes', and exit status 0); a partial overlap is counted."""
    def res(cat, ids):
        return {"category": cat, "views": {"1": {}},
                "per_shape": [{"id": i, "1": {"iou": 0.5, "cd": 0.001, "nc": 0.7}} for i in ids]}

    files = {n: tmp_path / f"{n}.json" for n in ("chair", "plane", "other", "half")}
    files["chair"].write_text(json.dumps(res("chair", ["a", "b", "c"])))
    files["plane"].write_text(json.dumps(res("airplane", ["a", "b", "c"])))
    files["other"].write_text(json.dumps(res("chair", ["x", "y"])))
    files["half"].write_text(json.dumps(res("chair", ["b", "c", "z"])))
    assert main(["eval-compare", str(files["chair"]), str(files["plane"])]) == 2
    assert "holds chair results and" in capsys.readouterr().err
    assert main(["eval-compare", str(files["chair"]), str(files["other"])]) == 2
    err = capsys.readouterr().err
    assert "share no shape" in err and "(3 shapes)" in err
    assert main(["eval-compare", str(files["chair"]), str(files["half"])]) == 0
    assert "paired over the 2 shapes both hold (A has 3, B 3" in capsys.readouterr().out


def test_eval_later_depth_is_recorded_and_needs_sketch2depth(demo_bundle, tiny_data, tmp_path):
    out = tmp_path / "noref.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "ours",
                 "--weights", str(demo_bundle), "--views", "1,2", "--json", str(out), "--limit", "1",
                 "--split", "train", "--metric-points", "5000", "--later-depth", "silhouette"]) == 0
    res = json.loads(out.read_text())
    _check_schema(res, ("1", "2"))
    assert res["later_depth"] == "silhouette"
    bad = tmp_path / "vh.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
                 "--views", "1", "--json", str(bad), "--limit", "1", "--split", "train",
                 "--later-depth", "sketch"]) == 2
    assert not bad.exists()


def test_eval_mirror_is_recorded_and_changes_the_meshes(demo_bundle, tiny_data, tmp_path):
    args = ["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "ours", "--weights",
            str(demo_bundle), "--views", "1", "--limit", "1", "--split", "train", "--metric-points", "5000"]
    plain, mirrored = tmp_path / "plain.json", tmp_path / "mirror.json"
    assert main(args + ["--json", str(plain)]) == 0
    assert main(args + ["--json", str(mirrored), "--mirror", "mean"]) == 0
    a, b = json.loads(plain.read_text()), json.loads(mirrored.read_text())
    _check_schema(b, ("1",))
    assert a["mirror"] is None and b["mirror"] == "mean"
    assert a["per_shape"][0]["1"] != b["per_shape"][0]["1"]  # another mesh, other scores
    vh = tmp_path / "vh.json"
    assert main(["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull",
                 "--views", "1", "--json", str(vh), "--limit", "1", "--split", "train", "--mirror", "mean"]) == 0
    assert json.loads(vh.read_text())["mirror"] == "mean"


def test_mirrored_visual_hull_carves_each_sketch_and_its_mirror_image():
    """A disc drawn off-centre from the side (30 deg): the plain hull is a slanted cylinder far from
    its own mirror image; mirrored it is the hull of both discs' views, symmetric and inside the
    plain one, and carving the mirror image by hand gives the same mesh."""
    from model.cameras import IMG, View
    from model.evaluate import VisualHullReconstructor
    from model.metrics import mirror_iou

    yy, xx = np.mgrid[:IMG, :IMG]
    disc = (np.hypot(yy - IMG / 2, xx - IMG * 0.62) < IMG * 0.2).astype(np.float32)
    view = View(30, 15)
    rec = VisualHullReconstructor(resolution=64)
    plain = rec.add_view(disc, view)
    rec.reset()
    rec.mirror = "mean"
    sym = rec.add_view(disc, view)
    assert mirror_iou(plain, 20_000) < 0.6 < 0.97 < mirror_iou(sym, 20_000)
    assert 0.2 * plain.volume < sym.volume < 0.95 * plain.volume
    pts = sym.sample(2000, return_index=False) * 0.98  # just inside the mirrored hull's surface
    assert plain.contains(pts).mean() > 0.98
    rec.reset()
    rec.mirror = None
    rec.add_view(disc, view)
    by_hand = rec.add_view(np.ascontiguousarray(disc[:, ::-1]), View(-30, 15))
    np.testing.assert_allclose(by_hand.vertices, sym.vertices)


def test_first_view_depth_check_known_answer():
    import types

    import torch

    from model.evaluate import first_view_depth_check

    gt = np.ones((8, 8), np.float32)
    gt[2:6, 2:6] = np.array([0.2, 0.4, 0.6, 0.8], np.float32)[None, :]  # a slope: mean 0.5
    pred = np.ones((1, 1, 8, 8), np.float32)
    pred[0, 0, 2:6, 2:6] = 0.5  # the right silhouette, a constant depth

    class Stub(torch.nn.Module):
        cfg = types.SimpleNamespace(uses_depth=True, bf16=False)

        def __init__(self):
            super().__init__()
            self.p = torch.nn.Parameter(torch.zeros(1))

        def depth(self, s, views, hard=True):
            return torch.from_numpy(pred)

    rec = types.SimpleNamespace(session=types.SimpleNamespace(model=Stub()))
    c = first_view_depth_check(rec, np.zeros((8, 8), np.float32), View(30, 15), gt)
    assert c["mask_iou"] == 1.0
    assert abs(c["depth_l1"] - 0.2) < 1e-6 and abs(c["constant_l1"] - 0.2) < 1e-6  # no better than the constant


def test_cli_later_depth_choices_are_the_configs():
    from model.cli import build_parser
    from model.nets.config import LATER_DEPTH

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction")
    for cmd in ("eval", "export-weights"):
        opt = next(a for a in sub.choices[cmd]._actions if "--later-depth" in a.option_strings)
        assert tuple(opt.choices) == LATER_DEPTH


def test_eval_shards_merge_into_the_whole_run(tiny_data, tmp_path):
    args = ["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull", "--split", "train",
            "--views", "1,2", "--metric-points", "5000"]
    assert main(args + ["--json", str(tmp_path / "all.json")]) == 0
    for k in (1, 2):
        assert main(args + ["--json", str(tmp_path / f"p{k}.json"), "--shard", f"{k}/2"]) == 0
    p1, p2 = (json.loads((tmp_path / f"p{k}.json").read_text()) for k in (1, 2))
    assert [r["id"] for r in p1["per_shape"]] == ["s0", "s2"] and [r["id"] for r in p2["per_shape"]] == ["s1"]
    # given in either order, the merge restores the split's order and the whole run's figures
    assert main(["eval-merge", str(tmp_path / "p2.json"), str(tmp_path / "p1.json"),
                 "--json", str(tmp_path / "m.json")]) == 0
    whole, merged = (json.loads((tmp_path / f).read_text()) for f in ("all.json", "m.json"))
    assert merged["n_shapes"] == whole["n_shapes"] == 3
    assert [r["id"] for r in merged["per_shape"]] == [r["id"] for r in whole["per_shape"]]
    for k in ("1", "2"):
        for m in ("iou", "cd", "nc"):
            assert merged["views"][k][m] == pytest.approx(whole["views"][k][m], rel=1e-9)
    # a missing shard, a shard twice, a file that is no shard, or other settings are refused
    for files in (["p1.json"], ["p1.json", "p1.json"], ["p1.json", "all.json"]):
        assert main(["eval-merge", *(str(tmp_path / f) for f in files), "--json", str(tmp_path / "bad.json")]) == 2
    other = dict(p2, variant="ours")
    (tmp_path / "other.json").write_text(json.dumps(other))
    assert main(["eval-merge", str(tmp_path / "p1.json"), str(tmp_path / "other.json"),
                 "--json", str(tmp_path / "bad.json")]) == 2
    assert not (tmp_path / "bad.json").exists()
    assert main(args + ["--json", str(tmp_path / "x.json"), "--shard", "3/2"]) == 2


def test_eval_merge_refuses_shards_of_other_weights_limits_or_metric_points(tiny_data, tmp_path, capsys):
    """The weights, --limit and --metric-points are recorded, and shards that differ in one of
    them are not joined into a result no single run would give."""
    args = ["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull", "--split", "train",
            "--views", "1"]
    runs = {"p1": ["--shard", "1/2", "--limit", "3", "--metric-points", "2000"],
            "p2": ["--shard", "2/2", "--limit", "3", "--metric-points", "2000"],
            "p2_limit": ["--shard", "2/2", "--limit", "2", "--metric-points", "2000"],
            "p2_points": ["--shard", "2/2", "--limit", "3", "--metric-points", "3000"]}
    for name, extra in runs.items():
        assert main(args + extra + ["--json", str(tmp_path / f"{name}.json")]) == 0
    p1 = json.loads((tmp_path / "p1.json").read_text())
    assert p1["limit"] == 3 and p1["metric_points"] == 2000 and p1["weights"] is None
    p2 = json.loads((tmp_path / "p2.json").read_text())
    (tmp_path / "p2_weights.json").write_text(json.dumps(dict(p2, weights="other.pt")))
    assert main(["eval-merge", str(tmp_path / "p1.json"), str(tmp_path / "p2.json"),
                 "--json", str(tmp_path / "m.json")]) == 0
    merged = json.loads((tmp_path / "m.json").read_text())
    assert merged["limit"] == 3 and merged["metric_points"] == 2000 and merged["n_shapes"] == 3
    capsys.readouterr()
    for other, key in (("p2_limit", "limit"), ("p2_points", "metric_points"), ("p2_weights", "weights")):
        assert main(["eval-merge", str(tmp_path / "p1.json"), str(tmp_path / f"{other}.json"),
                     "--json", str(tmp_path / "bad.json")]) == 2
        assert repr(key) in capsys.readouterr().err
        assert not (tmp_path / "bad.json").exists()


def test_eval_views_in_any_order_or_repeated_are_one_run(tiny_data, tmp_path):
    """--views 3,1 and 1,3,3 are the same view counts: the files list them once, in order, and
    their shards merge."""
    args = ["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull", "--split", "train",
            "--metric-points", "2000", "--limit", "2"]
    assert main(args + ["--views", "3,1", "--shard", "1/2", "--json", str(tmp_path / "p1.json")]) == 0
    assert main(args + ["--views", "1,3,3", "--shard", "2/2", "--json", str(tmp_path / "p2.json")]) == 0
    p1 = json.loads((tmp_path / "p1.json").read_text())
    assert list(p1["views"]) == ["1", "3"]
    # files of earlier versions kept the order given
    (tmp_path / "p1_old.json").write_text(json.dumps(dict(p1, views={k: p1["views"][k] for k in ("3", "1")})))
    for first in ("p1", "p1_old"):
        assert main(["eval-merge", str(tmp_path / f"{first}.json"), str(tmp_path / "p2.json"),
                     "--json", str(tmp_path / f"m_{first}.json")]) == 0
        merged = json.loads((tmp_path / f"m_{first}.json").read_text())
        assert merged["n_shapes"] == 2 and sorted(merged["views"]) == ["1", "3"]


def test_eval_table_by_subtype_means_over_each_subtypes_shapes(tmp_path, capsys):
    data = tmp_path / "data"
    for sid, sub in (("a", "glider"), ("b", "airliner"), ("c", "glider")):
        (data / "shapes" / sid).mkdir(parents=True)
        (data / "shapes" / sid / "info.json").write_text(json.dumps({"id": sid, "subtype": sub}))
    (data / "shapes" / "d").mkdir()   # an imported shape: no info.json sub-type

    def row(sid, iou):
        return {"id": sid, "1": {"iou": iou, "cd": 0.001, "nc": 0.5}}
    res = {"category": "airplane", "variant": "ours", "n_shapes": 4, "data": str(data),
           "views": {"1": {"iou": 0.4, "cd": 0.001, "nc": 0.5}},
           "per_shape": [row("a", 0.2), row("b", 0.5), row("c", 0.4), row("d", 0.9)]}
    f = tmp_path / "ours.json"
    f.write_text(json.dumps(res))
    assert main(["eval-table", "--by-subtype", str(f)]) == 0
    rows = capsys.readouterr().out.strip().splitlines()[2:]
    cells = [[c.strip() for c in r.strip("|").split("|")] for r in rows]
    assert [c[:3] for c in cells] == [["ours: glider", "2", "0.300"], ["ours: airliner", "1", "0.500"],
                                      ["ours: -", "1", "0.900"]]
    other = tmp_path / "elsewhere"
    with pytest.raises(SystemExit, match="no shapes/ folder"):
        main(["eval-table", "--by-subtype", "--data", str(other), str(f)])
    del res["per_shape"]
    f.write_text(json.dumps(res))
    with pytest.raises(SystemExit, match="no per-shape scores"):
        main(["eval-table", "--by-subtype", str(f)])


def test_eval_table_grid_with_by_subtype_says_they_do_not_combine(tmp_path, capsys):
    data = tmp_path / "data"
    (data / "shapes" / "a").mkdir(parents=True)
    res = {"category": "chair", "variant": "ours", "n_shapes": 1, "data": str(data), "first_view": [30, 15],
           "views": {"1": {"iou": 0.4, "cd": 0.001, "nc": 0.5}},
           "per_shape": [{"id": "a", "1": {"iou": 0.4, "cd": 0.001, "nc": 0.5}}]}
    f = tmp_path / "t1.json"
    f.write_text(json.dumps(res))
    assert main(["eval-table", "--grid", "iou", str(f)]) == 0
    capsys.readouterr()
    # (it said the file "was not run with a fixed first view")
    assert main(["eval-table", "--grid", "iou", "--by-subtype", str(f)]) == 2
    err = capsys.readouterr().err
    assert "--grid" in err and "--by-subtype" in err and "not run with a fixed first view" not in err


def test_eval_subset_by_ids_or_subtype_is_recorded_and_checked(tiny_data, tmp_path):
    from model.evaluate import split_ids

    args = ["eval", "--category", "chair", "--data", str(tiny_data), "--variant", "visual-hull", "--split", "train",
            "--views", "1", "--metric-points", "2000"]
    assert main(args + ["--ids", "s2,s0", "--json", str(tmp_path / "ids.json")]) == 0
    res = json.loads((tmp_path / "ids.json").read_text())
    assert [r["id"] for r in res["per_shape"]] == ["s0", "s2"] and res["subset"] == {"ids": ["s2", "s0"]}
    assert split_ids("chair", tiny_data, "train", subtype="test") == ["s0", "s1", "s2"]   # the fixture's sub-type
    assert main(args + ["--subtype", "glider", "--json", str(tmp_path / "none.json")]) == 2
    assert main(args + ["--ids", "s0,nope", "--json", str(tmp_path / "none.json")]) == 2
    assert not (tmp_path / "none.json").exists()
    with pytest.raises(ValueError, match="nope"):
        split_ids("chair", tiny_data, "train", ids=["nope"])


def test_eval_sketch_transform_is_applied_to_every_view(tiny_data):
    from model.evaluate import evaluate

    seen = []

    def shrink(sk):
        seen.append(sk.shape)
        # the top half of every sketch erased: the carved hull loses what only that half showed
        out = np.array(sk)
        out[:128] = 0
        return out

    kw = dict(views=(1, 2), limit=2, split="train", n_metric=5000)
    plain = evaluate("chair", tiny_data, "visual-hull", **kw)
    cut = evaluate("chair", tiny_data, "visual-hull", sketch_transform=shrink, **kw)
    assert seen == [(256, 256)] * 4  # 2 shapes x 2 views
    assert [r["id"] for r in cut["per_shape"]] == [r["id"] for r in plain["per_shape"]]
    for k in ("1", "2"):
        assert cut["views"][k]["iou"] < plain["views"][k]["iou"] - 0.05


def test_precision_check_runs_the_int8_weights_in_bf16_as_documented(demo_bundle, tiny_data, monkeypatch):
    """(c) is the int8 weights *in bf16*, so int8_vs_bf16 measures the int8 storage alone: a bundle whose
    config says bf16 = False (the demo's) ran its int8 copy in fp32, against the bf16 one."""
    import trimesh

    import model.evaluate as ev
    from model.precision import compare

    flags = []

    class Rec:
        def __init__(self, category, model, device, resolution=128):
            flags.append(bool(model.cfg.bf16))

        def reset(self):
            pass

        def add_view(self, sketch, view):
            return trimesh.creation.box(extents=(0.4, 0.4, 0.4))

    monkeypatch.setattr(ev, "SessionReconstructor", Rec)
    res = compare(str(demo_bundle), str(tiny_data), limit=1, n_points=1000)
    assert flags == [False, True, True]  # fp32, bf16, int8 (bf16)
    assert len(res["int8_vs_bf16"]) == 3
