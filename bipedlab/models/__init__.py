"""Models of the biped beyond the stance-pinned hybrid model of :mod:`bipedlab.dynamics`.

* :mod:`bipedlab.models.continuous`: the free-floating five-coordinate model with soft ground contact
  (report section 3.2, eq. 30-49).
"""
