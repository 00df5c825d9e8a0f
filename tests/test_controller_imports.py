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
