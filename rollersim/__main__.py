"""``python -m rollersim``: the command line of `rollersim.cli`."""

from rollersim.cli import main

raise SystemExit(main())
