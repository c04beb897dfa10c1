"""The lab sequence's machinery: exercise notebooks generated from notebooks/, and grading.

* :mod:`labkit.notebooks.exercises` -- ``labkit exercises``: each notebook of ``notebooks/`` with
  a ``### BEGIN SOLUTION`` ... ``### END SOLUTION`` block becomes an exercise notebook in
  ``exercises/``, the block replaced by a stub that raises :class:`NotImplementedError`;
* :mod:`labkit.notebooks.grade` -- ``labkit grade``: run a student's notebook in a fresh kernel
  with time and memory limits, then call its functions on the checks' cases and score the
  answers with the kit's checks in the grader's own process (:mod:`labkit.checks`);
* :mod:`labkit.notebooks.gradebook` -- ``labkit grade CLASS_DIR``: a class's submissions in a
  process pool, into a resumable gradebook (CSV and JSON).

Names load on first use: nbformat takes seconds to import, and ``labkit grade`` refuses an
unreadable notebook without it.

>>> import labkit.notebooks as nbs
>>> callable(nbs.generate), callable(nbs.grade_notebook)
(True, True)
"""

import importlib

_EXPORTS = {
    "SOLUTION_BEGIN": "exercises",
    "SOLUTION_END": "exercises",
    "STUB": "exercises",
    "strip_solutions": "exercises",
    "exercise_notebook": "exercises",
    "generate": "exercises",
    "GradeReport": "grade",
    "exercises_in": "grade",
    "grade_notebook": "grade",
    "kit_notebooks": "grade",
    "read_notebook": "grade",
    "find_submissions": "gradebook",
    "grade_submissions": "gradebook",
    "write_gradebook": "gradebook",
}
__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"labkit.notebooks.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'labkit.notebooks' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_EXPORTS))
