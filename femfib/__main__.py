"""``python -m femfib``: the command line (:mod:`femfib.cli`)."""

import sys

from femfib.cli import main

sys.exit(main())
