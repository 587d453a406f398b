"""``python -m sine_jax``: the ``sine-jax`` command line (:func:`sine_jax.cli.main`)."""

import sys

from .cli import main

sys.exit(main())
