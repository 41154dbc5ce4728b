import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
FORBIDDEN = re.compile(r"^\s*(from|import)\s+(PySide6|PyQt\d?|qtpy|pyvistaqt|app)\b", re.M)


def test_model_sources_do_not_import_qt_or_app():
    bad = [str(p.relative_to(ROOT)) for p in (ROOT / "model").rglob("*.py") if FORBIDDEN.search(p.read_text())]
    assert not bad, f"model/ must stay headless: {bad}"


def test_importing_every_model_module_loads_no_qt():
    code = (
        "import importlib, pkgutil, sys, model\n"
        "for m in pkgutil.walk_packages(model.__path__, 'model.'):\n"
        "    importlib.import_module(m.name)\n"
        "bad = [k for k in sys.modules if k.split('.')[0] in ('PySide6', 'pyvistaqt', 'app')]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_app_has_no_tensor_math():
    bad = [str(p.relative_to(ROOT)) for p in (ROOT / "app").rglob("*.py")
           if re.search(r"^\s*(import|from)\s+torch\b", p.read_text(), re.M)]
    assert not bad, f"app/ talks to the engine only through the session API: {bad}"
