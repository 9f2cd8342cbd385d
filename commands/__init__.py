"""The ``multirobot`` command line: :mod:`commands.cli` (the parser, ``check``, the checked
option types), :mod:`commands.subcommands` (``view``, ``covering``, ``placement``) and
:mod:`commands.trajectory`; ``reproduce`` and ``sweep`` register their own subcommands."""
