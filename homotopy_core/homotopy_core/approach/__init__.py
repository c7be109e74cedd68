"""What runs on board: the approach problem, the paper's homotopy on it, and the planning around it.

Seiya Ueno, "Numerical Methods for Trajectory Optimization of Aircraft", sections 3-4: the
necessary conditions of the approach problem discretised into f(z) = 0 and solved by fixed-step
RK4 along the homotopy, then Newton. The modules, in the order a plan uses them:

- :mod:`.problem`, :mod:`.limits`, :mod:`.layout`: the nondimensional problem, its bank and
  roll-rate limits, the layout of the unknowns z;
- :mod:`.options`, :mod:`.homotopy`: the method's options and one bounded-cost solve;
- :mod:`.costate`: the costate estimate of the paper's Eq. 17;
- :mod:`.dubins`, :mod:`.geometric`, :mod:`.verify`, :mod:`.planning`: the bound D, the
  geometric flyable path, the independent check and the planning pipeline;
- ``_kernels``, ``_linear``, ``_band``, ``_limits``, ``_geometric_scan``: the compiled path
  (numba), private to this package.

The readable numpy references the tests check these against are in :mod:`homotopy_core.reference`.
"""
