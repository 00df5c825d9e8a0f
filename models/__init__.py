"""Robot descriptions. One MJCF description per robot serves MuJoCo (scene file) and pinocchio (bare file)."""
from __future__ import annotations

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parent
LOLA_ROBOT = MODELS_DIR / "lola.xml"
LOLA_SCENE = MODELS_DIR / "lola_scene.xml"


def model_hash(path: Path) -> str:
    """sha256 (first 16 hex digits) of a model file and the files it includes, for recordings."""
    import hashlib

    h = hashlib.sha256()
    for p in sorted(MODELS_DIR.glob("*.xml")) if path.parent == MODELS_DIR else [path]:
        h.update(p.name.encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:16]
