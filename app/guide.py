"""Help > Quick guide: the modeling loop in nine steps, for someone who has never used the app
(shown once at the first start; the shortcuts are the window's own, Ctrl+/ lists them all)."""

from __future__ import annotations

import html


def guide_html(category: str) -> str:
    """The guide for ``category`` (rich text)."""
    c = html.escape(category)
    steps = [
        ("Draw", f"Draw a {c} as seen from the canvas's view; the grey shadow of many {c}s at that view helps. "
                 "Pen (P) for curves, Line (L) for straight edges, Bar (B) for thin parts such as legs and struts "
                 "(the model reads a thin part by its two outlines), Eraser (E). Ctrl + wheel zooms the canvas. "
                 "To trace a photo, File > Load reference photo (Ctrl+Alt+O) puts it under your strokes."),
        ("Generate", "Press Generate (G): the 3D shape appears on the right."),
        ("Another view", "Rotate the canvas (right-drag, the arrow keys or the sliders): the current shape's "
                         "reference sketch appears. Change it where the shape is wrong and Generate again: the "
                         "shape is refined from every view so far."),
        ("Edit a part", "Mask (M): paint over the part to change (hold Ctrl to draw a lasso around it), sketch it "
                        "anew inside, Generate: only that region changes. Shift+M shows the region in 3D first. "
                        "To edit a mesh you already have, File > Open mesh (Ctrl+Alt+M) makes it the shape "
                        "(File > Up axis of opened files: Z up for STL and CAD files)."),
        ("Fix the drawing", "Select (V): draw a lasso around strokes, then drag them; Delete removes, Ctrl+D "
                            "copies (draw one leg, copy it for the others), H mirrors, the wheel over it scales."),
        ("Size", "The mouse wheel over the canvas scales the whole shape."),
        ("Symmetry", "Mirror (Y, on at the start) keeps the shape symmetric left to right."),
        ("Undo", "Ctrl+Z undoes a stroke, Ctrl+Alt+Z a shape step; Ctrl+Shift+Z and Ctrl+Alt+Shift+Z redo."),
        ("Keep it", "Save session (Ctrl+S) to continue later; Export (Ctrl+E) writes OBJ, PLY, STL or GLB "
                    "(File > Export options: finer surface, smoothing, real height, Z up)."),
    ]
    rows = "".join(f"<li><b>{html.escape(t)}.</b> {html.escape(d)}</li>" for t, d in steps)
    return (f"<h3>Modeling a {c} by sketching</h3><ol>{rows}</ol>"
            "<p>Ctrl+/ lists every shortcut; Help &gt; Quick guide shows this again.</p>")
