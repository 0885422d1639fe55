"""``python -m drop_env COMMAND ...``: see :mod:`drop_env.cli`."""
from .cli import main

raise SystemExit(main())
