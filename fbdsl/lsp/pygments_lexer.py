"""A Pygments lexer for ``.rules`` files, built from the grammar's own keyword and terminal
tables (:mod:`fbdsl.lsp.words`), registered as the ``pygments.lexers`` entry point ``fbdsl``
so Sphinx, MkDocs and ``pygmentize -l fbdsl`` highlight ``.rules`` code."""

from __future__ import annotations

from typing import ClassVar

from pygments.lexer import RegexLexer, bygroups, words
from pygments.token import Comment, Keyword, Name, Number, Operator, Punctuation, String, Whitespace

from fbdsl.lsp import words as W


def _kw(group: frozenset[str]) -> str:
    return words(sorted(group, key=lambda w: (-len(w), w)), prefix=r"\b", suffix=r"\b").get()


class FbdslLexer(RegexLexer):
    """Lexer for fbdsl fuzzy-rule files."""

    name = "fbdsl"
    aliases: ClassVar[list[str]] = ["fbdsl", "rules"]
    filenames: ClassVar[list[str]] = ["*.rules"]
    mimetypes: ClassVar[list[str]] = ["text/x-fbdsl"]

    tokens: ClassVar[dict] = {
        "root": [
            (r"\s+", Whitespace),
            (W.terminal_regex("COMMENT"), Comment.Single),
            (W.terminal_regex("STRING"), String.Double),
            (r"\b(" + "|".join(W.NAMING_KEYWORDS) + r")\b(\s+)(" + W.terminal_regex("NAME")
             + ")", bygroups(Keyword.Declaration, Whitespace, Name.Entity)),
            (_kw(W.declaration_keywords()), Keyword.Declaration),
            (_kw(W.control_keywords()), Keyword),
            (_kw(W.operator_keywords()), Operator.Word),
            (_kw(W.other_keywords()), Keyword.Reserved),
            (_kw(W.builtin_names() - W.keywords()), Name.Builtin),
            (_kw(W.constant_names()), Name.Constant),
            (W.terminal_regex("NAME"), Name),
            (W.terminal_regex("NUMBER"), Number.Float),
            (r"->|<=|>=|[<>=+\-*/]", Operator),
            (r"[()\[\]{},:]", Punctuation),
        ],
    }
