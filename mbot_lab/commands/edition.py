"""Build an edition of the project to hand out: ``mbot-lab edition student OUT``.

    mbot-lab edition student ../botlab-student
    mbot-lab edition student ../botlab-slam --withhold slam

The student edition is this project without the reference implementations of the withheld
components (default: all of them; a group such as ``slam`` is every slam.* component): not as
source, bytecode, git history or in a wheel built from it. Their stubs in assignments/ are what
runs in their place; ``mbot-lab check`` compares them with the reference's answers recorded while
the edition is built (docs/instructors.md). The build takes about a minute (it runs the visible
checks once with the reference).
"""

from __future__ import annotations

import argparse
import sys

from mbot_lab.commands._options import print_json

NAME = "edition"
HELP = "build the student edition (no reference implementations)"
KINDS = ("student",)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("kind", choices=KINDS, help="the edition: student")
    parser.add_argument("out", metavar="OUT", help="the folder to write it into (new or empty)")
    parser.add_argument("--withhold", metavar="COMPONENT|GROUP", action="append", default=None,
                        help="withhold these components' references (repeatable, or comma-separated; "
                             "default: all)")
    parser.add_argument("--force", action="store_true", help="replace what OUT holds")
    parser.add_argument("--no-git", action="store_true", help="do not make OUT a git repository")
    parser.add_argument("--json", action="store_true", help="print what was built as JSON")


def run(args: argparse.Namespace) -> int:
    from mbot_lab.edition import WITHHELD
    from mbot_lab.edition.build import build_student_edition
    from mbot_lab.errors import MbotLabError

    if WITHHELD:
        raise MbotLabError("this is a student edition: an edition is built from the full package")
    names = [n.strip() for item in (args.withhold or []) for n in item.split(",") if n.strip()]
    progress = (lambda line: print(f"recording {line} …", file=sys.stderr, flush=True)) \
        if sys.stderr.isatty() else None
    edition = build_student_edition(args.out, names or None, force=args.force, commit=not args.no_git,
                                    progress=progress)
    if args.json:
        print_json(edition.as_dict())
        return 0
    print(f"student edition in {edition.out}: {len(edition.withheld)} components to write "
          f"({', '.join(edition.withheld)})")
    for component, because in edition.implied.items():
        print(f"  {component} is withheld too: its reference builds on {', '.join(because)}")
    if edition.removed_modules:
        print(f"  left out with them: {', '.join(edition.removed_modules)}")
    print(f"  {edition.files} files; {len(edition.removed_tests)} test files of the references left out; "
          f"{sum(edition.recorded.values())} checks recorded")
    print(f"  next: cd {edition.out} && make test")
    return 0
