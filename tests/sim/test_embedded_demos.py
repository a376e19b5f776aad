"""The embedded demos in static/ are exactly what the one generator (``python -m app.teaching.tasks``) records."""

from __future__ import annotations

import pytest

from app.teaching.storage import bundle_to_bytes
from app.teaching.tasks import TASKS, record_task_demos


@pytest.mark.parametrize("task", sorted(TASKS))
def test_embedded_demos_are_the_generators_output(task):
    recorded = bundle_to_bytes(record_task_demos(task))
    assert recorded == TASKS[task].demos_path.read_bytes(), (
        f"run python -m app.teaching.tasks {task} and commit the file"
    )


def test_unknown_task_is_refused_with_the_known_ones():
    with pytest.raises(ValueError, match="available: stack, drill"):
        record_task_demos("paint")
