"""The main window's engine plumbing: loading the session in the worker, calls with callbacks,
dispatching the engine's replies (``_reply_<kind>``, stale ones included), and the load's reply.
"""

from __future__ import annotations

import logging
import uuid

from PySide6 import QtCore

from model.recording import describe_weights, weights_identity

from .engine import Reply

log = logging.getLogger("app.main_window")  # the window's log: one name for all its parts

def _article(word: str) -> str:
    return ("an " if word[:1] in "aeiou" else "a ") + word


def _about_rows(session, category: str, identity: dict | None, trained_on: str | None = None) -> list[tuple[str, str]]:
    """(label, text) rows naming what ``session`` runs on (``Session.about``), for Help > About and
    the status bar's engine label; a session without ``about`` gets its category and weights."""
    about = getattr(session, "about", None)
    rows = about(identity) if callable(about) else [("category", category), ("weights", describe_weights(identity))]
    # weights trained on another category (File > Use weights' bundle is used for every category): said, as the
    # command line's notice says it (``Session.about`` leaves the description's category out)
    description = getattr(session, "description", None)
    trained = trained_on or (description.get("category") if isinstance(description, dict) else None)
    if isinstance(trained, str) and trained and trained != category:
        rows.append((TRAINED_ON, f"{trained} shapes, not {category} shapes: expect a poor {category}"))
    return rows


TRAINED_ON = "trained on"
"""The About row of weights trained on another category than the session's (``_about_rows``)."""


class EngineMixin:
    """Talking to the engine (``app.engine``): requests, replies, readiness."""

    def _load_session(self, category: str, fresh: bool = False) -> None:
        """Load ``category``'s session in the worker (``fresh``: with a new recording)."""
        self.engine_state = "loading"
        self.engine_error = ""
        self.engine_about = []
        factory, wrec, ident = self.factory, self._wrec, self._identity_fn
        mirror = self._start_mirror(category)
        # a bundle given for every category: its description's category (the session's says "given model")
        trained = self._bundle_trained_on if self.options.weights and ident == self._options_identity else None

        def load(holder, cat=category):
            holder.session = None
            holder.session = factory(cat)
            holder.session.mirror = mirror
            holder.category = cat
            idn = ident(cat)
            wrec.on_load(holder.session, cat, idn, fresh=fresh)
            return _about_rows(holder.session, cat, idn, trained() if trained is not None else None)

        self.engine.submit("load", load, channel="load")
        self._refresh_all()

    def _options_identity(self, category: str) -> dict:
        """Identity of the weights ``options`` give ``category`` (runs in the worker: hashing, after the
        factory has loaded them). A bundle given for every category (File > Use weights, ``--weights``) is
        read once per ``options`` (``make_factory`` keeps its network): its identity is the file's as it was
        then, kept until ``_use_options`` makes a factory that reads it again, so that a file moved away or
        replaced since neither stops the loaded network at the next category switch nor is recorded as the
        weights of steps it did not make."""
        o = self.options
        if o.random_weights:
            return weights_identity(kind="random")
        if o.weights:
            kept = getattr(self, "_bundle_identity", None)
            if kept is None or kept[0] != o.weights:
                kept = self._bundle_identity = (o.weights, weights_identity(o.weights))
            return dict(kept[1])
        from model.weights import weights_path

        p = weights_path(category)
        return weights_identity(p) if p.exists() else weights_identity(kind="unknown")

    def _bundle_trained_on(self) -> str | None:
        """The category the description of ``options.weights`` names (runs in the worker: read once per bundle,
        with its identity, until ``_use_options`` reads it anew), None where it names none or cannot be read."""
        from model.weights import WeightsError, load_bundle

        o = self.options
        kept = getattr(self, "_bundle_trained", None)
        if kept is None or kept[0] != o.weights:
            try:
                cat = (load_bundle(o.weights).get("description") or {}).get("category")
            except WeightsError:
                cat = None
            kept = self._bundle_trained = (o.weights, cat if isinstance(cat, str) else None)
        return kept[1]

    def _call(self, fn, callback, kind: str = "call") -> int:
        """Run ``fn(holder)`` in the worker; ``callback(value, error)`` on the GUI thread, also when
        the reply has gone stale (the work was done)."""
        token = uuid.uuid4().hex
        self._calls[token] = callback
        return self.engine.submit(kind, fn, channel=f"call:{token}")

    def _reply_call(self, r: Reply) -> None:
        cb = self._calls.pop(r.channel.split(":", 1)[1], None)
        if cb is not None:
            cb(r.value, r.error)

    def _on_reply(self, r: Reply) -> None:
        handler = getattr(self, f"_reply_{r.kind}", None)
        if handler is None:  # pragma: no cover - a programming error
            log.error("no handler for reply %s", r.kind)
            return
        handler(r)
        self._refresh_all()

    def _on_dropped(self, r: Reply) -> None:
        if r.kind == "open_mesh" and getattr(self, "_mesh_progress", None) is not None:
            self._mesh_progress.close()  # a stale reply (a new session meanwhile): the dialog goes too
            self._mesh_progress = None
        if r.kind == "open":  # a New or a category switch while it replayed: no open is pending any more
            self._pending_open = None
        if r.kind == "reference":
            self._pump_reference()
        elif r.channel.startswith("call:"):
            self._reply_call(r)
        self._refresh_all()

    def _on_busy(self, busy: bool) -> None:
        self.progress.setVisible(busy)
        self._refresh_actions()

    @property
    def ready(self) -> bool:
        return self.engine_state == "ready"

    @property
    def has_shape(self) -> bool:
        return self.shape is not None and self.shape.n_views > 0

    def _reply_load(self, r: Reply) -> None:
        self.engine_about = [] if r.error else list(r.value)
        if r.error:
            self.engine_state = "unavailable"
            self.engine_error = r.error
            self.engine_error_kind = r.exc_type  # what the unavailable text suggests (``_unavailable_text``)
            if "CUDA" in r.error:
                self.engine_error += " (choose another device in Edit > Preferences: the engine then starts at once)"
            self.notify(self._unavailable_text(), timeout=0, toast=False)  # the way out too (was the reason only)
            log.warning("engine unavailable: %s", r.error)
        else:
            self.engine_state = "ready"
            log.info("engine ready: %s", self.category)
            # File > Use weights' bundle of an earlier run is no longer there: said once, where the bundled weights
            # took its place (not where the command line chose others: --random-weights is not the bundled weights)
            o = self.options
            gone = None if o.weights or o.random_weights else self.prefs.missing_weights()
            if gone == getattr(self, "_gone_said", None):
                gone = None
            if gone:
                self._gone_said = gone
                self.notify(f"The weights chosen with File > Use weights ({gone}) are gone: the bundled weights are "
                            "in use.", toast=True)
            else:
                other = dict(self.engine_about).get(TRAINED_ON)
                self.notify(f"Ready: draw {_article(self.category)} and press Generate (G)."
                            + (f" These weights were trained on {other}." if other else ""), toast=False)
            self._autosave()
            if not self._restore_offered:
                self._restore_offered = True
                QtCore.QTimer.singleShot(0, self, self._offer_restore)
