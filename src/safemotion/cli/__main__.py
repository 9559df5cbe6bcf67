import sys

from safemotion.cli.app import main

sys.exit(main())
