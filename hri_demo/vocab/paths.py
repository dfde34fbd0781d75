"""Where the project's data folders are: the repository root and the folders beside the package."""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]  # hri_demo/vocab/paths.py -> the repository
URDF_DIR = ROOT / "robots" / "urdf"
OBJECT_URDF_DIR = URDF_DIR / "objects"
TASKS_DIR = ROOT / "tasks"
POLICIES_DIR = ROOT / "policies"
RUNS_DIR = ROOT / "runs"
