"""The canvas's drawing model (app.sketch): no Qt, no display needed."""

import cv2
import numpy as np
import pytest

from app.sketch import (
    BAR_PX,
    OUTLINE_GROW_PX,
    PEN_MIN_PX,
    SIZE,
    Drafts,
    Sketch,
    SketchHistory,
    Stroke,
    Tool,
    grow_outline,
    load_sketch_image,
    view_key,
)


def _line(tool=Tool.PEN, a=(0.2, 0.2), b=(0.8, 0.6), width=3 / 512):
    a, b = np.asarray(a, float), np.asarray(b, float)
    pts = [a + (b - a) * t for t in np.linspace(0, 1, 30)]
    return Stroke(tool, tuple((float(x), float(y)) for x, y in pts), width)


def test_raster_is_binary_256_and_thin_whatever_the_width():
    for width_px, side in ((1, 300), (3, 512), (12, 1400), (12, 256)):
        sk = Sketch().add(_line(width=width_px / side))
        r = sk.raster()
        assert r.shape == (SIZE, SIZE) and r.dtype == np.float32
        assert set(np.unique(r)) <= {0.0, 1.0}
        # a 1..2 px line: stroke pixels per unit of length stay within [1, 2.6] px
        length = np.hypot(0.6 * SIZE, 0.4 * SIZE)
        assert 0.9 <= r.sum() / length <= 2.6, (width_px, side, r.sum() / length)
        # and it is one connected line (8-connectivity), no dotted gaps
        n, _ = cv2.connectedComponents(r.astype(np.uint8), connectivity=8)
        assert n == 2


def test_raster_follows_normalized_coordinates():
    sk = Sketch().add(Stroke(Tool.LINE, ((0.25, 0.5), (0.75, 0.5)), 2 / 512))
    rows, cols = np.nonzero(sk.raster())
    assert abs(rows.mean() - 127.5) <= 1.0
    assert cols.min() in range(62, 66) and cols.max() in range(190, 194)


def test_bar_is_the_outline_of_a_band_whatever_the_width():
    # a horizontal bar: two lines of the pen's width, BAR_PX apart (outer edges BAR_PX + PEN_MIN_PX),
    # round ends; the inside stays empty, so the model sees a thin part's two outlines
    for width in (BAR_PX / SIZE, 1.0 / SIZE):
        sk = Sketch().add(Stroke(Tool.BAR, ((0.25, 0.5), (0.75, 0.5)), width))
        r = sk.raster()
        assert r.shape == (SIZE, SIZE) and set(np.unique(r)) <= {0.0, 1.0}
        band = max(width * SIZE, 2 * PEN_MIN_PX)
        rows = np.nonzero(r[:, 128])[0]
        # two lines of PEN_MIN_PX across, spanning band + PEN_MIN_PX: hollow between them
        assert len(rows) == 2 * PEN_MIN_PX and rows.max() - rows.min() + 1 == band + PEN_MIN_PX, rows
        n, _ = cv2.connectedComponents(r.astype(np.uint8), connectivity=8)
        assert n == 2  # one closed outline (the caps join the two lines)
        cols = np.nonzero(r[127])[0]
        assert cols.min() < 64 - band / 2 + 2 and cols.max() > 191 + band / 2 - 2  # the round caps
    # a bar over earlier ink adds its outline and erases nothing
    pen = Sketch().add(_line(a=(0.5, 0.2), b=(0.5, 0.8)))
    both = pen.add(Stroke(Tool.BAR, ((0.25, 0.5), (0.75, 0.5)), BAR_PX / SIZE))
    assert (both.raster() >= pen.raster()).all() and both.raster().sum() > pen.raster().sum()
    assert Tool.BAR.adds and Tool.BAR.straight and not Tool.PEN.straight


