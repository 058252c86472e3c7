"""The course around the model: exercises, the teaching integrators of notebook 04, notebook tooling."""
