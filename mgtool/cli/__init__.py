"""The ``mgtool`` command line.

Layout (no module imports the one that imports it):

* :mod:`mgtool.cli.common`: option types, the common options, the parameter
  set of a command, output-path checks, exit codes, the command registry;
* one module per command group, each importing only ``common``:
  :mod:`~mgtool.cli.simulate` (``simulate``), :mod:`~mgtool.cli.modal`
  (``modal``, ``spectrum``), :mod:`~mgtool.cli.tspdr` (``margins``,
  ``critical``), :mod:`~mgtool.cli.sweep`, :mod:`~mgtool.cli.periodic`,
  :mod:`~mgtool.cli.continue_` (``continue``), :mod:`~mgtool.cli.report`;
* :mod:`mgtool.cli.app`: imports the command modules, builds the parser and
  runs a command (:func:`main`, the console script).

The heavy libraries (CasADi, SciPy, matplotlib, xarray) are imported inside
the command functions, so ``mgtool --help`` stays fast.
"""
from .common import (BAD_INPUT, CLI_HINTS, EXIT_INTERRUPTED, OUTPUT_OPTIONS, Parser, _common, _setup,
                     check_output_path, int_at_least, nonnegative_float, parse_pair, positive_float, register,
                     solver_options, unit_interval)
from .app import build_parser, main

__all__ = ["BAD_INPUT", "CLI_HINTS", "EXIT_INTERRUPTED", "OUTPUT_OPTIONS", "Parser", "build_parser",
           "check_output_path", "int_at_least", "main", "nonnegative_float", "parse_pair", "positive_float",
           "register", "solver_options", "unit_interval"]
