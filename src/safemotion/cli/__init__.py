"""`safemotion …` commands: thin over the library (argparse; heavy imports inside each command). One module
per command group, each with `register(sub)` and its `run(args)`; the shared options in `options`."""

from safemotion.cli.app import EXIT_CODES, build_parser, main
from safemotion.cli.library import default_library_path

__all__ = ["EXIT_CODES", "build_parser", "default_library_path", "main"]
