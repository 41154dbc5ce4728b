"""Reference photos (app.underlay) and their place in session files: no Qt, no display needed."""

import cv2
import numpy as np
import pytest

from app.session_io import canvas_restore, canvas_snapshot, underlays_restore
from app.sketch import Drafts, SketchHistory, Stroke, Tool
from app.underlay import MAX_SCALE, MAX_SIDE, MIN_SCALE, Underlay, load_underlay_image


def _photo(h=300, w=200) -> np.ndarray:
    img = np.full((h, w), 230, np.uint8)
    cv2.rectangle(img, (w // 4, h // 4), (3 * w // 4, 3 * h // 4), 20, -1)
    return img


def test_load_underlay_image_colour_alpha_depth_and_size(tmp_path):
    grey = _photo()
    bgr = cv2.merge([grey, grey, grey])
    cv2.imwrite(str(tmp_path / "c.jpg"), bgr)
    a = load_underlay_image(tmp_path / "c.jpg")
    assert a.dtype == np.uint8 and a.shape == (300, 200)
    assert abs(int(a[150, 100]) - 20) < 12 and abs(int(a[5, 5]) - 230) < 12
    # transparency composites on white; 16-bit is read as 8-bit
    bgra = cv2.merge([grey, grey, grey, np.where(grey < 100, 255, 0).astype(np.uint8)])
    cv2.imwrite(str(tmp_path / "t.png"), bgra)
    t = load_underlay_image(tmp_path / "t.png")
    assert t[5, 5] == 255 and t[150, 100] == 20
    cv2.imwrite(str(tmp_path / "d.png"), grey.astype(np.uint16) * 257)
    np.testing.assert_array_equal(load_underlay_image(tmp_path / "d.png"), grey)
    # a large photo is downsized, its aspect kept
    big = cv2.resize(grey, (1600, 2400), interpolation=cv2.INTER_NEAREST)
    cv2.imwrite(str(tmp_path / "big.png"), big)
    b = load_underlay_image(tmp_path / "big.png")
    assert b.shape == (MAX_SIDE, round(MAX_SIDE * 1600 / 2400))


def test_load_underlay_image_errors(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"\x89PNG\r\n\x1a\nnot really")
    with pytest.raises(ValueError, match="not an image this app can read"):
        load_underlay_image(tmp_path / "broken.png")
    (tmp_path / "empty.jpg").write_bytes(b"")
    with pytest.raises(ValueError, match="not an image"):
        load_underlay_image(tmp_path / "empty.jpg")
    with pytest.raises(ValueError, match="Could not read"):
        load_underlay_image(tmp_path / "missing.png")
    cv2.imwrite(str(tmp_path / "flat.png"), np.full((50, 50), 128, np.uint8))
    with pytest.raises(ValueError, match="single colour"):
        load_underlay_image(tmp_path / "flat.png")


def test_underlay_placement_moves_scales_and_round_trips():
    u = Underlay(_photo(), (30, 15), "chair.jpg")
    x, y, w, h = u.rect()
    assert (w, h) == pytest.approx((200 / 300, 1.0)) and (x + w / 2, y + h / 2) == pytest.approx((0.5, 0.5))
    m = u.moved(0.2, -0.1)
    assert m.center == pytest.approx((0.7, 0.4)) and u.center == (0.5, 0.5)  # immutable
    assert u.moved(5, -5).center == (1.0, 0.0)  # its middle stays on the canvas
    assert u.scaled(100).scale == MAX_SCALE and u.scaled(1e-3).scale == MIN_SCALE
    s = m.scaled(0.5)
    assert s.rect()[2] == pytest.approx(w * 0.5) and s.center == m.center
    assert s.fitted().center == (0.5, 0.5) and s.fitted().scale == 1.0
    f = s.flipped()
    np.testing.assert_array_equal(f.image, s.image[:, ::-1])
    assert f.placement() == s.placement() and np.array_equal(f.flipped().image, s.image)
    back = Underlay.from_placement(s.image, s.placement())
    assert back.placement() == s.placement()
    with pytest.raises(ValueError, match="corrupt"):
        Underlay.from_placement(s.image, {"view": [0, 0]})
    with pytest.raises(ValueError, match="uint8"):
        Underlay(np.zeros((10, 10), np.float32), (0, 0))
    with pytest.raises(ValueError, match="opacity"):
        Underlay(_photo(), (0, 0), opacity=0.0)
    # a session file's photo placed where it could never show (NaN, far off) came back invisible, and no drag
    # brought a NaN centre back; it comes back on the drawing area (the session's canvas is not refused for it)
    for centre, want in (([float("nan"), 0.3], (0.5, 0.3)), ([0.5, float("inf")], (0.5, 0.5)),
                         ([40.0, -2.0], (1.0, 0.0))):
        got = Underlay.from_placement(s.image, dict(s.placement(), center=centre))
        assert got.center == want and got.moved(-0.1, 0.1).center == pytest.approx((want[0] - 0.1, want[1] + 0.1))
    with pytest.raises(ValueError, match="centre"):
        Underlay(_photo(), (0, 0), center=(float("nan"), 0.5))


def test_session_files_keep_reference_photos(tmp_path):
    from model.recording import Recorder, SessionFileError, load_session

    hist = SketchHistory()
    hist.push(hist.current.add(Stroke(Tool.PEN, ((0.2, 0.2), (0.7, 0.6)), 0.01)))
    photos = [Underlay(_photo(), (30, 15), "front.jpg", opacity=0.6, center=(0.4, 0.55), scale=1.3),
              Underlay(_photo(120, 640), (90, 0), "side.png")]
    doc, images = canvas_snapshot((30, 15), hist, Drafts(), photos)
    assert len(doc["underlays"]) == 2 and all(doc["underlays"][i]["image"] in images for i in range(2))
    rec = Recorder("chair")
    rec.save(tmp_path / "s", doc, images)
    sf = load_session(tmp_path / "s")
    key, h2, _ = canvas_restore(sf.canvas, sf.image)
    back = underlays_restore(sf.canvas, sf.image)
    assert key == (30, 15) and h2.current.ink == hist.current.ink
    assert set(back) == {(30, 15), (90, 0)}
    for u in photos:
        b = back[u.view]
        assert b.placement() == u.placement()
        np.testing.assert_array_equal(b.image, u.image)  # PNG: lossless
    # a document without photos has none; the canvas's sketches must stay 256x256, photos need not
    assert underlays_restore(canvas_snapshot((0, 0), hist, Drafts())[0], sf.image) == {}
    name = doc["underlays"][1]["image"]
    cv2.imwrite(str(tmp_path / "s" / name), np.zeros((MAX_SIDE + 1, 10), np.uint8))
    with pytest.raises(SessionFileError, match="larger than"):
        load_session(tmp_path / "s")
    base_doc, base_images = canvas_snapshot((0, 0), SketchHistory(
        states=[hist.current.with_base(np.zeros((256, 256), np.float32), "image")], index=0), Drafts())
    rec.save(tmp_path / "t", base_doc, base_images)
    cv2.imwrite(str(tmp_path / "t" / base_doc["bases"][0]), np.zeros((300, 256), np.uint8))
    with pytest.raises(SessionFileError, match="expected 256x256"):
        load_session(tmp_path / "t")
