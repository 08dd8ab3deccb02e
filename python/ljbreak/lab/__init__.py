"""The virtual laboratory: what the speed benchmarks (bench/) and the physics studies
(studies/) build on, shipped with the package.

:mod:`ljbreak.lab.common`
    Paths, LAMMPS instances and ``lmp`` processes, :func:`~ljbreak.lab.common.run_deck`
    (the one way a script runs the soil-layer deck), log timings, a script's check.
:mod:`ljbreak.lab.packing`
    The deck's stage-1 packings, bonded and stretched: the tension test.
:mod:`ljbreak.lab.specimen`
    The virtual laboratory's specimens at any D and a: tension, UCS, biaxial (studies/lab.py).
:mod:`ljbreak.lab.lattice`
    The ideal triangular lattice's theory (its ideal strength).
:mod:`ljbreak.lab.beam`
    The layer as a beam: lattice and packing beams relaxed under their own weight.
:mod:`ljbreak.lab.pairbench`
    The pair benchmark's decks and their timed runs.
:mod:`ljbreak.lab.scaling`
    Parallel runs of a deck and the communication model fitted to them.
"""
