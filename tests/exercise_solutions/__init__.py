"""Reference solutions of the notebooks' exercises (:mod:`bipedlab.course.exercises`), written as a student would,
from the model's definitions (not by calling the function the check compares with), and for each exercise
at least one typical wrong answer. ``tests/test_exercises.py`` runs every check on both."""
