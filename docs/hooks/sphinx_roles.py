"""griffe extension for the API reference: the docstrings' Sphinx roles become links.

The docstrings of ``torchrl_mirror`` name other objects the way Sphinx users write them,
``:class:`TrustRegion``` or ``:func:`~torchrl_mirror.exact.D_C```. mkdocstrings renders
docstrings as Markdown, so before it does, each role becomes a cross-reference,
``[`TrustRegion`][TrustRegion]``, which mkdocstrings resolves in the docstring's scope
(``scoped_crossrefs``). A name that resolves nowhere is a warning, so
``mkdocs build --strict`` fails on it.
"""

from __future__ import annotations

import re

import griffe

ROLE = re.compile(r":(?:class|func|meth|attr|mod|data|obj|exc):`(~?)([\w.]+)`")


def _link(match: re.Match) -> str:
    short, target = match.group(1), match.group(2)
    title = target.rsplit(".", 1)[-1] if short else target
    return f"[`{title}`][{target}]"


class SphinxRoles(griffe.Extension):
    def on_instance(self, *, obj: griffe.Object, **kwargs) -> None:
        if obj.docstring is not None:
            obj.docstring.value = ROLE.sub(_link, obj.docstring.value)
