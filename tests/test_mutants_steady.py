"""Tests written for single-line mutants of the steady state
(``mgtool.solve.steady``) and its phase-by-phase integration
(``mgtool.solve.phaseflow``) that passed the rest of the suite.

Each test checks one behaviour against something worked out independently
and names in its docstring the mutant it kills (``tools/mutation_check.py``)."""
