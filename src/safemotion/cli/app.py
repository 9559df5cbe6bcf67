"""The `safemotion` command: the parser assembled from each command group's `register`, and `main`, which
turns every failure into one line and an exit code."""

from __future__ import annotations

import argparse
import os
import sys

from safemotion.cli import demo, gait, kick, library, model, plan, report, serve, simulate, verify, walk
from safemotion.errors import SafeMotionError
from safemotion.output import final

EXIT_CODES = """exit codes (every command):
  0    certified / planned / stayed up / done
  1    a violation proven / not certified / fell
  2    usage: a bad command line (argparse)
  3    bad input, an infeasible task, or a write failure (one `error:` line; nothing written)
  4    undecided: no violation proven, not every bound settled (verify, kick replan)
  70   internal error (a bug: please report it; SAFEMOTION_DEBUG=1 shows the traceback)
  130  interrupted (Ctrl-C; nothing written, a build resumes where it stopped)
outputs: -o DIR is written all at once when the command succeeds; files of the same name in DIR are
replaced, others kept."""
INTERNAL_ERROR = 70  # exit code of an unexpected exception (a bug); EX_SOFTWARE of sysexits.h
GROUPS = (
    model,
    verify,
    plan,
    kick,
    simulate,
    library,
    walk,
    gait,
    report,
    demo,
    serve,
)  # in the order `--help` lists them


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="safemotion",
        description="Humanoid motions proven safe at every instant.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for group in GROUPS:
        group.register(sub)
    return parser


def warnings_in_one_line() -> None:
    """safemotion's own warnings (a cache entry rebuilt, …) as one `warning:` line on stderr."""
    import warnings

    from safemotion.errors import CacheWarning

    default = warnings.showwarning
    if getattr(default, "one_line", False):
        return

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, CacheWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)

    show.one_line = True
    warnings.showwarning = show


def main(argv: list[str] | None = None) -> int:
    """Run a command: exit 0/1 (its verdict), 2 usage, 3 bad input or another SafeMotionError, 4 undecided,
    70 a bug (an unexpected exception: one line, the traceback with SAFEMOTION_DEBUG=1), 130 interrupted."""
    args = build_parser().parse_args(argv)
    warnings_in_one_line()
    try:
        return args.func(args)
    except SafeMotionError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 3
    except KeyboardInterrupt:
        print("error: interrupted (nothing written)", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of stdout went away (e.g. `| head`): nothing to tell it
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:  # a file that could not be read or written (disk full, permissions, …)
        where = f"{final(exc.filename)}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc} (nothing written)", file=sys.stderr)
        return 3
    except Exception as exc:  # noqa: BLE001 — the last resort: a bug, told in one line
        if os.environ.get("SAFEMOTION_DEBUG") == "1":
            import traceback

            traceback.print_exc()
        text = " ".join(str(exc).split())
        print(
            f"error: internal error (a bug — please report it): {type(exc).__name__}: {text}", file=sys.stderr
        )
        return INTERNAL_ERROR
