"""The control core imports neither mujoco, viser nor rerun (nor scipy: numpy and pinocchio only, STYLE.md): it
could run on the real robot."""
import ast
from pathlib import Path

FORBIDDEN = {"mujoco", "viser", "rerun", "app", "scipy"}


def test_controllers_import_no_sim_gui_or_logging():
    root = Path(__file__).resolve().parents[1] / "controllers"
    offenders = []
    for f in sorted(root.glob("*.py")):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            names = []
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.module:
                names = [node.module]
            offenders += [(f.name, n) for n in names if n.split(".")[0] in FORBIDDEN]
    assert not offenders, offenders
    assert len(list(root.glob("*.py"))) > 5


def test_building_the_lola_controller_loads_none_of_them_either():
    """At run time too: the registry lists models/contact.py's parameter (a lazy import inside lola_param_decls),
    which must not pull mujoco in. A fresh interpreter, so modules other tests loaded do not hide an import."""
    import subprocess
    import sys

    code = ("import sys; import controllers.lola as l; l.lola_param_decls(); "
            f"print(sorted(m for m in {sorted(FORBIDDEN)!r} if m in sys.modules))")
    root = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr
