"""``python -m ltsmc.cli``: the ``ltsmc`` command."""

from . import main

raise SystemExit(main())
