"""Entry point of the packaged app (PyInstaller): the `camplan` command, window and CLI."""

import sys

from camplan.gui.launch import main

if __name__ == "__main__":
    sys.exit(main())
