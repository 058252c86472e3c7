"""The models of the course, one module each.

* :mod:`bipedlab.models.three_link`: the pinned-stance three-link biped (report section 1): its simulation
  rules (impact event, fall rule, tolerances) as data and as the formulas both engines evaluate, and the
  numba kernels printed from its sympy derivation (:mod:`bipedlab.models.three_link_kernels`).
* :mod:`bipedlab.models.continuous`: the free-floating five-coordinate model with soft ground contact
  (report section 3.2, eq. 30-49), used by :mod:`bipedlab.nmpc`.
"""
