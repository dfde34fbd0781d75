import pytest

from hri_demo.policies.requests import sentences
from hri_demo.scoring.splits import LIBRARY_DIR
from hri_demo.tasks.loader import load_tasks
from hri_demo.vocab.paths import ROOT, TASKS_DIR

TASKS = load_tasks()


@pytest.fixture(scope="session")
def tasks():
    return TASKS


@pytest.fixture(scope="session")
def clean_sentences() -> set[str]:
    """Every sentence the shipped tasks, the library and the examples say (any split)."""
    said = set()
    for folder in (TASKS_DIR, LIBRARY_DIR, ROOT / "examples" / "tasks"):
        for task in load_tasks(folder).values():
            for step in task.steps:
                for u in (*step.utterances, *step.test_utterances, *step.val_utterances):
                    said.update(sentences(u))
    assert len(said) > 500
    return said
