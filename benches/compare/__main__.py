"""``python -m benches.compare [--quick] [--json PATH]``."""

import sys

from .harness import main

sys.exit(main())
