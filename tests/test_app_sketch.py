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


def test_a_mask_used_up_by_an_edit_comes_back_with_undo_as_seen_and_is_saved_so():
    from app.session_io import canvas_restore, canvas_snapshot
    from app.sketch import Drafts

    h = SketchHistory()
    used = h.push(h.current.add(_line()).add(Stroke(Tool.MASK, ((0.2, 0.2), (0.6, 0.6)), 0.05)))
    h.mark_clean(used)
    h.push(used.mask_cleared())
    h.mark_clean(keep=True)  # what the window does after a masked edit
    assert not h.dirty and h.undo() is used and not h.dirty
    doc, images = canvas_snapshot((0, 15), h, Drafts())
    _, h2, _ = canvas_restore(doc, lambda name: images[name])
    assert h2.current.has_mask and not h2.dirty and h2.redo().mask == () and not h2.dirty
    h2.push(h2.current.add(_line()))
    h2.mark_clean()  # a later generation: only what it saw is clean
    h2.undo()
    assert h2.seen is None and not h2.current.mask and h2.dirty  # its ink is no longer what the shape saw last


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


def test_a_history_zoomed_starts_over_from_its_clean_state_zoomed_and_keeps_what_was_seen():
    """``SketchHistory.zoom`` (a global scaling, or a shape undo across one, zooms the canvas and every draft):
    the clean state zoomed, the current one zoomed on top and still to generate; a state a masked edit used
    (``seen``) stays not to generate; a factor of 1 changes nothing."""
    h = SketchHistory()
    clean = h.push(h.current.add(_line()))
    h.mark_clean()
    cur = h.push(clean.add(_line(a=(0.3, 0.7), b=(0.6, 0.9))))
    h.zoom(1.0)
    assert h.current is cur and h.can_undo
    h.zoom(1.25)
    assert h.dirty and h.can_undo and not h.can_redo
    for got, was in zip(h.current.ink, cur.ink):
        np.testing.assert_allclose(np.asarray(got.points) - 0.5, (np.asarray(was.points) - 0.5) * 1.25)
    assert h.undo() is h.clean and not h.dirty and not h.can_undo
    np.testing.assert_allclose(np.asarray(h.clean.ink[0].points) - 0.5, (np.asarray(clean.ink[0].points) - 0.5) * 1.25)
    # the canvas after a masked edit, Ctrl+Z'd back to the mask it used: not to generate, zoomed or not
    e = SketchHistory()
    used = e.push(e.current.add(_line()).add(Stroke(Tool.MASK, ((0.2, 0.2), (0.6, 0.6)), 0.05)))
    e.mark_clean(used)
    e.push(used.mask_cleared())
    e.mark_clean(keep=True)
    e.undo()
    e.zoom(0.8)
    assert e.current.has_mask and not e.dirty
    # drafts are zoomed the same way, each in place
    d = Drafts()
    d.keep((30, 15), h)
    d.zoom(0.8)
    assert d.take((30, 15)) is h and h.current.ink[0].width == pytest.approx(clean.ink[0].width)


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


def test_load_sketch_image_keeps_grey_and_light_lines(tmp_path):
    """A mid-grey pencil line on white, and a grey line on black, are lines: the image's 8-bit levels are
    scaled once (a second scaling took every level above 1 as white, and said "no visible lines")."""
    for name, paper, pen in (("pencil.png", 255, 120), ("chalk.png", 0, 140)):
        img = np.full((200, 200), paper, np.uint8)
        cv2.line(img, (20, 20), (180, 180), pen, 3)
        cv2.imwrite(str(tmp_path / name), img)
        s = load_sketch_image(tmp_path / name)
        ink = s > 0.5
        assert 300 < ink.sum() < 3000, name
        ys, xs = np.nonzero(ink)
        assert np.abs(ys - xs).max() <= 4, name  # on the diagonal, not the paper


