"""mkdocs hook: the plain mentions of a documentation page in docstrings (``docs/reaction.md``,
``docs/dynamics.md#the-drives``) become links on the API reference pages.

Docstrings name pages by their path in the repository, which reads well in ``help()`` and in
an editor; on the site the same text links to the page. A mention of a page that does not exist,
or of an anchor the page does not have, is a warning, so ``mkdocs build --strict`` fails on it.
Standard library and mkdocs only.
"""

from __future__ import annotations

import html
import logging
import re
from pathlib import Path

log = logging.getLogger("mkdocs.plugins.phri_links")

#: ``docs/<page>.md`` with an optional ``#anchor``, outside a tag and not already a link target.
MENTION = re.compile(r"(?<![\w/.-])docs/([a-z0-9][a-z0-9-]*\.md)(#[a-z0-9-]+)?")

#: (page, anchor, where) of every mention, checked once the site is built.
_ANCHORS: list[tuple[str, str, str]] = []


def _link_text(text: str, page, files) -> str:
    def link(match: re.Match[str]) -> str:
        target, anchor = match.group(1), match.group(2) or ""
        file = files.get_file_from_path(target)
        if file is None:
            log.warning(
                "%s: docstring mentions docs/%s, which is not a page", page.file.src_uri, target
            )
            return match.group(0)
        if anchor:
            _ANCHORS.append((file.dest_uri, anchor[1:], page.file.src_uri))
        href = file.url_relative_to(page.file) + anchor
        return f'<a href="{html.escape(href)}">{match.group(0)}</a>'

    return MENTION.sub(link, text)


def on_page_content(content: str, page, config, files) -> str:
    """Links the mentions in the text of an API page (not inside tags or existing links)."""
    if not page.file.src_uri.startswith("api/"):
        return content
    out: list[str] = []
    depth = 0  # inside <a> … </a>
    for piece in re.split(r"(<[^>]+>)", content):
        if piece.startswith("<"):
            if re.match(r"<a[\s>]", piece):
                depth += 1
            elif piece.startswith("</a"):
                depth = max(0, depth - 1)
            out.append(piece)
        elif depth == 0:
            out.append(_link_text(piece, page, files))
        else:
            out.append(piece)
    return "".join(out)


def on_post_build(config) -> None:
    """Warns about every mentioned anchor that the built page does not have."""
    site = Path(config["site_dir"])
    ids: dict[str, set[str]] = {}
    for dest, anchor, where in _ANCHORS:
        if dest not in ids:
            text = (site / dest).read_text(encoding="utf-8")
            ids[dest] = set(re.findall(r'\sid="([^"]+)"', text))
        if anchor not in ids[dest]:
            log.warning(
                "%s: docstring mentions %s#%s, which has no such anchor", where, dest, anchor
            )
    _ANCHORS.clear()
