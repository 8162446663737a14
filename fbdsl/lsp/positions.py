"""Between the front end's spans (1-based lines and code-point columns, lines split at
``\\n`` as Lark counts them) and LSP positions (0-based, in the negotiated code units)."""

from __future__ import annotations

from fbdsl.diagnostics import Span

UTF16, UTF8, UTF32 = "utf-16", "utf-8", "utf-32"


def _units(ch: str, encoding: str) -> int:
    if encoding == UTF32:
        return 1
    if encoding == UTF8:
        return len(ch.encode("utf-8", "surrogatepass"))
    return 2 if ord(ch) > 0xFFFF else 1


class Lines:
    """A text's lines, for converting columns; built once per document version."""

    def __init__(self, text: str, encoding: str = UTF16):
        self.lines = text.split("\n")
        self.encoding = encoding

    def _line(self, line0: int) -> str:
        return self.lines[line0] if 0 <= line0 < len(self.lines) else ""

    def to_client(self, line: int, col: int) -> tuple[int, int]:
        """1-based line/code-point column -> 0-based line and client character offset."""
        line0 = max(line - 1, 0)
        text = self._line(line0)
        cp = min(max(col - 1, 0), len(text))
        if self.encoding == UTF32 or text.isascii():
            return line0, cp
        return line0, sum(_units(c, self.encoding) for c in text[:cp])

    def from_client(self, line0: int, character: int) -> tuple[int, int]:
        """0-based line and client character offset -> 1-based line and code-point column."""
        text = self._line(line0)
        if self.encoding == UTF32 or text.isascii():
            return line0 + 1, min(max(character, 0), len(text)) + 1
        units = 0
        for i, c in enumerate(text):
            if units >= character:
                return line0 + 1, i + 1
            units += _units(c, self.encoding)
        return line0 + 1, len(text) + 1

    def span_range(self, span: Span) -> tuple[tuple[int, int], tuple[int, int]]:
        """The client range of ``span``; a span without an end covers one character, a span
        with no location (line 0) the start of the file."""
        if span.line <= 0:
            return (0, 0), (0, 0)
        start = self.to_client(span.line, span.col)
        if span.end_line and (span.end_line, span.end_col) > (span.line, span.col):
            return start, self.to_client(span.end_line, span.end_col)
        return start, self.to_client(span.line, span.col + 1)

    def offset(self, line: int, col: int) -> int:
        """The index into the text of 1-based ``line``/``col``."""
        line0 = min(max(line - 1, 0), len(self.lines) - 1)
        return sum(len(x) + 1 for x in self.lines[:line0]) + min(max(col - 1, 0),
                                                                 len(self.lines[line0]))
