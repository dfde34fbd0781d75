import pytest

from hri_demo.tasks.loader import load_tasks

TASKS = load_tasks()


@pytest.fixture(scope="session")
def tasks():
    return TASKS
