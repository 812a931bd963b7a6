"""docs/cli.md, the reference of the ``mmpc`` command, generated from its argument parser.

``python -m mmpc.app.cli_doc`` rewrites docs/cli.md (run from the repository); tests/test_docs_site.py
checks that it is current.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from mmpc.app.cli import build_parser
from mmpc.atomic import write_atomically

HEADER = """# The mmpc command

Generated from the argument parser (`python -m mmpc.app.cli_doc`). Every error is one line on stderr,
`mmpc: error: ...`, and exit code 2 ([the errors catalogue](errors.md)); the spec keys are in
[Spec keys](specs.md). When the native kernel is not used, one line on stderr says why (`--quiet` silences
it); `mmpc doctor` prints the versions, the kernel's status and the optional extras found.
"""


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def cli_markdown() -> str:
    """The page: the global usage, then each subcommand's help as ``mmpc NAME --help`` prints it."""
    width, os.environ["COLUMNS"] = os.environ.get("COLUMNS"), "100"  # argparse wraps to the terminal's width
    try:
        return _markdown(build_parser())
    finally:
        if width is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = width


def _markdown(parser: argparse.ArgumentParser) -> str:
    helps = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
    out = [HEADER, "```text", parser.format_help().rstrip(), "```", ""]
    for name, sub in _subparsers(parser).items():
        out += [f"## mmpc {name}", "", helps.get(name) or "", "", "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(out)


def main(argv: list[str] | None = None) -> None:
    """``python -m mmpc.app.cli_doc [OUT]``: write the reference (default ``docs/cli.md`` of the working folder,
    i.e. run from the repository; an installed package has no docs/ of its own)."""
    import sys

    args = sys.argv[1:] if argv is None else argv
    path = Path(args[0] if args else "docs/cli.md")
    text = cli_markdown().encode()
    write_atomically(path, lambda fh: fh.write(text), "the CLI reference")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
