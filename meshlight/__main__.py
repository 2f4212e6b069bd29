"""``python -m meshlight``: the same command line as the ``meshlight`` script."""

from meshlight_cli.main import main

raise SystemExit(main())
