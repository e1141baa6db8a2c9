"""The docs link only to files in the repository, and every such link resolves (anchors included)."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md"]


def _anchors(text: str) -> set[str]:
    # GitHub's rule for headings: lower case, punctuation dropped, spaces to hyphens; and <a id=...>
    return ({re.sub(r"[^\w\- ]", "", h.strip().lower()).replace(" ", "-")
             for h in re.findall(r"^#+ (.*)$", text, flags=re.M)}
            | set(re.findall(r'<a id="([^"]+)"', text)))


def test_docs_link_only_inside_the_repository_and_every_link_resolves():
    problems = []
    for page in PAGES:
        text = page.read_text()
        # a URL a command needs (in a code block or span) is a value, not a link
        prose = re.sub(r"`[^`]*`", "", re.sub(r"```.*?```", "", text, flags=re.S))
        for url in re.findall(r"https?://\S+", prose):
            problems.append(f"{page.name}: links outside the repository: {url}")
        for target in re.findall(r"\]\(([^)\s]+)\)", text):
            if target.startswith(("http://", "https://")):
                continue
            path, _, anchor = target.partition("#")
            file = (page.parent / path).resolve() if path else page
            if not file.exists():
                problems.append(f"{page.name}: link to a missing file: {target}")
            elif not file.is_relative_to(ROOT):
                problems.append(f"{page.name}: link outside the repository: {target}")
            elif anchor and file.suffix == ".md" and anchor not in _anchors(file.read_text()):
                problems.append(f"{page.name}: link to a missing section: {target}")
    assert not problems, "\n".join(problems)