def test_grow_outline_widens_closed_outlines_outward_only():
    img = np.zeros((64, 64), bool)
    cv2.circle(img.view(np.uint8), (32, 32), 16, 1, 2)  # a closed outline, 2 px wide
    img[30:32, 26:38] = True  # an inner line
    img[5:7, 5:25] = True  # an open line outside it
    grown = grow_outline(img, img, 1)
    assert (grown >= img).all()
    new = grown & ~img
    d = np.hypot(*np.nonzero(new)[::-1] - np.array([[32], [32]]))
    assert new.sum() > 80 and d.min() > 16  # the circle's outside only: a ring around its outer edge
    assert not new[5:7].any() and not new[3:9, 3:27].any()  # the open line stays 2 px
    inside = np.zeros_like(img)  # inside the circle, the inner line included: as drawn
    cv2.circle(inside.view(np.uint8), (32, 32), 12, 1, -1)
    assert (grown & inside).sum() == (img & inside).sum()
    assert (grow_outline(img, img, 2).sum() > grown.sum()) and (grow_outline(img, img, 0) == img).all()
    # only pixels of ``strokes`` grow: an outline of the base layer stays as it is
    assert (grow_outline(img, np.zeros_like(img), 1) == img).all()


def test_engine_image_grows_the_strokes_outlines_for_its_categories():
    assert OUTLINE_GROW_PX.get("animal") == 1 and OUTLINE_GROW_PX.get("chair", 0) == 0
    pts = tuple((0.5 + 0.2 * np.cos(t), 0.5 + 0.2 * np.sin(t)) for t in np.linspace(0, 2 * np.pi, 60))
    sk = Sketch().add(Stroke(Tool.PEN, pts, 2 / SIZE))
    r = sk.raster()
    assert (sk.engine_image("chair") == r).all() and (sk.engine_image("airplane") == r).all()
    a = sk.engine_image("animal")
    assert a.dtype == np.float32 and a.shape == (SIZE, SIZE) and set(np.unique(a)) <= {0.0, 1.0}
    assert (a >= r).all() and 250 < (a - r).sum() < 500  # a one-pixel ring around a 52-px radius
    assert (a == grow_outline(r > 0, r > 0, 1)).all()
    # over a base (a reference sketch): the base's own outline does not grow, the strokes' does
    base = np.zeros((SIZE, SIZE), np.float32)
    cv2.rectangle(base, (20, 20), (60, 60), 1.0, 2)
    with_base = Sketch(base=base, base_kind="reference").add(Stroke(Tool.PEN, pts, 2 / SIZE))
    grown = with_base.engine_image("animal") - with_base.raster()
    assert grown[:70, :70].sum() == 0 and (grown > 0).sum() == (a - r).sum()
    assert (Sketch(base=base).engine_image("animal") == base).all()  # no strokes: the base as it is


def test_eraser_removes_base_and_earlier_strokes_only():
    base = np.zeros((SIZE, SIZE), np.float32)
    base[100:102, 20:236] = 1.0
    sk = Sketch(base=base, base_kind="reference").add(_line())
    erase = Stroke(Tool.ERASER, ((0.5, 0.0), (0.5, 1.0)), 30 / 512)
    er = sk.add(erase)
    r0, r1 = sk.raster(), er.raster()
    assert r1.sum() < r0.sum()
    assert r1[:, 121:134].sum() == 0  # a ~15 px wide cut
    after = er.add(_line())  # drawn after the eraser: kept
    assert after.raster()[:, 121:134].sum() > 0
    assert sk.base is not None and not sk.base.flags.writeable


def test_mask_brush_and_unmask():
    sk = Sketch().add(Stroke(Tool.MASK, ((0.3, 0.5), (0.7, 0.5)), 40 / 512))
    m = sk.mask_raster()
    assert m.dtype == bool and m.shape == (SIZE, SIZE) and m.sum() > 1000
    assert not sk.has_ink and sk.has_mask
    sk2 = sk.add(Stroke(Tool.UNMASK, ((0.2, 0.5), (0.8, 0.5)), 80 / 512))
    assert not sk2.mask_raster().any() and not sk2.has_mask
    assert sk.mask_cleared().mask == () and sk.cleared().mask == sk.mask


