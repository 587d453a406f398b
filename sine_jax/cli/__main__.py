"""``python -m sine_jax.cli``: the ``sine-jax`` command line."""

import sys

from . import main

sys.exit(main())
