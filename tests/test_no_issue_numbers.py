"""Someone who clones the package has no issue tracker: the product names each thing by
what it is ("the robot evaluation protocol", "V3's behaviour settings"), never by a ticket's
number, in code, comments, JSON records, figure labels, tests and docs."""

import re

from dyna_robot.infra.experiment import REPO_ROOT

# "issue" (or "issues"), then a number, with or without a space or "#" between
TICKET = re.compile(r"\bissues?[ #]*[0-9]", re.IGNORECASE)
SUFFIXES = {".py", ".md", ".json", ".cfg", ".toml", ".txt", ".csv", ".jsonl"}
WHERE = ("README.md", "setup.cfg", "pyproject.toml", "dyna_robot", "experiments", "tests", "figures")


def product_files():
    for where in WHERE:
        path = REPO_ROOT / where
        if path.is_file():
            yield path
            continue
        for p in sorted(path.rglob("*")):
            if p.is_file() and p.suffix in SUFFIXES and "quick" not in p.relative_to(REPO_ROOT).parts:
                yield p


def test_no_issue_number_in_the_product():
    hits = []
    for path in product_files():
        for i, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
            if TICKET.search(line):
                hits.append(f"{path.relative_to(REPO_ROOT)}:{i}: {line.strip()[:120]}")
    assert not hits, "issue numbers in the product:\n" + "\n".join(hits[:40])
