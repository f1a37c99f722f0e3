"""Tests written for single-line mutants of the train period
(``mgtool.solve.train``, ``mgtool.model.train_period``) and of the window
account of the critical values (``mgtool.study.window_account``) that passed
the rest of the suite.

Each test checks one behaviour against something worked out independently
and names in its docstring the mutant it kills (``tools/mutation_check.py``)."""
