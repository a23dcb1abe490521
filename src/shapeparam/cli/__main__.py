"""``python -m shapeparam.cli``."""

import sys

from . import main

sys.exit(main())