def test_load_sketch_image_transparency_and_16_bit(tmp_path):
    """Uniform ink on transparency is its alpha; other transparency is paper (white), 16-bit scaled down: the rules
    ``model.images`` holds for the engine CLI and the session files too."""
    line = np.zeros((256, 256), np.uint8)
    cv2.line(line, (30, 128), (226, 128), 255, 2)
    ink = np.zeros((256, 256, 4), np.uint16)  # black ink on transparency, 16 bits a channel
    ink[..., 3] = line.astype(np.uint16) * 257
    paper = np.zeros((256, 256, 4), np.uint8)  # dark line on opaque white paper, transparent margins
    paper[..., :3] = (255 - line)[..., None]
    paper[40:-40, :, 3] = 255
    for name, img in (("ink.png", ink), ("paper.png", paper)):
        r = load_sketch_image(_write(tmp_path / name, img))
        rows, cols = np.nonzero(r)
        assert rows.size and abs(rows.mean() - 128) < 2 and cols.min() < 40 and cols.max() > 215, name
        assert r.mean() < 0.02, name  # the line, not the paper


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


def test_an_image_whose_header_claims_too_many_pixels_is_refused_with_a_message(tmp_path):
    """OpenCV raises (not returns None) for a header over its pixel limit: File > Load sketch and Load reference
    photo, which say why a file cannot be used when it raises ValueError, raised cv2.error out of the slot."""
    import struct
    import zlib

    from app.underlay import load_underlay_image

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    huge = tmp_path / "huge.png"  # 60000 x 60000 grey (3.6e9 pixels), one row of data: a damaged or hostile file
    huge.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", 60000, 60000, 8, 0, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(b"\x00" + b"\xff" * 60000)) + chunk(b"IEND", b""))
    for load in (load_sketch_image, load_underlay_image):
        with pytest.raises(ValueError, match="huge.png is too large to load"):
            load(huge)


# -- the lasso selection (Sketch.select, Sketch.edit_selection) -------------------------------------

from app.sketch import _reach, point_in_polygon, polygon_region  # noqa: E402


def _box(x0, y0, x1, y1):
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


def _shift(img, dx, dy):
    out = np.zeros_like(img)
    h, w = img.shape
    out[max(dy, 0):h + min(dy, 0), max(dx, 0):w + min(dx, 0)] = img[max(-dy, 0):h + min(-dy, 0),
                                                                    max(-dx, 0):w + min(-dx, 0)]
    return out


