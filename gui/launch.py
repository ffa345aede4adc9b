"""The ``camplan`` command: the core's command line, with the window for ``camplan gui``.

No Qt import happens here, so that the command-line tools start fast and work on a
machine without a display; Qt is loaded only when the window is asked for.
"""

from __future__ import annotations

import sys


def run_window(args) -> int:
    from camplan.gui.app import run

    return run(args)


def main(argv=None) -> int:
    from camplan.core.cli import main as cli_main

    return cli_main(argv, gui=run_window)


if __name__ == "__main__":
    sys.exit(main())
