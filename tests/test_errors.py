"""Every error the kit raises on bad input is a typed ValueError."""

import inspect

import labkit.errors as errors


def test_all_errors_are_value_errors_and_exported():
    classes = [
        c for _, c in inspect.getmembers(errors, inspect.isclass) if c.__module__ == errors.__name__
    ]
    assert len(classes) >= 10
    for c in classes:
        assert issubclass(c, errors.LabkitError) and issubclass(c, ValueError), c
        assert c.__name__ in errors.__all__, f"{c.__name__} missing from labkit.errors.__all__"
        assert c.__doc__, f"{c.__name__} needs a docstring saying when it is raised"
