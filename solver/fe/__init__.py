"""Finite element models from Nastran bulk data: assembly, modes and reduced models.

- :mod:`solver.fe.assemble` — BDF (pyNastran) -> sparse K, M, B with constraints eliminated.
- :mod:`solver.fe.elements` — element matrices.
- :mod:`solver.fe.constraints` — RBE2/RBE3/SPC elimination, u = T u_independent.
- :mod:`solver.fe.eigen` — shift-invert Lanczos real modes up to a cut-off.
- :mod:`solver.fe.reduce` — modes -> reduced :class:`solver.models.LinearModel` -> table.
- :mod:`solver.fe.op2_import` — Nastran SOL 103 OP2 eigenvectors -> reduced model -> table.
"""
