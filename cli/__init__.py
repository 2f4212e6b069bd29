"""The meshlight command line (installed as ``meshlight_cli``): one module per subcommand.

Each subcommand module defines ``COMMAND`` (its name), ``HELP`` (one line),
``add_arguments(parser)`` and ``run(args) -> int``, and imports heavy packages only inside
``run`` so that ``meshlight --help`` starts fast.
"""
