"""The input-deck side of loading ``lj/break``."""

#: The one line that registers ``lj/break`` in an input deck, on every
#: supported LAMMPS. Debian's LAMMPS 2021 has no PLUGIN package: there the
#: line calls :func:`ljbreak.load` through LAMMPS's ``python`` command
#: (``ljbreak`` must be on ``PYTHONPATH``). Later builds have PLUGIN but lack
#: the ``python`` command (the PyPI wheel): they auto-load the plugin from
#: ``LAMMPS_PLUGIN_PATH``, so the line does nothing there. (``is_available()``
#: cannot test for the style instead: it stops with an error for a style that
#: is not there.) ``scripts/with-lammps`` sets both variables.
LOAD_LINE = (
    'if "$(version) < 20220000" then '
    '"python ljbreak_load input 1 SELF format p here '
    "'from ljbreak import load as ljbreak_load'\" "
    '"python ljbreak_load invoke"'
)
