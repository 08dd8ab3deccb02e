"""Fixtures and hooks only; the helpers are in ``ljbreak_testlib`` (tests import that).

The suite runs once per LAMMPS build, inside ``scripts/with-lammps FLAVOR``,
which puts that build's ``lmp``, ``mpirun`` and Python module first. Markers
(registered in pyproject.toml, ``--strict-markers``) choose the builds a test
runs on: ``flavor(NAME, ...)`` and ``python_only``.
"""

import pytest

from ljbreak_testlib import FLAVOR, new_lammps


def pytest_collection_modifyitems(config, items):
    """Skip, with the reason, what the running build does not run.

    ``flavor(NAME, ...)``: only on those builds. ``python_only``: needs no LAMMPS, so
    it runs once, on the current build.
    """
    for item in items:
        flavors = item.get_closest_marker("flavor")
        if flavors and FLAVOR not in flavors.args:
            why = flavors.kwargs.get("reason")
            item.add_marker(pytest.mark.skip(
                reason=f"needs the {' or '.join(flavors.args)} build ({why}), this is {FLAVOR}"
                if why else f"needs the {' or '.join(flavors.args)} build, this is {FLAVOR}"))
        elif item.get_closest_marker("python_only") and FLAVOR != "current":
            item.add_marker(pytest.mark.skip(
                reason="pure Python, no LAMMPS: runs once, on the current build"))


@pytest.fixture
def make_lmp():
    """Factory of LAMMPS instances (:func:`ljbreak_testlib.new_lammps`), closed at teardown."""
    made = []

    def factory(*cmdargs):
        lmp = new_lammps(*cmdargs)
        made.append(lmp)
        return lmp

    yield factory
    for lmp in made:
        lmp.close()


@pytest.fixture(scope="session")
def tiny_weak_run(tmp_path_factory):
    """One finished run folder of the tiny weak-preset problem, for the tests that only read it."""
    from ljbreak_sweeplib import tiny_run
    return tiny_run(tmp_path_factory.mktemp("tiny") / "weak", preset="weak")
