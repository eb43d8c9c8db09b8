"""Griffe extension for the documentation site: Sphinx roles in docstrings become links.

The library's docstrings name other objects with Sphinx roles (``:class:`Task```,
``:func:`ps_envs.lqr_math.optimal_gain```), which Markdown would show as raw text. Each role
becomes an optional mkdocs-autorefs cross-reference to the object it names, resolved from the
docstring's own scope: a link where the site documents that object, plain code where it does not
(a private helper, another library's object). A reST ``text::`` before an indented code block
loses one colon (the block itself is already Markdown code). Loaded by mkdocs.yml
(mkdocstrings' ``extensions``).
"""

from __future__ import annotations

import html
import re
from typing import Any

import griffe

_ROLE = re.compile(r":(?:class|meth|func|attr|data|mod|obj|exc):`~?([^`<>]+)`")
_LITERAL = re.compile(r"(\S)::$", re.MULTILINE)  # reST "text::" before an indented code block


def _resolve(obj: griffe.Object, name: str) -> str | None:
    """The full path of ``name`` as seen from ``obj`` (its first component from obj's scope)."""
    head, _, rest = name.partition(".")
    try:
        path = obj.resolve(head)
    except (griffe.NameResolutionError, griffe.AliasResolutionError, KeyError):
        return None
    return f"{path}.{rest}" if rest else path


def _link(obj: griffe.Object, match: re.Match[str]) -> str:
    name = match[1]
    title = f"<code>{html.escape(name)}</code>"
    path = _resolve(obj, name)
    if path is None:
        return f"`{name}`"
    return f'<autoref identifier="{html.escape(path)}" optional>{title}</autoref>'


class SphinxRoles(griffe.Extension):
    """Rewrites ``:role:`name``` and ``text::`` in every docstring of the loaded packages."""

    def on_package(self, *, pkg: griffe.Module, **kwargs: Any) -> None:
        """Rewrite the docstrings of ``pkg`` and of everything in it."""
        self._rewrite(pkg)

    def _rewrite(self, obj: griffe.Object) -> None:
        if obj.docstring is not None:
            text = _ROLE.sub(lambda m: _link(obj, m), obj.docstring.value)
            obj.docstring.value = _LITERAL.sub(r"\1:", text)
        for member in obj.members.values():
            if not member.is_alias:
                self._rewrite(member)
