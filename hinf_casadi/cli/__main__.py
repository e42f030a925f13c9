"""Run the command-line interface as ``python -m hinf_casadi.cli``."""

from . import main

raise SystemExit(main())