def test_history_undo_redo_and_dirty():
    h = SketchHistory()
    assert not h.dirty and not h.can_undo
    a = h.push(h.current.add(_line()))
    assert h.dirty and h.can_undo
    h.undo()
    assert h.current.is_blank and h.can_redo and not h.dirty
    assert h.redo() is a
    h.mark_clean()
    assert not h.dirty
    h.push(a.cleared())
    assert not h.dirty  # a cleared canvas holds nothing new
    h.push(h.current.add(_line()))
    assert h.dirty
    # a reference arriving on a fresh canvas replaces it instead of adding an undo step
    f = SketchHistory()
    ref = np.zeros((SIZE, SIZE), np.float32)
    ref[10, 10] = 1
    f.replace_or_push(f.current.with_base(ref, "reference"))
    assert not f.can_undo and not f.dirty and f.current.base_kind == "reference"


def test_scaling_strokes_and_zoomed():
    sk = Sketch().add(Stroke(Tool.LINE, ((0.25, 0.5), (0.75, 0.5)), 2 / 512))
    z = sk.zoomed(1.5).raster()
    cols = np.nonzero(z)[1]
    assert cols.min() in range(30, 36) and cols.max() in range(220, 226)
    base = np.zeros((SIZE, SIZE), np.float32)
    base[127:129, 64:192] = 1
    zb = Sketch(base=base, base_kind="reference").zoomed(0.5).raster()
    c = np.nonzero(zb)[1]
    assert c.min() in range(94, 98) and c.max() in range(158, 162)


def test_view_keys_and_drafts():
    assert view_key(-15.2, 14.6) == (345, 15) and view_key(360, 0) == (0, 0)
    d = Drafts()
    h = SketchHistory()
    h.push(h.current.add(_line()))
    d.keep((30, 15), h)
    assert (30, 15) in d and len(d) == 1
    h.mark_clean()
    d.discard_clean()
    assert len(d) == 0


def _write(path, img):
    assert cv2.imwrite(str(path), img)
    return path


def test_load_sketch_image_polarity_and_size(tmp_path):
    dark_on_light = np.full((300, 500), 255, np.uint8)
    cv2.line(dark_on_light, (50, 150), (450, 150), 0, 2)
    a = load_sketch_image(_write(tmp_path / "a.png", dark_on_light))
    light_on_dark = 255 - dark_on_light
    b = load_sketch_image(_write(tmp_path / "b.jpg", cv2.cvtColor(light_on_dark, cv2.COLOR_GRAY2BGR)))
    for r in (a, b):
        assert r.shape == (SIZE, SIZE) and r.dtype == np.float32 and set(np.unique(r)) <= {0.0, 1.0}
        rows, cols = np.nonzero(r)
        assert abs(rows.mean() - 127.5) < 3 and cols.min() < 40 and cols.max() > 215
        assert r.mean() < 0.05  # lines, not a filled background
    thick = np.full((256, 256), 255, np.uint8)
    cv2.line(thick, (30, 128), (226, 128), 0, 15)
    t = load_sketch_image(_write(tmp_path / "t.png", thick))
    assert np.ptp(np.nonzero(t)[0]) <= 3  # thinned to ~2 px


def test_load_sketch_image_errors(tmp_path):
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    with pytest.raises(ValueError, match="not an image"):
        load_sketch_image(bad)
    with pytest.raises(ValueError, match="Could not read"):
        load_sketch_image(tmp_path / "missing.png")
    blank = _write(tmp_path / "blank.png", np.full((64, 64), 255, np.uint8))
    with pytest.raises(ValueError, match="no visible lines"):
        load_sketch_image(blank)
