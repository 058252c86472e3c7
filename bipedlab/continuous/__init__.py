"""The continuous 5-DOF model of notebook 07: the free robot with soft ground contact (report section 3)."""
