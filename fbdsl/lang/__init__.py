"""The front end of .rules files: parse (Lark) -> located AST -> checks -> lowering to the IR."""
