"""``python -m experiments {run,plan,report} ...`` (see :mod:`experiments.runner`)."""

import sys

from .runner import main

sys.exit(main())
