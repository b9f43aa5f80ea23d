"""mkdocs hook: the docs' links to repository files outside docs/ work on the site too.

A page such as docs/benchmarks.md shows figures that live next to the benchmark results
(``../benchmarks/results/suite/curves_CartPole-v1.png``). On GitHub such relative links
just work; on the site the file is published under ``repo/<its path in the repository>``
and the link is rewritten to point there. Links to anything that is not an existing file
of the repository are left alone, so ``mkdocs build --strict`` still reports them.
"""

from __future__ import annotations

import os
import re
from pathlib import Path, PurePosixPath

from mkdocs.structure.files import File, Files

LINK = re.compile(r"(\]\()([^)\s#]+)((?:#[^)\s]*)?\))")
PUBLISHED = "repo"


def _outside_target(config, src_uri: str, target: str) -> str | None:
    """The repository path of ``target`` (a link on page ``src_uri``) when it is an
    existing file of the repository outside docs_dir, else None."""
    if "://" in target or target.startswith(("/", "mailto:")):
        return None
    docs = Path(config.docs_dir).resolve()
    repo = Path(config.config_file_path).resolve().parent
    path = (docs / PurePosixPath(src_uri).parent / target).resolve()
    if path.is_relative_to(docs) or not path.is_relative_to(repo) or not path.is_file():
        return None
    return path.relative_to(repo).as_posix()


def _links(config, page_uri: str, markdown: str):
    for match in LINK.finditer(markdown):
        repo_path = _outside_target(config, page_uri, match.group(2))
        if repo_path is not None:
            yield match, repo_path


def on_files(files: Files, config) -> Files:
    repo = Path(config.config_file_path).resolve().parent
    seen = {file.src_uri for file in files}
    for page in [file for file in files if file.src_uri.endswith(".md")]:
        if page.abs_src_path is None:
            continue
        for _, repo_path in _links(config, page.src_uri, Path(page.abs_src_path).read_text()):
            src_uri = f"{PUBLISHED}/{repo_path}"
            if src_uri not in seen:
                files.append(File.generated(config, src_uri, abs_src_path=str(repo / repo_path)))
                seen.add(src_uri)
    return files


def on_page_markdown(markdown: str, page, config, files) -> str:
    page_dir = PurePosixPath(page.file.src_uri).parent

    def rewrite(match: re.Match) -> str:
        repo_path = _outside_target(config, page.file.src_uri, match.group(2))
        if repo_path is None:
            return match.group(0)
        target = os.path.relpath(f"{PUBLISHED}/{repo_path}", page_dir.as_posix() or ".")
        return f"{match.group(1)}{PurePosixPath(target).as_posix()}{match.group(3)}"

    return LINK.sub(rewrite, markdown)
