import sys

from safemotion.cli.main import main

sys.exit(main())
