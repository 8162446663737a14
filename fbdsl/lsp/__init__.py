"""Editor support for ``.rules`` files: the ``fbdsl lsp`` language server (on pygls), the
keyword tables both highlighters are built from, a Pygments lexer and the TextMate grammar.

Only :mod:`fbdsl.lsp.server` needs pygls; everything else needs the core dependencies only.
"""
