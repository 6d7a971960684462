"""`python -m phri`: the `phri` command line."""

import sys

from phri.cli import main

sys.exit(main())
