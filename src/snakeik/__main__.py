"""``python -m snakeik`` is the ``snakeik`` command."""

from snakeik.cli import main

raise SystemExit(main())
