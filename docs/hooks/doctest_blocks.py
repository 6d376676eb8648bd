"""MkDocs hook: doctest examples in docstrings (``>>>`` lines and their output) become ``pycon``
code blocks in the API reference, instead of nested block quotes.

The library's docstrings put doctests in free text, not only in numpy "Examples" sections, which
Markdown reads as quotes (``>`` markers). This adds a small Markdown preprocessor to every
Markdown instance of the build, mkdocstrings' included: outside fenced code, a run of lines that
starts with ``>>>`` (continuations ``...`` and the printed output up to the next blank line
included) is fenced as ``pycon``.
"""

from __future__ import annotations

import re

from markdown import Extension
from markdown.preprocessors import Preprocessor

_FENCE = re.compile(r"^\s*(```|~~~)")
_PROMPT = re.compile(r"^(?P<indent>\s*)>>>( |$)")


class _DoctestFence(Preprocessor):
    def run(self, lines: list[str]) -> list[str]:
        out: list[str] = []
        in_fence = False
        i = 0
        while i < len(lines):
            line = lines[i]
            if _FENCE.match(line):
                in_fence = not in_fence
            m = None if in_fence else _PROMPT.match(line)
            if m is None:
                out.append(line)
                i += 1
                continue
            indent = m["indent"]
            if out and out[-1].strip():
                out.append("")  # a fence must not continue a paragraph
            out.append(f"{indent}```pycon")
            while i < len(lines) and lines[i].strip():
                out.append(lines[i])
                i += 1
            out.append(f"{indent}```")
        return out


class DoctestFenceExtension(Extension):
    def extendMarkdown(self, md) -> None:  # noqa: N802 (Markdown's API)
        # before the fenced-code preprocessor (priority 25) so the new fences are rendered as code
        md.preprocessors.register(_DoctestFence(md), "esocbf_doctest_fence", 30)


def on_config(config):
    config.markdown_extensions.append(DoctestFenceExtension())
    return config
