"""``python -m dualkin``: the dualkin command.

Importing the package already installed the interrupt handlers (see
:mod:`dualkin._interrupt`), before numpy was imported.
"""

from .cli import main

raise SystemExit(main())
