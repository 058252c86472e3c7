"""Gait optimisation: objectives for the PD and VMC controllers and the driver that minimises them."""
