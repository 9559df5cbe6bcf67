"""`python -m safemotion …`: the command line."""

import sys

from safemotion.cli.app import main

sys.exit(main())
