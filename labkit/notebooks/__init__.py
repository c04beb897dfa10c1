"""The lab sequence's machinery: exercise notebooks generated from notebooks/, and grading.

* :mod:`labkit.notebooks.exercises` -- ``labkit exercises``: each notebook of ``notebooks/`` with
  a ``### BEGIN SOLUTION`` ... ``### END SOLUTION`` block becomes an exercise notebook in
  ``exercises/``, the block replaced by a stub that raises :class:`NotImplementedError`;
* :mod:`labkit.notebooks.grade` -- ``labkit grade``: run a student's notebook in a fresh kernel,
  in a separate process with a time limit, and score its checks (:mod:`labkit.checks`).
"""

from labkit.notebooks.exercises import (
    SOLUTION_BEGIN,
    SOLUTION_END,
    STUB,
    exercise_notebook,
    generate,
    strip_solutions,
)
from labkit.notebooks.grade import GradeReport, exercises_in, grade_notebook

__all__ = [
    "SOLUTION_BEGIN",
    "SOLUTION_END",
    "STUB",
    "strip_solutions",
    "exercise_notebook",
    "generate",
    "GradeReport",
    "exercises_in",
    "grade_notebook",
]
