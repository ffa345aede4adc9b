"""``python -m camplan.core.cli``: the command line without the window."""

import sys

from camplan.core.cli import main

sys.exit(main())
