"""The `.flsys` compiler: source text -> parse tree -> typed AST -> checked -> operation IR.

Its passes land with the language issue; the grammar itself lives in `grammar/flsys.lark`.
"""
