"""The project's Markdown pages: their links resolve, and the README's examples run.

The README points into ``docs/results.md`` by section anchors, and the pages
point at each other and at scripts; a renamed heading or a moved file would
otherwise leave a dead link that nothing notices. Likewise a renamed keyword
or env id would leave a README example that no longer runs.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGES = [
    ROOT / "README.md",
    *sorted((ROOT / "docs").glob("*.md")),
    ROOT / "leaderboard" / "README.md",
    ROOT / "baselines" / "memories" / "README.md",
]
# [text](target): a relative target, optionally with #anchor; not inside code spans.
LINK = re.compile(r"(?<!!)\[[^\]]*\]\(([^)\s]+)\)")
FENCE = re.compile(r"^```.*?^```", re.DOTALL | re.MULTILINE)
CODE_SPAN = re.compile(r"`[^`\n]*`")
#: A ``python`` block holding one of these is a sketch for the reader to fill
#: in (the Protocol's method bodies are ``...``, its config the reader's own).
SKETCHES = ("class MyRecognizer",)


def github_slug(heading: str) -> str:
    """The anchor GitHub gives a heading: lowercase, punctuation dropped, spaces to hyphens."""
    text = CODE_SPAN.sub(lambda m: m.group(0).strip("`"), heading.strip().lower())
    text = re.sub(r"[^\w\- ]", "", text)
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    return {github_slug(m.group(1)) for m in re.finditer(r"^#+\s+(.*)$", text, re.MULTILINE)}


def links(page: Path) -> list[str]:
    text = FENCE.sub("", page.read_text(encoding="utf-8"))
    text = CODE_SPAN.sub("", text)
    return [m.group(1) for m in LINK.finditer(text)]


def test_github_slug_matches_githubs_rule() -> None:
    assert github_slug("What the paper's distances allow") == "what-the-papers-distances-allow"
    assert (
        github_slug("What the reference recognizers reach here (2-core CPU, no GPU)")
        == "what-the-reference-recognizers-reach-here-2-core-cpu-no-gpu"
    )
    assert github_slug("The `oracle` ceiling") == "the-oracle-ceiling"


@pytest.mark.parametrize("page", [p for p in PAGES if p.exists()], ids=lambda p: p.name)
def test_relative_links_resolve(page: Path) -> None:
    dead = []
    for target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        path_part, _, anchor = target.partition("#")
        resolved = (page.parent / path_part).resolve() if path_part else page
        if not resolved.exists():
            dead.append(f"{target} (no file {resolved.relative_to(ROOT)})")
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            dead.append(f"{target} (no heading with anchor #{anchor})")
    assert not dead, f"{page.relative_to(ROOT)} has dead links: {dead}"


def test_readme_points_at_the_results_page() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert "docs/results.md" in readme
    assert (ROOT / "docs" / "results.md").exists()


def test_readme_python_examples_run(tmp_path, monkeypatch) -> None:
    # The README's examples are what a new user runs first: run each on its
    # own, as a reader pasting one into a fresh session (one that needed an
    # earlier one's imports failed so). Their temporary folders go to tmp_path.
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"^```python\n(.*?)^```", readme, re.DOTALL | re.MULTILINE)
    runnable = [block for block in blocks if not any(mark in block for mark in SKETCHES)]
    assert len(runnable) >= 3, "the README's Python examples were not found"
    namespaces = []
    for number, block in enumerate(runnable, 1):
        namespace: dict = {}
        exec(compile(block, f"README.md python example {number}", "exec"), namespace)
        namespaces.append(namespace)
    # The envs ran to the end of a problem, and the adapter played the recognizer.
    assert namespaces[0]["done"] is True
    assert "true_goal" in namespaces[0]["info"]
    assert namespaces[1]["outcomes"]
