"""GA-Sketching desktop (PySide6 + pyvistaqt). Qt only: no tensor math, no torch imports; the
engine is reached through ``model.session.Session`` only, from one worker thread.

Modules:
    cli          ``ga-sketching [app]`` entry point (``app`` -> ``main_window.run``)
    main_window  the window: wires canvas, viewer, controls and engine; holds the app state
    window_*     the window's parts, one concern each (mixins of ``MainWindow``): ui (actions, menus,
                 widgets), engine, canvas, view, shape, inputs, export, files, weights, study, feedback
    canvas       sketch canvas widget (drawing, view drag, wheel, backdrop, cue points, hints)
    sketch       Qt-free drawing model: strokes, sketch states, histories, drafts, rasterizing,
                 loading sketch images
    viewer       pyvistaqt viewer of the current mesh, camera set from a canvas view
    engine       the worker thread, generation numbers, stale-reply dropping, sync mode
    sessions     making a Session from command-line options (bundled / --weights / random)
    shadows      ShadowDraw backdrops from assets/shadows
    screenshot   a scripted session saved as a PNG (README screenshot)
"""
