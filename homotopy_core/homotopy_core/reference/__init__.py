"""Readable numpy references of the compiled approach solver, used by the tests and the benchmarks only.

:mod:`.discretisation`: the residual f(z) and the sparse Jacobian of the discretised necessary
conditions, drawn in its docstring, and :class:`~.discretisation.StructuredSolver`, the compiled
linear solve behind a numpy interface, which the tests check against a sparse LU.
"""
