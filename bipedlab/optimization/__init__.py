"""Gait optimisation: one driver (:mod:`.driver`) over the objectives of the PD controller (eq. 14,
:mod:`.pd_objective`) and of the VMC controller (eq. 29, :mod:`.vmc_objective`), which share their corner
cases (:mod:`.scoring`); the Table 1 study of slow gaits (:mod:`.table1`)."""
