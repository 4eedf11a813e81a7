"""The `subt_score` command line: `main(argv=None)` (a console-script entry point), a module per subcommand, the shared options; imports every layer, the heavy ones only when a subcommand runs."""

from .main import build_parser, main, one_line  # noqa: F401
