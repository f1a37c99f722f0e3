"""Tests written for single-line mutants of the sweep's executor
(``mgtool.study.sweep.executor``) and of the strict JSON writer
(``mgtool.util.jsonio``) that passed the rest of the suite.

Each test checks one behaviour against something worked out independently
and names in its docstring the mutant it kills (``tools/mutation_check.py``)."""
