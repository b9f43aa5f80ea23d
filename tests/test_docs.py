"""Every ```python block in docs/ runs (blocks of one page share a namespace, in order), and
prints what the text after it says it prints.

A claim is the sentence after a block that contains "prints": each `code span` in that
sentence, or the indented lines that follow "prints" on a line of its own, must be a line
the block printed, character for character.
"""

from __future__ import annotations

import contextlib
import io
import re
from pathlib import Path

import pytest

DOCS = Path(__file__).resolve().parents[1] / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md") if "```python" in p.read_text())
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def claimed_lines(prose: str) -> list[str]:
    """The printed lines the prose after a block claims (see the module docstring)."""
    match = re.search(r"\bprints\b", prose)
    if match is None:
        return []
    rest = prose[match.end():]
    indented = re.match(r"\s*\n\n((?: {4}.*\n?)+)", rest)
    if indented:
        return [line[4:] for line in indented.group(1).splitlines() if line.strip()]
    # the sentence: up to a '.' or ':' followed by whitespace, outside code spans
    spans, in_code, end = [], False, len(rest)
    for i, char in enumerate(rest):
        if char == "`":
            in_code = not in_code
        elif not in_code and char in ".:" and (i + 1 == len(rest) or rest[i + 1].isspace()):
            end = i
            break
    spans = re.findall(r"`([^`]+)`", rest[:end])
    return spans


def page_blocks(page: Path) -> list[tuple[str, list[str]]]:
    """(code, claimed output lines) for each python block of the page, in order."""
    text = page.read_text()
    matches = list(BLOCK.finditer(text))
    blocks = []
    for i, match in enumerate(matches):
        stop = matches[i + 1].start() if i + 1 < len(matches) else len(text)
        prose = text[match.end():stop].split("\n```", 1)[0]  # up to any other fence
        blocks.append((match.group(1), claimed_lines(prose)))
    return blocks


def test_claims_are_found_in_the_phrasings_the_docs_use():
    assert claimed_lines("\nThis block prints `a: 1` and\n`b 2`. Then `c`.") == ["a: 1", "b 2"]
    assert claimed_lines("\nIt prints `x 0.5, y 0.1`: the step") == ["x 0.5, y 0.1"]
    assert claimed_lines("\nThis block prints\n\n    one 1\n    two 2\n\nMore.") == [
        "one 1", "two 2"]
    assert claimed_lines("\nNo claim here, `code` only.") == []


SLOW_PAGES = {"optim.md"}  # 22 s on a 2-core AMD EPYC: in the slow tier


@pytest.mark.parametrize("page", [
    pytest.param(p, marks=pytest.mark.slow) if p.name in SLOW_PAGES else p for p in PAGES
], ids=lambda p: str(p.relative_to(DOCS)))
def test_doc_examples_run_and_print_what_the_page_says(page):
    namespace: dict = {"__name__": "__docs__"}
    for i, (code, claims) in enumerate(page_blocks(page)):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, f"{page.name}[block {i}]", "exec"), namespace)
        printed = [line.rstrip() for line in out.getvalue().splitlines()]
        for claim in claims:
            assert claim in printed, f"{page.name} block {i}: claims {claim!r}, printed {printed}"