def _grow(a):
    return cv2.dilate(a.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


def _edit(sk, lasso, op, offset=(0.0, 0.0), factor=1.0):
    sel = sk.select(lasso)
    assert sel is not None
    return sk.edit_selection(sel, op, offset, factor)


def test_selection_region_and_polygon_helpers():
    r = polygon_region(_box(0.25, 0.25, 0.5, 0.75))
    assert r.shape == (SIZE, SIZE) and r.dtype == bool
    assert r[100, 100] and not r[100, 140] and not r[40, 100]
    assert abs(int(r.sum()) - 64 * 128) <= 2 * (64 + 128)
    assert point_in_polygon(_box(0.2, 0.2, 0.4, 0.4), (0.3, 0.3))
    assert not point_in_polygon(_box(0.2, 0.2, 0.4, 0.4), (0.5, 0.3))
    sk = Sketch(ink=(_line(),))
    with pytest.raises(ValueError, match="at least 3"):
        sk.select(((0.1, 0.1), (0.2, 0.2)))
    sel = sk.select(_box(0, 0, 1, 1))
    with pytest.raises(ValueError, match="unknown selection edit"):
        sk.edit_selection(sel, "rotate")
    with pytest.raises(ValueError, match="finite"):
        sk.edit_selection(sel, "move", (float("nan"), 0))
    assert sk.select(_box(0.85, 0.05, 0.95, 0.15)) is None  # nothing drawn there
    out, after = sk.edit_selection(sel, "move", (0.1, 0.0))
    assert np.allclose(after.lasso, _box(26 / SIZE, 0, 1 + 26 / SIZE, 1))  # whole pixels
    assert after.strokes == out.ink and not after.pixels.any()  # the moved stroke, no base pixels
    assert sk.edit_selection(sel, "delete")[1] is None


def test_moving_whole_strokes_keeps_them_vectors_and_the_reference_untouched():
    ref = np.zeros((SIZE, SIZE), np.float32)
    ref[200:204, 20:230] = 1.0
    leg = _line(a=(0.2, 0.2), b=(0.3, 0.6))
    other = _line(a=(0.7, 0.1), b=(0.9, 0.3))
    sk = Sketch(base=ref, base_kind="reference", ink=(leg, other), mask=(_line(Tool.MASK, width=0.05),))
    lasso = _box(0.15, 0.15, 0.35, 0.65)
    assert sk.select(lasso) is not None and sk.select(_box(0.4, 0.3, 0.6, 0.5)) is None
    out, after = _edit(sk, lasso, "move", (0.2, 0.05))
    assert out.base is sk.base and out.base_kind == "reference" and out.mask == sk.mask
    assert len(out.ink) == 2 and out.ink[1] is other and after.strokes == (out.ink[0],)
    assert np.allclose(np.asarray(out.ink[0].points) - np.asarray(leg.points), (51 / SIZE, 13 / SIZE))
    alone = Sketch(ink=(leg,)).raster()
    expect = np.maximum(_shift(alone, 51, 13), Sketch(base=ref, ink=(other,)).raster())
    assert np.array_equal(out.raster(), expect)
    # duplicate: the original stays, the copy is a stroke more; delete takes it away
    dup, copy = _edit(sk, lasso, "duplicate", (0.2, 0.0))
    assert len(dup.ink) == 3 and dup.ink[:2] == sk.ink and copy.strokes == (dup.ink[2],)
    assert np.array_equal(dup.raster(), np.maximum(sk.raster(), _shift(alone, 51, 0)))
    gone, none = _edit(sk, lasso, "delete")
    assert gone.ink == (other,) and gone.base is sk.base and none is None


def test_a_moved_part_is_selected_alone_at_its_new_place():
    leg = _line(a=(0.2, 0.3), b=(0.25, 0.7))
    seat = _line(a=(0.45, 0.22), b=(0.8, 0.25))
    sk = Sketch(ink=(leg, seat))
    out, after = _edit(sk, _box(0.1, 0.2, 0.35, 0.8), "move", (0.3, 0.0))
    assert point_in_polygon(after.lasso, seat.points[0])  # the lasso now covers the seat's end ...
    dup, _ = out.edit_selection(after, "duplicate", (0.05, 0.05))
    assert dup.ink[:2] == out.ink and out.ink[1] is seat and len(dup.ink) == 3  # ... but takes the leg only
    assert dup.base is None


def test_a_selected_whole_stroke_leaves_the_strokes_it_crosses_whole():
    from app.sketch import Selection

    across = _line(a=(0.2, 0.5), b=(0.8, 0.5))
    leg = _line(a=(0.5, 0.3), b=(0.52, 0.7))
    sk = Sketch(ink=(across, leg))
    sel = Selection(_box(0.45, 0.25, 0.57, 0.75), (leg,), np.zeros((SIZE, SIZE), bool))  # as after a move
    for op in ("delete", "move", "flip"):
        out, _ = sk.edit_selection(sel, op, (0.0, 0.1))
        assert out.ink[0] is across and out.base is None, op
    assert np.array_equal(sk.edit_selection(sel, "delete")[0].raster(), Sketch(ink=(across,)).raster())


def test_moving_part_of_the_reference_and_a_crossing_stroke_leaves_the_rest_unchanged():
    ref = np.zeros((SIZE, SIZE), np.float32)
    ref[60:62, 30:220] = 1.0  # a long line the lasso cuts
    ref[150:190, 100] = 1.0
    crossing = _line(a=(0.1, 0.8), b=(0.9, 0.8))
    sk = Sketch(base=ref, base_kind="reference", ink=(crossing,))
    lasso = _box(0.3, 0.15, 0.5, 0.9)
    cut = polygon_region(lasso)
    out, after = _edit(sk, lasso, "move", (0.0, -0.1))
    assert out.base_kind == "image" and out.ink == ()  # the crossing stroke became pixels
    before, now = sk.raster() > 0, out.raster() > 0
    dest = _shift(cut, 0, -26)
    keep = ~_grow(cut | dest)
    assert np.array_equal(before[keep], now[keep])
    assert np.array_equal(now[dest & ~cut], _shift(before & cut, 0, -26)[dest & ~cut])
    assert not now[cut & ~dest].any()
    assert np.array_equal(after.pixels, _shift(before & cut, 0, -26))  # what moved, not the place
    # the same lasso deletes: nothing inside, the rest as it was
    gone = _edit(sk, lasso, "delete")[0].raster() > 0
    assert not gone[cut].any() and np.array_equal(gone[~_grow(cut)], before[~_grow(cut)])


def test_an_erased_gap_moves_with_its_stroke_and_erasers_elsewhere_keep_working():
    stroke = _line(a=(0.2, 0.3), b=(0.45, 0.3))
    eraser = Stroke(Tool.ERASER, ((0.33, 0.25), (0.33, 0.35)), 10 / SIZE)
    far = _line(a=(0.6, 0.6), b=(0.9, 0.9))
    far_eraser = Stroke(Tool.ERASER, ((0.75, 0.7), (0.75, 0.8)), 10 / SIZE)
    late = _line(a=(0.7, 0.9), b=(0.8, 0.6))  # drawn over far_eraser: must not be erased
    sk = Sketch(ink=(stroke, eraser, far, far_eraser, late))
    before = sk.raster() > 0
    assert not before[77, 84]  # the gap
    lasso = _box(0.15, 0.2, 0.5, 0.4)
    out, _ = _edit(sk, lasso, "move", (0.0, 0.3))
    now = out.raster() > 0
    dy = int(round(0.3 * SIZE))
    cut = polygon_region(lasso)
    dest = _shift(cut, 0, dy)
    assert np.array_equal(now[dest], _shift(before & cut, 0, dy)[dest])  # gap included
    keep = ~_grow(cut | dest)
    assert np.array_equal(before[keep], now[keep])
    assert far in out.ink and far_eraser in out.ink and late in out.ink  # untouched strokes stay vectors
    # a whole stroke with a later eraser beside (not over) the lasso: deleted, the eraser kept working
    gone, _ = _edit(Sketch(ink=(stroke, Stroke(Tool.ERASER, ((0.47, 0.2), (0.47, 0.4)), 8 / SIZE), far)),
                    _box(0.15, 0.27, 0.455, 0.33), "delete")
    assert not (gone.raster() > 0)[:128].any() and far in gone.ink


def test_flip_mirrors_the_part_in_place_and_twice_is_the_original():
    s = Stroke(Tool.PEN, ((0.2, 0.2), (0.3, 0.25), (0.3, 0.6)), 3 / 512)
    sk = Sketch(ink=(s,))
    once, sel = _edit(sk, _box(0.1, 0.1, 0.4, 0.7), "flip")
    xs = np.asarray(once.ink[0].points)[:, 0]
    assert np.allclose(xs, np.array([0.3, 0.2, 0.2]))  # about x = 0.25
    back, _ = once.edit_selection(sel, "flip")
    assert np.allclose(np.asarray(back.ink[0].points), np.asarray(s.points))


def test_scale_resizes_the_part_about_its_middle_and_keeps_shrunk_lines_whole():
    ref = np.zeros((SIZE, SIZE), np.float32)
    ref[100:102, 60:160] = 1.0  # a 100-px line of the reference
    ref[60:140, 110] = 1.0
    leg = _line(a=(0.3, 0.3), b=(0.3, 0.5))
    sk = Sketch(base=ref, base_kind="reference", ink=(leg,))
    lasso = _box(0.2, 0.2, 0.7, 0.6)  # middle (0.45, 0.4)
    small, sel = _edit(sk, lasso, "scale", factor=0.5)
    assert np.allclose(np.asarray(small.ink[0].points), (np.asarray(leg.points) - (0.45, 0.4)) * 0.5 + (0.45, 0.4))
    assert small.ink[0].width == leg.width
    r = np.asarray(small.base) > 0
    cols = np.nonzero(r[100:104].any(0))[0]  # the line (x 60..160), now 87.6..137.6 about x = 115.2
    assert 47 <= cols.max() - cols.min() + 1 <= 53 and abs((cols.min() + cols.max() + 1) / 2 - 112.6) <= 1.5
    n, _ = cv2.connectedComponents(r.astype(np.uint8))
    assert n == 2  # one piece (and the background): shrunk lines stay connected
    big, _ = small.edit_selection(sel, "scale", factor=2.0)
    cols = np.nonzero((np.asarray(big.base) > 0)[99:103].any(0))[0]
    assert 96 <= cols.max() - cols.min() + 1 <= 104 and abs(cols.min() - 60) <= 2
    assert np.allclose(np.asarray(big.ink[0].points), np.asarray(leg.points))
    with pytest.raises(ValueError, match="scales by"):
        _edit(sk, lasso, "scale", factor=10.0)


def _random_sketch(rng, trial):
    ink = []
    for _ in range(int(rng.integers(3, 9))):
        tool = Tool.ERASER if rng.random() < 0.3 else (Tool.BAR if rng.random() < 0.2 else Tool.PEN)
        pts = tuple(map(tuple, rng.uniform(0.05, 0.95, (int(rng.integers(2, 6)), 2)).tolist()))
        width = 12 / SIZE if tool is Tool.ERASER else (BAR_PX / SIZE if tool is Tool.BAR else 3 / 512)
        ink.append(Stroke(tool, pts[:2] if tool is Tool.BAR else pts, width))
    base = (rng.random((SIZE, SIZE)) < 0.02).astype(np.float32) if trial % 2 else None
    return Sketch(base=base, base_kind="reference" if base is not None else "", ink=tuple(ink))


def _moved(op, lasso, offset, region):
    """Where ``region`` lands under the edit (as ``Sketch.edit_selection`` maps whole pixels)."""
    if op == "delete":
        return np.zeros_like(region)
    if op == "scale":
        from app.sketch import _selection_transform

        return _selection_transform(np.asarray(lasso), op, offset, SCALE).pixels(region)
    if op == "flip":
        poly = np.asarray(lasso)
        f2 = int(round((poly[:, 0].min() + poly[:, 0].max()) * SIZE))
        rows, cols = np.nonzero(region)
        out = np.zeros_like(region)
        ok = (f2 - 1 - cols >= 0) & (f2 - 1 - cols < SIZE)
        out[rows[ok], (f2 - 1 - cols)[ok]] = True
        return out
    return _shift(region, int(round(offset[0] * SIZE)), int(round(offset[1] * SIZE)))


SCALE = 1.3


@pytest.mark.parametrize("op", ["move", "duplicate", "delete", "flip", "scale"])
def test_random_sketches_change_only_where_the_selection_leaves_or_lands(op):
    rng = np.random.default_rng({"move": 1, "duplicate": 2, "delete": 3, "flip": 4, "scale": 5}[op])
    for trial in range(12):
        sk = _random_sketch(rng, trial)
        x0, y0 = rng.uniform(0.1, 0.5, 2)
        lasso = _box(x0, y0, x0 + 0.35, y0 + 0.35)
        offset = tuple(rng.uniform(-0.2, 0.2, 2))
        sel = sk.select(lasso)
        if sel is None:
            assert not (sk.raster() > 0)[polygon_region(lasso)].any()
            continue
        out, after = sk.edit_selection(sel, op, offset, SCALE)
        before, now = sk.raster() > 0, out.raster() > 0
        cut = polygon_region(lasso)
        for s in sel.strokes:
            cut |= _reach(s)
        keep = ~_grow(cut | _moved(op, lasso, offset, cut))
        assert np.array_equal(before[keep], now[keep]), (op, trial)
        if op == "delete":
            assert not (now & polygon_region(lasso)).any() and after is None, (op, trial)
        if op == "duplicate":
            assert (now | ~before).all(), (op, trial)  # nothing of the original is lost
        if op in ("move", "duplicate"):  # what the lasso held is at its new place, and selected there
            held = _moved(op, lasso, offset, before & polygon_region(lasso))
            assert (now | ~held).all(), (op, trial)
            assert (after.pixels | (Sketch(ink=after.strokes).raster() > 0))[held].all(), (op, trial)


def test_a_mask_lasso_fills_its_region_and_an_unmask_lasso_clears_one():
    from app.session_io import stroke_from_json, stroke_json

    area = Stroke(Tool.MASK_AREA, _box(0.2, 0.2, 0.6, 0.6), 1 / SIZE)
    hole = Stroke(Tool.UNMASK_AREA, _box(0.3, 0.3, 0.4, 0.4), 1 / SIZE)
    assert area.tool.is_mask and area.tool.area and area.tool.adds and not hole.tool.adds
    sk = Sketch().add(area)
    m = sk.mask_raster()
    assert abs(int(m.sum()) - 102 * 102) <= 2 * 205 and m[100, 100] and not m[40, 40] and not sk.ink
    m2 = sk.add(hole).mask_raster()
    assert not m2[90, 90] and m2[140, 140] and abs(int(m.sum() - m2.sum()) - 26 * 26) <= 2 * 52
    assert stroke_from_json(stroke_json(hole)) == hole  # session files keep them


def test_pen_smoothing_takes_out_jitter_keeps_the_ends_and_zero_changes_nothing():
    from app.sketch import SMOOTHING_MAX, smooth_points

    rng = np.random.default_rng(0)
    x = np.linspace(0.2, 0.8, 200)
    pts = list(zip(x.tolist(), (0.5 + rng.normal(0, 0.004, 200)).tolist()))
    assert smooth_points(pts, 0) == tuple(pts)
    dev = [np.abs(np.asarray(smooth_points(pts, k))[:, 1] - 0.5).mean() for k in (0, 2, 5, SMOOTHING_MAX)]
    assert dev[0] > 1.8 * dev[1] and dev[1] > dev[2] > dev[3]  # stronger smooths more
    for k in (2, SMOOTHING_MAX, 50):
        out = smooth_points(pts, k)
        assert out[0] == pts[0] and out[-1] == pts[-1]
    # a corner of a deliberate shape survives light smoothing; a straight line stays straight
    line = [(0.1 + 0.6 * t, 0.3) for t in np.linspace(0, 1, 50)]
    assert np.allclose(np.asarray(smooth_points(line, 5))[:, 1], 0.3)
    ell = [(0.2, 0.2 + 0.4 * t) for t in np.linspace(0, 1, 40)] + [(0.2 + 0.4 * t, 0.6) for t in np.linspace(0, 1, 40)[1:]]
    corner = np.asarray(smooth_points(ell, 1))
    assert np.min(np.hypot(corner[:, 0] - 0.2, corner[:, 1] - 0.6)) < 2 / SIZE
    assert smooth_points([(0.5, 0.5), (0.5, 0.5), (0.5, 0.5)], 3) == ((0.5, 0.5),) * 3  # no length: as it is


def test_an_inverted_mask_is_the_complement_and_twice_is_the_mask():
    brush = Stroke(Tool.MASK, ((0.2, 0.3), (0.7, 0.4)), 0.08)
    hole = Stroke(Tool.UNMASK_AREA, _box(0.4, 0.25, 0.5, 0.5), 1 / SIZE)
    lasso = Stroke(Tool.MASK_AREA, _box(0.6, 0.6, 0.9, 0.9), 1 / SIZE)
    sk = Sketch().add(brush).add(hole).add(lasso)
    m = sk.mask_raster()
    inv = sk.mask_inverted()
    assert inv.ink == sk.ink and np.array_equal(inv.mask_raster(), ~m)  # edges too: no pixel on both sides
    assert np.array_equal(inv.mask_inverted().mask_raster(), m)
    assert Sketch().mask_inverted().mask_raster().all()


def test_drawing_extent_and_the_tip_for_a_small_or_off_centre_first_drawing():
    from app.sketch import DRAWING_EXTENT, drawing_extent, drawing_tip

    img = np.zeros((SIZE, SIZE), np.float32)
    assert drawing_extent(img) == (0.0, 0.0) and drawing_tip(img, "chair") == ""
    cv2.rectangle(img, (64, 32), (192, 224), 1.0, 2)  # 0.75 of the side tall, centred
    side, off = drawing_extent(img)
    assert side == pytest.approx(192 / 256, abs=0.02) and off == pytest.approx(0.0, abs=0.01)  # (line width)
    assert drawing_tip(img, "chair") == ""
    small = np.zeros_like(img)
    cv2.rectangle(small, (110, 110), (150, 150), 1.0, 2)  # 0.16 of the side
    assert "spans 16% of the canvas" in drawing_tip(small, "chair") and "54%" in drawing_tip(small, "chair")
    corner = np.zeros_like(img)
    cv2.rectangle(corner, (0, 0), (150, 150), 1.0, 2)  # large enough, but its middle is 0.2 off
    assert "far from the middle" in drawing_tip(corner, "airplane")
    # the limits are below what every training sketch reached (scripts/sketch_extent.py)
    assert all(0.4 <= lo <= 0.6 and 0.09 <= off <= 0.13 for lo, off in DRAWING_EXTENT.values())


def test_a_damaged_or_empty_image_file_says_so_not_use_png(tmp_path):
    """A .png cut short (a download that stopped) or an empty .jpg was refused with "use PNG or JPG": no help
    for a PNG or JPG file; the message says the file itself is damaged or empty."""
    from app.underlay import load_underlay_image

    img = np.full((120, 120), 255, np.uint8)
    img[30:90, 58:62] = 0
    good = _write(tmp_path / "whole.png", img)
    data = good.read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    (tmp_path / "empty.jpg").write_bytes(b"")
    (tmp_path / "notes.txt").write_text("not an image")
    for loader in (load_sketch_image, load_underlay_image):
        with pytest.raises(ValueError, match="not an image this app can read") as e:
            loader(tmp_path / "cut.png")
        assert "damaged" in str(e.value) and "PNG image" in str(e.value) and "use PNG" not in str(e.value)
        with pytest.raises(ValueError, match="empty") as e:
            loader(tmp_path / "empty.jpg")
        assert "use PNG" not in str(e.value)
        with pytest.raises(ValueError, match=r"use PNG or JPG"):  # another kind of file: which ones to use
            loader(tmp_path / "notes.txt")


def test_deleting_or_moving_off_every_pixel_of_the_base_leaves_no_base():
    """A selection that took all of a reference sketch (Ctrl+A, Delete) left an all-empty base of kind "image":
    a loaded drawing as far as the history knew, so the empty canvas was dirty."""
    base = np.zeros((SIZE, SIZE), np.float32)
    base[100:150, 100] = 1.0
    sk = Sketch(base=base, base_kind="reference")
    whole = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    for op, offset in (("delete", (0.0, 0.0)), ("move", (1.5, 0.0))):
        new, _ = sk.edit_selection(sk.select(whole), op, offset)
        assert new.base is None and new.base_kind == "" and not new.has_ink, op
        h = SketchHistory()
        h.replace_or_push(sk)
        h.push(new)
        assert not h.dirty, op
    part, _ = sk.edit_selection(sk.select(((0.0, 0.0), (1.0, 0.0), (1.0, 0.5), (0.0, 0.5))), "delete")
    assert part.base is not None and part.base_kind == "image" and part.has_ink  # what is left is the user's


def test_refresh_reference_replaces_the_engine_s_base_in_every_state_and_keeps_the_markers():
    old, new = np.zeros((SIZE, SIZE), np.float32), np.zeros((SIZE, SIZE), np.float32)
    old[50, 20:200], new[60, 20:200] = 1.0, 1.0
    h = SketchHistory()
    h.replace_or_push(Sketch(base=old, base_kind="reference"))
    h.push(h.current.add(_line()))
    h.push(h.current.add(_line(Tool.MASK, width=0.05)))
    assert h.dirty and not h.refresh_reference(old.copy())  # the same lines: nothing changes
    drawn = h.current
    assert h.refresh_reference(new)
    assert [np.array_equal(s.base, new) for s in h.states] == [True, True, True]
    assert h.current.ink == drawn.ink and h.current.mask == drawn.mask and h.dirty
    h.undo()
    h.undo()
    assert not h.dirty and h.current is h.clean  # the clean marker followed its state
    mine = SketchHistory()
    mine.push(Sketch(base=old, base_kind="image").add(_line()))
    assert not mine.refresh_reference(new) and mine.current.base is not None
    assert np.array_equal(mine.current.base, old)  # a loaded drawing is the user's: kept


def test_a_reference_sketch_that_comes_after_strokes_goes_under_every_state():
    """Strokes drawn on a new view before its reference sketch came (the engine busy with a Generate): the reference
    was pushed on top, so the first Ctrl+Z took the reference sketch away and left the strokes."""
    ref = np.zeros((SIZE, SIZE), np.float32)
    ref[40:200, 100] = 1.0
    h = SketchHistory()
    a = h.push(h.current.add(_line()))
    h.push(a.add(_line(a=(0.1, 0.9), b=(0.9, 0.9))))
    cur = h.current
    got = h.replace_or_push(cur.with_base(ref, "reference"))
    assert got is h.current and len(h.states) == 3 and h.current.ink == cur.ink
    assert all(s.base_kind == "reference" and np.array_equal(s.base, ref) for s in h.states)
    assert h.dirty
    h.undo()
    assert len(h.current.ink) == 1 and h.current.base is not None  # Ctrl+Z takes back a stroke
    h.undo()
    assert h.current is h.clean and not h.dirty and np.array_equal(h.current.base, ref)
    # a canvas that had a base (cleared since, say) gets a new one pushed, as before
    h2 = SketchHistory()
    h2.replace_or_push(Sketch(base=ref, base_kind="reference"))
    h2.push(h2.current.cleared().add(_line()))
    n = len(h2.states)
    h2.replace_or_push(h2.current.with_base(ref, "reference"))
    assert len(h2.states) == n + 1 and h2.states[n - 1].base is None
