"""Where the project's data folders are: the repository root and the folders beside the package."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # hri_demo/vocab/paths.py -> the repository
URDF_DIR = ROOT / "robots" / "urdf"
OBJECT_URDF_DIR = URDF_DIR / "objects"
TASKS_DIR = ROOT / "tasks"
POLICIES_DIR = ROOT / "policies"
RUNS_DIR = ROOT / "runs"


def shown(path: Path) -> str:
    """``path`` relative to the repository when inside it, else as given (for tables and
    messages that should read the same on every checkout)."""
    try:
        return str(Path(path).resolve().relative_to(ROOT))
    except ValueError:
        return str(path)
