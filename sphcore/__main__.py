"""``python -m sphcore``: the command line of SPEC section 9 (see sphcore.cli)."""
from .cli import main

raise SystemExit(main())
