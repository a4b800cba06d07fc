"""`python -m rclang` does what the `rclang` command does."""

import sys

from .cli.main import main

sys.exit(main())
