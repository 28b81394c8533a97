"""INSTRUCTOR-ONLY-HIDDEN-TESTS: the hidden exercise tests (never shipped to students).

Each ``test_exNN_*_hidden.py`` holds graded ``CASES`` (other random inputs, edge cases, bad
inputs; the grader runs them on every submission) and, for the instructor's CI only,
hypothesis property tests of the reference solutions.
"""
