"""The documentation: links that lead somewhere, and reference pages that match the code.

Every relative link of README.md and docs/*.md must name a file of the repository and, with a
``#fragment``, one of that page's headings (GitHub's anchors). The parameter and command-line
pages are generated from the code (``tools/reference_docs.py``, ``make docs``); a committed page
that differs from what the code generates fails here.
"""

import re
import subprocess
import sys

import pytest

from conftest import REPO

sys.path.insert(0, str(REPO / "tools"))
from reference_docs import anchor  # noqa: E402  (the generator's rule, one copy)

PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
LINK = re.compile(r"(?<!\\)\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.S | re.M)


def headings(path) -> set[str]:
    text = FENCE.sub("", path.read_text())
    return {anchor(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.*)$", text, re.M)}


def links(path) -> list[str]:
    text = FENCE.sub("", path.read_text())
    return [m.group(1) for m in LINK.finditer(text) if not re.match(r"[a-z]+:", m.group(1))]


def test_docs_pages_exist():
    names = {page.name for page in PAGES}
    assert {"README.md", "results.md", "robust-guidance.md", "campaigns.md", "bounds.md", "trained-laws.md",
            "ros-interface.md", "parameters.md", "command-line.md", "development.md"} <= names


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(REPO)))
def test_every_relative_link_leads_to_a_file_and_heading(page):
    broken = []
    for link in links(page):
        target, _, fragment = link.partition("#")
        path = (page.parent / target).resolve() if target else page
        if not path.exists():
            broken.append(f"{link}: no file {path.relative_to(REPO) if REPO in path.parents else path}")
        elif fragment and path.suffix == ".md" and fragment not in headings(path):
            broken.append(f"{link}: no heading #{fragment} in {path.relative_to(REPO)}")
    assert not broken, f"{page.relative_to(REPO)}: " + "; ".join(broken)


def test_every_docs_page_is_reachable_from_the_readme():
    reached = {(REPO / "README.md").resolve()}
    frontier = [REPO / "README.md"]
    while frontier:
        page = frontier.pop()
        for link in links(page):
            path = (page.parent / link.partition("#")[0]).resolve()
            if path.suffix == ".md" and path.exists() and path not in reached:
                reached.add(path)
                frontier.append(path)
    unreached = [str(p.relative_to(REPO)) for p in PAGES if p.resolve() not in reached]
    assert not unreached, f"no link leads to {unreached}"


def test_the_readme_is_a_front_page():
    assert len((REPO / "README.md").read_text().splitlines()) <= 300


def test_generated_reference_pages_match_the_code():
    checked = subprocess.run([sys.executable, str(REPO / "tools" / "reference_docs.py"), "--check"],
                             capture_output=True, text=True, cwd=REPO)
    assert checked.returncode == 0, checked.stderr


def test_the_anchor_rule_is_githubs():
    # The headings this project uses: code marks, slashes, parentheses and plus signs dropped.
    assert anchor("`taem fly`") == "taem-fly"
    assert anchor("On a full ROS 2 Jazzy install") == "on-a-full-ros-2-jazzy-install"
    assert anchor("QoS, and why (`taem_sim/ros/qos.py`, the one place they live)") == \
        "qos-and-why-taem_simrosqospy-the-one-place-they-live"
